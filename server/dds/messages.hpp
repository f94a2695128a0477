// Plain structs of what crosses the DDS edge; the server converts to and from the IDL types only
// inside server/dds/.
#pragma once

#include <array>
#include <cstdint>

#include "controllers/core/types.hpp"
#include "controllers/prediction/vehicle_preview.hpp"
#include "controllers/supervisor/cueing_engine.hpp"
#include "server/dds/wire_types.hpp"

namespace otolith::server {

struct VehicleMessage {
  std::uint64_t sequence_number = 0;
  std::int64_t stamp_ns = 0;  ///< publisher's clock
  VehicleSample sample;
};

/// VehiclePreview as plain data: the struct the prediction code reads (controllers/prediction/).
using PreviewMessage = prediction::VehiclePreview;

/// DriverInput (docs/reference/dds.md#prediction-inputs).
struct DriverMessage {
  std::uint64_t sequence_number = 0;
  std::int64_t stamp_ns = 0;  ///< publisher's clock
  DriverControls controls;    ///< valid = true
};

struct CommandMessage {
  std::uint64_t sequence_number = 0;
  std::int64_t stamp_ns = 0;         ///< server clock (CLOCK_MONOTONIC) when computed
  std::int64_t source_stamp_ns = 0;  ///< stamp_ns of the newest VehicleState used
  cueing::CueingMode mode = cueing::CueingMode::kParked;
  PlatformState state;
  kinematics::LegState legs;  ///< the same motion per leg (ActuatorCommand), exact IK
};

/// ActuatorCommand as received (tests, tools).
struct ActuatorMessage {
  std::uint64_t sequence_number = 0;
  std::int64_t stamp_ns = 0, source_stamp_ns = 0;
  cueing::CueingMode mode = cueing::CueingMode::kParked;
  kinematics::LegState legs;
};

struct StatusMessage {
  std::uint64_t sequence_number = 0;
  std::int64_t stamp_ns = 0;
  cueing::CueingMode mode = cueing::CueingMode::kParked;
  std::array<char, 16> algorithm{};
  Vec3 felt_vehicle_specific_force = Vec3::Zero();
  Vec3 felt_vehicle_angular_velocity = Vec3::Zero();
  Vec3 felt_platform_specific_force = Vec3::Zero();
  Vec3 felt_platform_angular_velocity = Vec3::Zero();
  std::array<double, 6> position_usage{};
  double input_age_s = 0.0;
  std::uint64_t rejected_samples = 0;
  double step_time_us = 0.0;
  double period_jitter_us = 0.0;
  bool limiter_active = false;
};

/// `otolith drive`'s state (DriveStatus): flat already, so the wire struct itself.
using DriveStatusMessage = otolith_wire::DriveStatus;

}  // namespace otolith::server

// What the control loop shows the outside each tick (dashboard, /api/status, /metrics, sessions):
// a plain, fixed-size struct copied through a triple buffer, never a pointer into the loop.
#pragma once

#include <array>
#include <cstdint>

#include "controllers/core/types.hpp"
#include "controllers/supervisor/cueing_engine.hpp"
#include "server/sessions/session_sample.hpp"  // SessionSample: what the loop hands the recorder

namespace otolith::server {

struct Telemetry {
  std::uint64_t tick = 0;
  double t_s = 0.0;  ///< since the server started
  cueing::CueingMode mode = cueing::CueingMode::kParked;
  std::array<char, 16> algorithm{};
  const char* fault = "";  ///< static string
  Vec3 felt_vehicle_f = Vec3::Zero(), felt_vehicle_w = Vec3::Zero();
  Vec3 felt_platform_f = Vec3::Zero(), felt_platform_w = Vec3::Zero();
  PlatformState command;
  platform::Usage usage, peak_usage;               ///< now, and the peak since ENGAGING began
  kinematics::LegState legs;                       ///< the command per leg (exact IK)
  kinematics::LegUsage leg_usage, peak_leg_usage;  ///< now, and the peak since ENGAGING began
  bool limiter_active = false;
  double input_age_s = -1.0;
  VehicleSample input;  ///< the newest sample used, as the engine saw it
  double step_us = 0.0;
  bool blending = false;
  /// What the active algorithm's reference follows (the MPC; `predicts` false for the others),
  /// docs/design/prediction.md.
  bool predicts = false;
  prediction::Predictor predictor = prediction::Predictor::kModel;
  double preview_weight = 0.0, route_weight = 0.0, pedal_weight = 0.0, route_confidence = 0.0;
  prediction::PreviewVerdict preview = prediction::PreviewVerdict::kNone;
  bool driver_input_fresh = false;  ///< a DriverInput within loop.input_timeout_ms joined the sample
};

}  // namespace otolith::server

// Flat mirrors of the IDL types. The generated code declares otolith::Vec3 etc., which collide
// with the library's own otolith::Vec3, so the generated headers are confined to
// wire_participant.cpp and cross into the rest of the server only as these structs.
#pragma once

#include <array>
#include <cstdint>

namespace otolith_wire {

struct VehicleState {
  std::uint64_t sequence_number = 0;
  std::int64_t stamp_ns = 0;
  std::array<double, 3> specific_force{}, angular_velocity{}, angular_acceleration{}, euler{}, velocity{};
  double steering_angle = 0, longitudinal_force_front = 0, longitudinal_force_rear = 0;
};

struct PlatformCommand {
  std::uint64_t sequence_number = 0;
  std::int64_t stamp_ns = 0, source_stamp_ns = 0;
  std::uint32_t mode = 0;
  std::array<double, 3> position{}, euler{}, velocity{}, euler_rate{}, acceleration{}, euler_acceleration{};
};

struct ActuatorCommand {
  std::uint64_t sequence_number = 0;
  std::int64_t stamp_ns = 0, source_stamp_ns = 0;
  std::uint32_t mode = 0;
  std::array<double, 6> length{}, velocity{}, acceleration{};
};

struct CueingStatus {
  std::uint64_t sequence_number = 0;
  std::int64_t stamp_ns = 0;
  std::uint32_t mode = 0;
  std::array<char, 16> algorithm{};
  std::array<double, 3> felt_vehicle_specific_force{}, felt_vehicle_angular_velocity{}, felt_platform_specific_force{},
      felt_platform_angular_velocity{};
  std::array<double, 6> position_usage{};
  double input_age_s = 0;
  std::uint64_t rejected_samples = 0;
  double step_time_us = 0, period_jitter_us = 0;
  bool limiter_active = false;
};

struct DriveStatus {
  std::uint64_t sequence_number = 0;
  std::int64_t stamp_ns = 0;
  std::array<char, 24> protocol{};
  std::array<char, 64> port{};
  std::array<char, 12> state{};
  double rate_hz = 0, measured_rate_hz = 0;
  std::uint64_t frames_sent = 0, frames_dropped = 0, write_errors = 0, holds = 0, parks = 0;
  std::array<char, 32> last_hold_reason{};
  std::array<char, 96> last_error{};
  bool link_up = false;
  std::array<double, 6> values{};
  double latency_p50_us = 0, latency_p99_us = 0;
};

struct PreviewSample {
  double dt_s = 0;
  std::array<double, 3> specific_force{}, angular_velocity{}, angular_acceleration{}, euler{}, velocity{};
};

struct VehiclePreview {
  std::uint64_t sequence_number = 0;
  std::int64_t stamp_ns = 0;
  std::uint64_t state_sequence_number = 0;
  std::uint16_t count = 0;
  std::array<PreviewSample, 80> samples{};
};

struct DriverInput {
  std::uint64_t sequence_number = 0;
  std::int64_t stamp_ns = 0;
  double throttle = 0, brake = 0, steering_wheel_angle = 0, steering_wheel_rate = 0;
};

}  // namespace otolith_wire

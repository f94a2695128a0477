#include "controllers/evaluation/perception.hpp"

#include "controllers/frames/frames.hpp"

namespace otolith::evaluation {

HeadMotion platform_head_motion(const PlatformState& c, const Vec3& head_offset) {
  const Vec3 euler = c.euler(), euler_rate = c.euler_rate();
  const Vec3 f_origin = frames::specific_force(c.linear_acceleration(), euler);
  const Vec3 omega = frames::body_rates(euler, euler_rate);
  const Vec3 omega_dot = frames::body_angular_acceleration(euler, euler_rate, c.euler_acceleration());
  return {frames::transfer_specific_force(f_origin, omega, omega_dot, head_offset), omega};
}

PerceptionMonitor::PerceptionMonitor(const vestibular::VestibularParameters& parameters, double sample_time_s,
                                     const Vec3& simulator_head_offset, bool with_threshold)
    : vehicle_(parameters, sample_time_s, with_threshold),
      platform_(parameters, sample_time_s, with_threshold),
      head_offset_(simulator_head_offset) {}

const Felt& PerceptionMonitor::step(const VehicleSample& vehicle_at_head, const PlatformState& command) {
  felt_.vehicle = vehicle_.step(vehicle_at_head.specific_force, vehicle_at_head.angular_velocity);
  const HeadMotion head = platform_head_motion(command, head_offset_);
  felt_.platform = platform_.step(head.specific_force, head.angular_velocity);
  return felt_;
}

void PerceptionMonitor::reset() {
  vehicle_.reset();
  platform_.reset();
  felt_ = {};
}

}  // namespace otolith::evaluation

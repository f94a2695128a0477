#include "controllers/core/vehicle_sample_check.hpp"

#include <cmath>

namespace otolith {

const char* implausibility(const VehicleSample& s, const PlausibilityBounds& b) {
  const bool finite = std::isfinite(s.t) && s.specific_force.allFinite() && s.angular_velocity.allFinite() &&
                      s.angular_acceleration.allFinite() && s.euler.allFinite() && s.velocity.allFinite() &&
                      std::isfinite(s.steering_angle) && std::isfinite(s.longitudinal_force_front) &&
                      std::isfinite(s.longitudinal_force_rear);
  if (!finite) return "non-finite field";
  if (s.specific_force.norm() > b.specific_force_m_s2) return "specific force beyond 50 m/s^2";
  if (s.angular_velocity.cwiseAbs().maxCoeff() > b.angular_velocity_rad_s) return "angular velocity beyond bounds";
  if (s.angular_acceleration.cwiseAbs().maxCoeff() > b.angular_acceleration_rad_s2)
    return "angular acceleration beyond bounds";
  if (std::abs(s.euler.x()) > b.roll_pitch_rad || std::abs(s.euler.y()) > b.roll_pitch_rad)
    return "roll or pitch beyond bounds";
  if (s.velocity.cwiseAbs().maxCoeff() > b.speed_m_s) return "velocity beyond bounds";
  if (std::abs(s.steering_angle) > b.steering_rad) return "steering angle beyond bounds";
  if (std::abs(s.longitudinal_force_front) > b.tire_force_n || std::abs(s.longitudinal_force_rear) > b.tire_force_n)
    return "tire force beyond bounds";
  if (s.driver.valid) {
    const DriverControls& d = s.driver;
    if (!std::isfinite(d.throttle) || !std::isfinite(d.brake) || !std::isfinite(d.steering_wheel_angle) ||
        !std::isfinite(d.steering_wheel_rate))
      return "non-finite driver input";
    const double lo = -b.pedal_margin, hi = 1.0 + b.pedal_margin;
    if (d.throttle < lo || d.throttle > hi || d.brake < lo || d.brake > hi) return "pedal position outside 0..1";
    if (std::abs(d.steering_wheel_angle) > b.steering_wheel_rad) return "steering-wheel angle beyond bounds";
    if (std::abs(d.steering_wheel_rate) > b.steering_wheel_rate_rad_s) return "steering-wheel rate beyond bounds";
  }
  return nullptr;
}

}  // namespace otolith

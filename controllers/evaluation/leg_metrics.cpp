#include "controllers/evaluation/leg_metrics.hpp"

#include <algorithm>

namespace otolith::evaluation {

ActuatorUsage actuator_usage(const std::vector<SampleRecord>& samples, const kinematics::HexapodGeometry& hexapod) {
  const kinematics::ActuatorLimits& a = hexapod.actuator;
  constexpr double kTolerance = 1e-9;
  ActuatorUsage u;
  for (const SampleRecord& s : samples) {
    const kinematics::LegState legs = kinematics::legs(hexapod, s.command);
    const double length = ((legs.length.array() - a.mid_length()).abs() / a.half_stroke()).maxCoeff();
    const double velocity = legs.velocity.cwiseAbs().maxCoeff() / a.velocity_m_s;
    const double acceleration = legs.acceleration.cwiseAbs().maxCoeff() / a.acceleration_m_s2;
    u.length = std::max(u.length, length);
    u.velocity = std::max(u.velocity, velocity);
    u.acceleration = std::max(u.acceleration, acceleration);
    // Beyond the stroke: |l − mid| > half stroke, by more than the tolerance of the stroke end.
    u.outside_stroke += legs.length.maxCoeff() > a.max_length_m * (1 + kTolerance) ||
                        legs.length.minCoeff() < a.min_length_m * (1 - kTolerance);
    u.over_velocity += velocity > 1.0 + kTolerance;
    u.over_acceleration += acceleration > 1.0 + kTolerance;
  }
  return u;
}

}  // namespace otolith::evaluation

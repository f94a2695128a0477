// The gate every vehicle sample passes before it can reach an algorithm: a sample with any
// non-finite or physically absurd field is rejected (and counted by the caller).
#pragma once

#include "controllers/core/types.hpp"

namespace otolith {

/// Bounds far outside anything a road vehicle does, so a real drive never trips them.
struct PlausibilityBounds {
  double specific_force_m_s2 = 50.0;     ///< |f| (about 5 g)
  double angular_velocity_rad_s = 10.0;  ///< per axis
  double angular_acceleration_rad_s2 = 200.0;
  double roll_pitch_rad = 1.5;  ///< |φ|, |θ| (86°)
  double speed_m_s = 150.0;     ///< per axis
  double steering_rad = 1.6;
  double tire_force_n = 1e6;
  double pedal_margin = 0.01;        ///< pedals within [−margin, 1 + margin]
  double steering_wheel_rad = 20.0;  ///< |wheel angle| (over three turns)
  double steering_wheel_rate_rad_s = 50.0;
};

/// nullptr when plausible, else a static description of the first problem.
const char* implausibility(const VehicleSample& sample, const PlausibilityBounds& bounds = {});

}  // namespace otolith

// Leg usage of an evaluated command stream ("actuators" in eval --json,
// docs/reference/eval-json.md): kept apart from evaluation.cpp so that the leg metrics read the
// samples only.
#pragma once

#include <vector>

#include "controllers/evaluation/evaluation.hpp"
#include "controllers/kinematics/hexapod.hpp"

namespace otolith::evaluation {

struct ActuatorUsage {
  double length = 0.0;        ///< peak over samples and legs of |l − l_mid| / half stroke (1 = at an end)
  double velocity = 0.0;      ///< peak |l̇| / v_max
  double acceleration = 0.0;  ///< peak |l̈| / a_max
  int outside_stroke = 0;     ///< samples with any leg beyond its stroke (by more than 1e-9 relative)
  int over_velocity = 0;      ///< samples with any leg faster than v_max
  int over_acceleration = 0;  ///< samples with any leg beyond a_max
};

ActuatorUsage actuator_usage(const std::vector<SampleRecord>& samples, const kinematics::HexapodGeometry& hexapod);

}  // namespace otolith::evaluation

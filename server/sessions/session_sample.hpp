// One row of a recorded session (from ENGAGING to PARKED): what the control loop hands the session
// recorder every tick, a plain fixed-size struct (no pointer into the loop).
#pragma once

#include <cstdint>

#include "controllers/core/types.hpp"
#include "controllers/supervisor/cueing_engine.hpp"

namespace otolith::server {

/// One row of a recorded session (from ENGAGING to PARKED).
struct SessionSample {
  double t_s = 0.0;
  cueing::CueingMode mode = cueing::CueingMode::kParked;
  std::uint8_t algorithm_index = 0;
  Eigen::Matrix<double, 12, 1> felt;  ///< vehicle f, w, then platform f, w
  PlatformState command;
  bool limiter_active = false;
  kinematics::LegState legs;  ///< the command per leg (exact IK)
  VehicleSample input;        ///< the input sample this tick's step used
  bool input_fresh = false;   ///< newer than loop.input_timeout_ms
  bool stopping = false;      ///< a shutdown was requested: the loop parks to exit
  double input_age_s = -1.0;  ///< -1: no input yet
  const char* fault = "";     ///< static string: the engine's fault reason
  /// What the reference followed (docs/design/prediction.md); for algorithms that do not predict:
  /// kModel with zero weights.
  prediction::Predictor predictor = prediction::Predictor::kModel;
  double preview_weight = 0.0, route_weight = 0.0, pedal_weight = 0.0;
};

}  // namespace otolith::server

// The input scaling of the washouts that take the car's body rates (adaptive, optimal and, built on
// it, nonlinear; docs/design/optimal.md, docs/design/adaptive.md): the specific force's deviation
// from gravity and the body rates, each scaled and then saturated per axis. Declared once here.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "controllers/core/parameters.hpp"

namespace otolith::washout {

/// specific_force_scale, specific_force_limit_m_s2 (x, y, z), angular_velocity_scale,
/// angular_velocity_limit_deg_s (roll, pitch, yaw).
const std::vector<ParameterSpec>& input_scaling_specs();

struct InputScaling {
  Eigen::Vector3d force_scale = Eigen::Vector3d::Zero();
  Eigen::Vector3d force_limit = Eigen::Vector3d::Zero();  ///< [m/s²]
  Eigen::Vector3d rate_scale = Eigen::Vector3d::Zero();
  Eigen::Vector3d rate_limit = Eigen::Vector3d::Zero();  ///< [rad/s]

  /// From values resolved against specs that include input_scaling_specs().
  static InputScaling from(const ParameterValues& values);

  /// force = clamp(k_f ⊙ (f + g ẑ), ±limit), rate = clamp(k_ω ⊙ ω, ±limit); no allocation.
  void apply(const Eigen::Vector3d& specific_force, const Eigen::Vector3d& angular_velocity, Eigen::Vector3d& force,
             Eigen::Vector3d& rate) const;
};

}  // namespace otolith::washout

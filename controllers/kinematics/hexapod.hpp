// Kinematics of a 6-6 Stewart platform (docs/reference/kinematics.md): leg lengths, their rates and
// accelerations from the platform's pose, and the pose from the leg lengths. No I/O, no allocation.
//
// Leg i joins base joint B_i (base frame) to platform joint A_i (platform frame):
//   d_i = base_to_platform + p + R(φ,θ,ψ)·A_i − B_i,   l_i = |d_i|,
// with R = Lᵀ the body-to-inertial rotation (L of docs/design/frames.md) and p the platform
// position. The rates use ω = R·E(φ,θ)·β̇ in inertial axes (E of [T eq. 3.11]): l̇ = J(q)·q̇ with
// q̇ = (ṗ, β̇), and l̈ = J(q)·q̈ + J̇(q, q̇)·q̇.
#pragma once

#include <array>
#include <string>

#include "controllers/core/types.hpp"

namespace otolith::kinematics {

using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat6 = Eigen::Matrix<double, 6, 6>;
inline constexpr std::size_t kLegCount = 6;

/// Limits of one actuator (all six are alike).
struct ActuatorLimits {
  double min_length_m = 0.0;       ///< joint centre to joint centre, fully retracted [m]
  double max_length_m = 0.0;       ///< fully extended [m]
  double velocity_m_s = 0.0;       ///< |l̇| bound [m/s]
  double acceleration_m_s2 = 0.0;  ///< |l̈| bound [m/s^2]
  double mid_length() const { return 0.5 * (min_length_m + max_length_m); }
  double half_stroke() const { return 0.5 * (max_length_m - min_length_m); }
};

struct HexapodGeometry {
  std::array<Vec3, kLegCount> base_joints_m{};      ///< base frame, x forward, y right, z down [m]
  std::array<Vec3, kLegCount> platform_joints_m{};  ///< platform frame [m]
  Vec3 base_to_platform_m = Vec3::Zero();           ///< platform origin at neutral, base frame [m]
  ActuatorLimits actuator;
};

/// Leg lengths, rates and accelerations of one platform state.
struct LegState {
  Vec6 length = Vec6::Zero();        ///< [m]
  Vec6 velocity = Vec6::Zero();      ///< [m/s]
  Vec6 acceleration = Vec6::Zero();  ///< [m/s^2]
};

/// Per-leg usage: |l − l_mid| / half stroke (1 = at a stroke end), |l̇| / v_max, |l̈| / a_max.
struct LegUsage {
  std::array<double, kLegCount> length{}, velocity{}, acceleration{};
};
LegUsage leg_usage(const LegState& legs, const ActuatorLimits& actuator);

/// Exact inverse kinematics: the six leg lengths at `pose` (x y z [m], roll pitch yaw [rad]).
Vec6 leg_lengths(const HexapodGeometry& g, const Vec6& pose);

/// J(q): l̇ = J·q̇ with q̇ = (linear velocity, Euler rates).
Mat6 jacobian(const HexapodGeometry& g, const Vec6& pose);

/// J(q) and, in `lengths`, l(q): the same as jacobian() and leg_lengths(), for one pose's frame.
Mat6 jacobian(const HexapodGeometry& g, const Vec6& pose, Vec6& lengths);

/// J̇(q, q̇)·q̇: the leg accelerations at zero platform acceleration (velocity-product terms).
Vec6 velocity_product(const HexapodGeometry& g, const Vec6& pose, const Vec6& rate);

/// Leg lengths, rates and accelerations of a full platform state (exact, no small angles).
LegState legs(const HexapodGeometry& g, const PlatformState& state);

/// Forward kinematics: Newton on the six lengths from `initial_pose`.
struct ForwardResult {
  Vec6 pose = Vec6::Zero();
  int iterations = 0;
  bool converged = false;
  double residual_m = 0.0;  ///< max |l(pose) − lengths|
};
ForwardResult forward_kinematics(const HexapodGeometry& g, const Vec6& lengths, const Vec6& initial_pose = Vec6::Zero(),
                                 int max_iterations = 30, double tolerance_m = 1e-12);

/// Condition number (largest / smallest singular value) of J at `pose`, with the rotational
/// columns scaled by `rotation_scale_m` so that metres and radians compare (1 m ↔ 1/scale rad).
double jacobian_condition(const HexapodGeometry& g, const Vec6& pose, double rotation_scale_m = 1.0);

/// Throws std::invalid_argument naming the field: six distinct joints on each side, finite
/// numbers, a sensible stroke and limits, the neutral pose strictly inside the stroke and a
/// well-conditioned Jacobian there (condition < kMaxNeutralCondition).
void validate(const HexapodGeometry& g);
inline constexpr double kMaxNeutralCondition = 100.0;

/// The default rig: a 6-6 hexapod sized for a car cockpit, whose legs reach every corner of the
/// thesis' box [T Tables 2.1, 2.2] with the tightest corner 1 % of the stroke from its end
/// (docs/design/kinematics.md#the-default-rig, for the derivation).
HexapodGeometry default_hexapod();

}  // namespace otolith::kinematics

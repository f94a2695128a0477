// The MPC's prediction [T eq. 3.68–3.80]: the plant at Ts with each new move ramped in over the
// first ramp_ticks loop ticks (x⁺ = Ad x + Bd u(k−1) + B1 Δu, discretized exactly for that input
// profile), augmented to ξ = (x, u(k−1)) so the moves ΔU are the variables, and condensed over the
// horizon: y(t+i), i = 1..Hp, stacked = Ψ ξ + Θ ΔU; the inputs u = 1·u(k−1) + Λ ΔU per move.
#pragma once

#include <Eigen/Dense>
#include <vector>

#include "controllers/lti/discretize.hpp"
#include "controllers/mpc/mpc_settings.hpp"

namespace otolith::mpc {

inline constexpr int kAugmentedStates = kStates + kInputs;  ///< ξ = (x, u(k−1))

struct Prediction {
  // The plant at Ts with the ramped input.
  Eigen::Matrix<double, kStates, kStates> ad;
  Eigen::Matrix<double, kStates, kInputs> bd;  ///< ZOH part
  Eigen::Matrix<double, kStates, kInputs> b1;  ///< the ramp's part
  // Augmented: ξ⁺ = Aξ ξ + Bξ Δu, y = Cξ ξ = C x + D u(k−1).
  Eigen::MatrixXd a_xi, b_xi, c_xi;
  std::vector<Eigen::MatrixXd> a_xi_power;  ///< Aξ^t, t = 0..Hp
  // Condensed over the horizon (the move j from its step move_start[j] on).
  Eigen::MatrixXd psi;     ///< (15·Hp × 34)
  Eigen::MatrixXd theta;   ///< (15·Hp × 8·Hu)
  Eigen::MatrixXd lambda;  ///< (8·Hu × 8·Hu): u_j − u(k−1) = Σ_{l ≤ j} Δu_l
  Eigen::MatrixXd ones;    ///< (8·Hu × 8): u_j ← u(k−1)
  int variables = 0;       ///< 8·Hu

  /// Output o's rows of Ψ and Θ at step i (0-based: t + (i+1)·Ts).
  Eigen::Index row(int i, int output) const { return kOutputs * i + output; }
};

/// Builds the prediction for the continuous plant (cueing_plant.hpp) and the settings' horizons.
Prediction build_prediction(const lti::StateSpaceMatrices& plant, const MpcSettings& settings);

}  // namespace otolith::mpc

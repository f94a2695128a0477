// The MPC's cost, condensed [T eq. 3.71, 3.77–3.84]: Σ_{i=1..Hp} ‖y(t+i) − r(t+i)‖²_Q (the felt
// outputs against the car's felt reference, angles, positions and velocities against zero: the
// washout) + Σ_moves ‖u‖²_S (each move counted for every step it is held) + ‖Δu‖²_R, plus a terminal
// cost: the discrete Riccati cost of washing the platform's kinematic state out to neutral from
// the end of the horizon (terminal_weight; docs/design/mpc.md). With y = Ψ ξ + Θ ΔU it is
// J = ½ ΔUᵀ H ΔU + (F_ξ ξ + F_u u(k−1) − F_r r)ᵀ ΔU.
#pragma once

#include <Eigen/Dense>

#include "controllers/mpc/prediction.hpp"

namespace otolith::mpc {

// With the false-cue cost (MpcSettings::slacks() > 0) the QP's variables are the moves ΔU (n_u) and
// then the slacks s (three per false-cue step: x, y, z), s ≥ 0, with the cost Σ w·(s/τ + (s/τ)²): H gains
// the diagonal block 2w/τ², the linear term the constant w/τ (f_const), and the rows of f_xi, f_ref
// and f_u for the slacks are zero.
struct CondensedCost {
  Eigen::MatrixXd h;        ///< (n × n), symmetric positive definite; n = n_u + slacks
  Eigen::MatrixXd f_xi;     ///< (n × 34)
  Eigen::MatrixXd f_ref;    ///< (n × 6·Hp): the felt outputs' reference (ω̂, f̂) per step
  Eigen::MatrixXd f_u;      ///< (n × 8)
  Eigen::VectorXd f_const;  ///< (n): the slacks' linear cost, zero for the moves
};

/// The cost for output weights `q` (MpcSettings::q while driving, q_rest at a standstill); throws
/// ParameterError("terminal_weight") when the terminal Riccati equation has no solution.
CondensedCost condense_cost(const Prediction& prediction, const MpcSettings& settings,
                            const Eigen::Matrix<double, kOutputs, 1>& q);

/// The receding-horizon law without active constraints is linear (Δu = −K ξ); its closed loop at Ts
/// must neither grow faster than a doubling in 10 s nor ring at the Nyquist frequency (pole left of
/// the imaginary axis with |z| > ½). Throws ParameterError("prediction_horizon") otherwise.
void check_closed_loop(const Prediction& prediction, const CondensedCost& cost, double ts);

}  // namespace otolith::mpc

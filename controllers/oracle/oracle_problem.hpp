// The oracle's problem (docs/design/oracle.md): with the whole drive known in
// advance, the platform motion that minimises the threshold-normalised felt error over the whole
// drive, subject to every workspace limit, starting and ending at neutral rest. One sparse convex QP
// over the drive, built here (no solver, no I/O); ipopt_qp.hpp solves it with IPOPT.
//
// An implementation independent of controllers/mpc (the yardstick must not share its bugs):
//  - Plant (docs/design/oracle.md#one-sparse-convex-qp, small angles): per DOF a double integrator
//  (translations and Euler
//    angles), the six accelerations as inputs, piecewise constant over the QP step Ts. Canals driven
//    by the platform's body rates ω = R(φ, θ)·β̇ (docs/design/frames.md#body-rates), a bilinear function of the state:
//    built about rest, ω ≈ β̇ (the total Euler rates); rebuilt about a solution (φ₀, θ₀, β̇₀),
//    linearised per QP interval, ω ≈ R(β₀)·β̇ + ∂(R(β)·β̇₀)/∂β·(β − β₀), exact to first order, as the
//    MPC's leg rows are linearised about its predicted pose (OracleCueing re-solves about each
//    solution `rotation_relinearizations` times); the canals sampled as the evaluator samples them (each
//    loop tick's rate held over the tick), so that the rotation rule bounds what the evaluator feels;
//    otoliths by f = (a_x + gθ, a_y − gφ, a_z) + β̈ × r, the head
//    offset r's tangential term included linearly (ω̇ ≈ β̈); the centripetal ω×(ω×r) term is
//    neglected (second order). The whole continuous system (27 states) is discretized exactly
//    (ZOH of the accelerations), so integrating the inputs at the loop rate reproduces it.
//  - Cost: (1/(6N)) Σ_nodes Σ_channels ((felt platform − felt vehicle)/threshold)² — the felt
//    score squared at the QP nodes — plus (ρ/(6N)) Σ (u_i/a_max,i)².
//  - Constraints: positions and velocities at every node, accelerations (inputs); positions also
//    between nodes (the middle Bézier point p_j + v_j·Ts/2 of each constant-acceleration arc); and
//    the safety limiter's braking envelope (v² ≤ 2·b·a_max·(p_max − p) towards each bound, as
//    secants inside the parabola), so that the engine's limiter never needs to act. Every limit
//    shrunk by `margin`. Optionally (rotation_felt_fraction > 0) the felt rotation: no false rotation
//    cue at any loop tick, the oracle of the zero-false-rotation-cue target;
//    (vertical_tilt_fraction > 0) the MPC's combined-tilt octagon; and (force_felt_fraction > 0) no
//    false specific-force cue at any loop tick.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "controllers/core/types.hpp"
#include "controllers/platform/workspace.hpp"
#include "controllers/vestibular/vestibular_model.hpp"

namespace otolith::oracle {

/// minimize ½ zᵀHz + cᵀz + c₀  s.t.  lb ≤ z ≤ ub,  gl ≤ J z ≤ gu   (sparse, triplets).
struct Triplet {
  int row, col;
  double value;
};
struct SparseQp {
  int variables = 0, constraints = 0;
  std::vector<Triplet> hessian;   ///< lower triangle (row ≥ col) of the symmetric H
  Eigen::VectorXd linear;         ///< c
  double constant = 0.0;          ///< c₀
  std::vector<Triplet> jacobian;  ///< J, `constraints` rows
  Eigen::VectorXd lower, upper;   ///< variable bounds (±kInfinity when absent)
  Eigen::VectorXd constraint_lower, constraint_upper;
  static constexpr double kInfinity = 1e20;

  double objective(const Eigen::VectorXd& z) const;
  Eigen::VectorXd gradient(const Eigen::VectorXd& z) const;           ///< Hz + c
  Eigen::VectorXd constraint_values(const Eigen::VectorXd& z) const;  ///< J z
};

/// The discrete plant at the QP step: x⁺ = A x + B u, felt y = C x (f̂_x f̂_y f̂_z ω̂_x ω̂_y ω̂_z).
/// State layout: [p_d, v_d] for d = x y z roll pitch yaw (0..11), canals x y z (3 each, 12..20),
/// otoliths x y z (2 each, 21..26). Inputs: the six accelerations (d order).
struct OraclePlant {
  static constexpr int kStates = 27, kInputs = 6, kOutputs = 6;
  static constexpr int position(int dof) { return 2 * dof; }
  static constexpr int velocity(int dof) { return 2 * dof + 1; }
  Eigen::MatrixXd a, b, c;  ///< discrete (ZOH) at `sample_time_s`
  Eigen::MatrixXd a_continuous, b_continuous;
  double sample_time_s = 0.0;
};
OraclePlant make_plant(const vestibular::VestibularParameters& vestibular, const Vec3& head_offset_m,
                       double sample_time_s);

struct OracleSettings {
  double sample_time_s = 0.05;         ///< QP step Ts, an integer multiple of the loop period
  double regularization = 1e-4;        ///< ρ, weight of (u/a_max)² against the felt error
  double margin = 0.005;               ///< every limit shrunk by this fraction
  double braking_fraction = 0.25;      ///< the engine's safety limiter braking_fraction
  int braking_segments = 4;            ///< secants approximating each braking parabola (from inside)
  Vec3 head_offset_m{0.0, 0.0, -1.0};  ///< simulator driver's head vs the platform origin, body axes
  /// > 0: no false rotation cue (the evaluator's definition) at the nodes — the platform's felt
  /// roll, pitch and yaw rate (the model's canals) within ± this fraction of the threshold where the
  /// car's felt rate is under the threshold, and not beyond that fraction the other way where the
  /// car's is perceived. 0: unconstrained (the yardstick of gap_closed).
  double rotation_felt_fraction = 0.0;
  /// > 0: the tilt pair (roll, pitch) inside the MPC's octagon (docs/design/mpc.md#combined-tilt):
  /// inscribed in the circle of radius r with g(1 − cos r) = this fraction of the z otolith's
  /// threshold, at every node and between nodes. 0: none (the yardstick of gap_closed).
  double vertical_tilt_fraction = 0.0;
  /// > 0: no false specific-force cue (the evaluator's definition) at any loop tick — the felt f_x,
  /// f_y, f_z (the model's otoliths) within ± this fraction of the threshold where the car's is under
  /// it, and not beyond it the other way where the car's is perceived: the rotation rule's twin for
  /// the otoliths. 0: none (the rules oracle has none; docs/design/oracle.md#the-force-rule).
  double force_felt_fraction = 0.0;
};

/// The QP over a drive, and how to read its solution.
struct OracleProblem {
  OraclePlant plant;
  SparseQp qp;
  int nodes = 0;           ///< N: QP intervals; nodes 0..N, the platform at rest at 0 and N
  int steps_per_node = 1;  ///< M = Ts / loop period
  double loop_period_s = 0.0;
  Eigen::MatrixXd reference;   ///< 6 × (N+1): the vehicle's felt signals at the nodes (channel order of C)
  Eigen::VectorXd thresholds;  ///< 6: the channels' perception thresholds
  bool linearised = false;     ///< the canals' body rates linearised about a reference (else about rest)
  /// The dynamics rows' transition over Ts about rest, x_{j+1} = a·x_j + b·u_j: the plant's, but for
  /// the canal rows, which are the evaluator's tick-sampled canals (each loop tick's rate held over
  /// the tick). Linearised, each interval's canal rows differ (and carry a constant).
  Eigen::MatrixXd a, b;
  static constexpr int kBlock = OraclePlant::kStates + OraclePlant::kInputs;
  /// Variable index of state i at node j, and of input i over interval j.
  static int state_index(int node, int i) { return node * kBlock + i; }
  static int input_index(int node, int i) { return node * kBlock + OraclePlant::kStates + i; }

  /// The felt score² of the model at the nodes 1..N (the cost without the regularisation).
  double model_felt_mean_square(const Eigen::VectorXd& z) const;
};

/// The platform's attitude and Euler rates in the middle of each QP interval of solution `z`
/// (φ, θ, φ̇, θ̇, ψ̇ per interval): what build_problem linearises the canals' body rates about.
std::vector<Eigen::Matrix<double, 5, 1>> rotation_reference(const OracleProblem& problem, const Eigen::VectorXd& z);

/// `drive`: the vehicle at the driver's head, one sample per loop tick (period loop_period_s).
/// `linearise_about`: per QP interval (φ₀, θ₀, φ̇₀, θ̇₀, ψ̇₀) (rotation_reference of an earlier
/// solution of the same drive and settings); null or empty: about rest (ω ≈ β̇).
/// Throws std::invalid_argument for an empty drive, a Ts that is not a multiple of the loop period or
/// a reference of another length.
OracleProblem build_problem(const std::vector<VehicleSample>& drive, double loop_period_s,
                            const platform::WorkspaceLimits& limits, const vestibular::VestibularParameters& vestibular,
                            const OracleSettings& settings,
                            const std::vector<Eigen::Matrix<double, 5, 1>>* linearise_about = nullptr);

/// The platform commands of a solution at the loop rate: command k is the platform's state at
/// t_(k+1) = (k+1)·loop period (the inputs integrated exactly), `count` commands; neutral rest
/// after the plan's end.
std::vector<PlatformState> interpolate_plan(const OracleProblem& problem, const Eigen::VectorXd& z, std::size_t count);

}  // namespace otolith::oracle

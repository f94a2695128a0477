// The MPC's constraint rows, A ΔU within [lower, upper], by blocks of a named layout (docs/design/mpc.md):
//   workspace  per constrained step over Hc: φ θ ψ px vx py vy pz vz within the workspace shrunk by
//              workspace_margin [T eq. 3.72], then the tilt octagon (four two-sided rows, face normals
//              at 22.5° + 45°·m in the (φ, θ) plane, faces at r·cos 22.5°: the z otolith feels combined
//              tilt g(1 − cos φ cos θ); the octagon lies inside the circle of radius r where that is
//              vertical_tilt_fraction of its threshold)
//   inputs     per move: the eight inputs within their bounds [T eq. 3.87], then the total roll and
//              pitch Euler rates (rotation + tilt) within the tilt rate limit, then the three body
//              rates ω = R(φ̄, θ̄)·β̇ the canals feel (docs/design/frames.md#body-rates), R at the
//              attitude predicted for the move, within the felt-rotation rule
//   braking    every braking_constraint_interval_s over Hc: each translation's velocity within the
//              secants of the safety limiter's braking curve v² ≤ 2b(P − p)
//   legs       with workspace actuators or both: six rows per leg step (leg_rows.hpp)
//   false cues with false_cue_weight > 0: per false-cue step and axis (x, y, z) two rows on the felt f̂
//              and that step's slack s (a column after the moves): f̂ − s ≤ hi and f̂ + s ≥ lo, the
//              band [lo, hi] from the car's felt f̂ at that step (docs/design/mpc.md#false-cue-cost)
// A is constant but for the body-rate rows and the leg rows; the bounds are set at every MPC step from the free
// response Ψ ξ, the applied inputs and the car's felt reference.
#pragma once

#include <Eigen/Dense>
#include <array>
#include <vector>

#include "controllers/lti/sparse_rows.hpp"
#include "controllers/mpc/prediction.hpp"
#include "controllers/mpc/tick_canals.hpp"
#include "controllers/vestibular/canal_guard.hpp"

namespace otolith::mpc {

/// Where each block of rows lies in A.
struct RowLayout {
  static constexpr int kInputRows = kInputs + 5;  ///< per move: the inputs, the total roll and pitch rates, ω
  int rows_per_step = kConstrainedOutputs;        ///< per constrained step: workspace (+ tilt octagon)
  int workspace_first = 0, workspace_steps = 0;   ///< Hc steps
  int inputs_first = 0, moves = 0;                ///< Hu moves
  int braking_rows = 0;                           ///< per braking step: 3 translations × braking_segments
  int braking_first = 0, braking_stride = 1, braking_steps = 0;
  int legs_first = 0, leg_stride = 1, leg_steps = 0;  ///< six rows per leg step
  int false_cue_first = 0, false_cue_steps = 0;       ///< six rows per false-cue step
  int total = 0;

  int workspace_row(int step) const { return workspace_first + rows_per_step * step; }
  int input_row(int move, int input) const { return inputs_first + kInputRows * move + input; }
  int total_rate_row(int move, int axis) const { return input_row(move, kInputs + axis); }
  int body_rate_row(int move, int axis) const { return input_row(move, kInputs + 2 + axis); }
  int braking_row(int k) const { return braking_first + braking_rows * k; }
  int leg_row(int k) const { return legs_first + 6 * k; }
  /// False-cue step k, axis (0 x, 1 y, 2 z): the row f̂ − s ≤ hi; the next row is f̂ + s ≥ lo.
  int false_cue_row(int k, int axis) const { return false_cue_first + 6 * k + 2 * axis; }
  /// 0-based steps over Hc of the k-th braking step and leg step.
  int braking_step(int k) const { return (k + 1) * braking_stride - 1; }
  int leg_step(int k) const { return (k + 1) * leg_stride - 1; }
};

class ConstraintRows {
 public:
  static constexpr double kNoBound = 1e20;  ///< the solver's default infinity: an absent bound

  /// Builds A and the constant bounds; throws ParameterError for an interval longer than Hc.
  void configure(const Prediction& prediction, const MpcSettings& settings, const cueing::CueingContext& context);

  const RowLayout& layout() const { return layout_; }
  Eigen::MatrixXd& matrix() { return a_; }
  const Eigen::MatrixXd& matrix() const { return a_; }
  Eigen::VectorXd& lower() { return lower_; }
  Eigen::VectorXd& upper() { return upper_; }
  const Eigen::VectorXd& lower() const { return lower_; }
  const Eigen::VectorXd& upper() const { return upper_; }
  /// workspace actuators: the MPC's translation bounds as a multiple of the box's (0 otherwise).
  double actuator_translation_scale() const { return actuator_translation_scale_; }

  /// The workspace and braking rows' bounds for the free response from ξ, and the input rows' for
  /// the applied inputs. No allocation.
  void set_state_bounds(const Eigen::VectorXd& xi, const Input& u_applied);
  /// The body-rate rows of A for the attitude (φ̄, θ̄) predicted for each move (`attitude`, 2·Hu:
  /// roll, pitch per move): ω_j = R(φ̄_j, θ̄_j)·(φ̇ + φ̇_tilt, θ̇ + θ̇_tilt, ψ̇)_j. No allocation; the
  /// caller passes rows [layout().inputs_first, + kInputRows·Hu) to the solver.
  void set_body_rate_rows(const Eigen::VectorXd& attitude);
  /// Move j's body-rate rows are R_j · (its three total Euler rates' rows): the rows (3 × n, the
  /// slacks' columns zero) and R_j as set_body_rate_rows() last set it, for
  /// QpSolver::add_row_basis() and the row update by a basis.
  Eigen::MatrixXd euler_rate_rows(int move) const;
  const Eigen::Matrix3d& body_map(int move) const { return body_map_[static_cast<std::size_t>(move)]; }
  /// The yaw rate of each move within yaw_tilt_leak / max(|sin θ̄_j|, |sin φ̄_j cos θ̄_j|) (R_j of
  /// set_body_rate_rows: the yaw's share of the body roll and pitch rates within yaw_tilt_leak), relaxed
  /// by what the moves can change from the present yaw rate; after set_state_bounds, which sets
  /// the inputs' own bounds. No-op with yaw_tilt_leak 0. No allocation.
  void set_yaw_leak_bounds(const Input& u_applied);
  /// The total roll and pitch rates' and the felt rotation's bounds per move (see the source), the
  /// canals on body rates. With `ticks` the first move's bounds over the loop ticks it commits are
  /// kept aside (tick_bounds_hold, apply_tick_bounds); null: none.
  void set_rate_bounds(const Input& u_applied, const Eigen::VectorXd& vehicle_rate, const Eigen::VectorXd& reference,
                       const std::array<vestibular::CanalTiltGuard, 3>& canals, const TickCanals* ticks);
  /// Whether the QP point x keeps the first move's body rates within the tick bounds (up to 1e-9
  /// where they are tighter than the guard's). No allocation.
  bool tick_bounds_hold(const Eigen::VectorXd& x) const;
  /// The first move's body-rate bounds: the tick bounds (on) or the guard's alone (off).
  void apply_tick_bounds(bool on);
  /// The false-cue rows' bounds for the free response from ξ and the car's felt reference (ω̂, f̂
  /// per step over Hp): where the car's felt f̂ at the step is within (1 + m)·τ (τ its threshold, m
  /// the axis' false_cue_margin) the platform's is within ±F·τ beyond the slack, where it is beyond
  /// that on one side the platform's is above −F·τ (below F·τ) beyond it; F = false_cue_fraction.
  /// No allocation.
  void set_false_cue_bounds(const Eigen::VectorXd& xi, const Eigen::VectorXd& reference);
  /// Keeps the bounds as they are now (set_felt_sign_bounds is what relax() takes back).
  void keep_plain();
  /// Felt-sign bounds on the surge and sway accelerations; returns whether any was set.
  bool set_felt_sign_bounds(const Input& u_applied, const Eigen::VectorXd& reference);
  /// The bounds kept by keep_plain() (the step solved again without the felt-sign bounds).
  void relax();
  /// Also keeps rows [first, first + count) of the present bounds as plain (leg rows added later).
  void keep_plain_rows(int first, int count);

 private:
  const MpcSettings* settings_ = nullptr;
  RowLayout layout_;
  Eigen::MatrixXd a_;
  Eigen::VectorXd lower_, upper_, lower_plain_, upper_plain_;
  Eigen::VectorXd step_min_, step_max_;    // one workspace step's bounds
  Eigen::VectorXd brake_min_, brake_max_;  // one braking step's bounds
  lti::SparseRows psi_workspace_rows_;     // the workspace rows' free response Ψ over Hc, by its nonzeros
  lti::SparseRows psi_brake_rows_;         // the braking rows' free response
  Eigen::VectorXd psi_xi_, psi_brake_xi_;  // their values now
  double actuator_translation_scale_ = 0.0;
  Eigen::MatrixXd psi_false_cue_;  // the false-cue rows' free response: f̂x, f̂y, f̂z per false-cue step (3K × 34)
  Eigen::VectorXd psi_false_cue_xi_;       // its value now
  Eigen::MatrixXd euler_rates_;            // per move the three total Euler rates' rows of Λ (3Hu × n)
  std::vector<Eigen::Matrix3d> body_map_;  // per move R(φ̄, θ̄)
  // The first move's body-rate bounds with the tick bounds and with the guard's alone.
  bool has_tick_bounds_ = false;
  Eigen::Vector3d tick_lower_ = Eigen::Vector3d::Zero(), tick_upper_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d guard_lower_ = Eigen::Vector3d::Zero(), guard_upper_ = Eigen::Vector3d::Zero();
};

}  // namespace otolith::mpc

// Model predictive motion cueing — the thesis' contribution [T §3.2.5–3.2.6, §4.6];
// docs/design/mpc.md. At every MPC step (sample time Ts, a multiple of the loop period) a condensed
// QP over the input moves ΔU is solved: the platform's felt signals (the linear vestibular model
// driven by the platform's motion) track the car's felt signals over the prediction horizon,
// angles, positions and velocities are weighted towards zero (the washout) and bounded by the
// workspace over the constraint horizon; inputs and input rates are bounded. Only the first move is
// applied, ramped in over the first input_ramp_fraction of the interval and then held, in the plant
// (discretized exactly for it) and in the loop alike: rates and accelerations are continuous and the
// pose at every MPC sample instant is the plant's prediction; angles, positions and velocities are
// fed back from that integration at every MPC step.
//
// The parts, each in its own file:
//   mpc_settings   the parameters, declared and read into a typed struct
//   prediction     the plant at Ts and its condensed prediction Ψ, Θ [T eq. 3.68–3.80]
//   cost           the condensed cost H, F (and the terminal Riccati cost) [T eq. 3.71, 3.84]
//   constraints    the named row layout and every row but the legs' [T eq. 3.72, 3.87]
//   leg_rows       the legs, linearized at every step (workspace actuators or both)
//   reference      the car's felt motion over the horizon [T §3.2.3]
// This file puts them together and runs the receding horizon.
//
// Standstill (docs/design/mpc.md): once the car is slower than standstill_speed_m_s after having
// been faster, the reference's car driver is replaced by the platform's driver (the car driver's
// own after-effect is not a motion to render) and the cost switches to the standstill cost (the
// angles' and positions' weights standstill_washout_gain times larger: a second condensed QP).
// Solver status handling (decided here; the thesis left it open [T §5.2]):
//  - kSolved: apply the first move.
//  - kMaxIterations, kTimeLimit, kInfeasible: apply the next move of the last solved plan (which was
//    feasible for the previous problem); if there is none left, brake every input towards zero
//    within the input-rate bounds. After `max_consecutive_failures` such steps, update() returns
//    kError (the engine then faults and parks the platform).
//  - kNonConvex, kInvalidInput: update() returns kError at once.
// Recursive feasibility: configure() rejects a constraint horizon shorter than the time needed to
// bring every input to zero within its move bounds (so the shifted previous plan, ended by a stop,
// stays feasible for the nominal model); workspace bounds are tightened by a margin against model
// mismatch; the final safety limiter remains the hard guarantee.
#pragma once

#include <array>
#include <functional>
#include <memory>
#include <vector>

#include "controllers/algorithm/motion_cueing_algorithm.hpp"
#include "controllers/mpc/constraints.hpp"
#include "controllers/mpc/cost.hpp"
#include "controllers/mpc/leg_rows.hpp"
#include "controllers/mpc/mpc_settings.hpp"
#include "controllers/mpc/reference.hpp"
#include "controllers/mpc/tick_canals.hpp"
#include "controllers/qp/qp_solver.hpp"
#include "controllers/vestibular/canal_guard.hpp"

namespace otolith::mpc {

/// One QP as solved, for --dump-qp and the benchmarks.
struct QpRecord {
  const Eigen::MatrixXd* hessian;
  const Eigen::MatrixXd* constraint_matrix;
  const Eigen::VectorXd* linear_term;
  const Eigen::VectorXd* lower_bounds;
  const Eigen::VectorXd* upper_bounds;
  const Eigen::VectorXd* constraint_lower;
  const Eigen::VectorXd* constraint_upper;
  const Eigen::VectorXd* solution;
  qp::SolveInfo info;
};

struct MpcStatistics {
  std::array<long, 6> status_counts{};  ///< indexed by qp::SolveStatus
  long fallback_steps = 0;
  long felt_sign_relaxed = 0;     ///< steps solved again without the felt-sign bounds (infeasible with them)
  long tick_rows_solves = 0;      ///< steps solved again with the first move's tick bounds (tick_canals.hpp)
  long tick_rows_relaxed = 0;     ///< … of which infeasible (or cut short): the solution without them stands
  long tick_rows_iterations = 0;  ///< active-set iterations spent in those solves
  long body_rate_relaxed =
      0;  ///< steps solved again with the body-rate rows about neutral (infeasible about the attitude)
  long solves = 0;
  long leg_rounds = 0;               ///< leg_rows violated: QPs solved again with more leg rows (leg_rows.hpp)
  bool preview_unavailable = false;  ///< reference_method preview without a known drive: method 1 used
  double last_solve_time_s = 0.0;    ///< the last MPC step's QP solves: every leg round and the felt-sign re-solve
  int last_iterations = 0;           ///< their iterations, summed
};

class MpcCueing final : public cueing::MotionCueingAlgorithm {
 public:
  MpcCueing();
  std::string_view name() const override { return "mpc"; }
  const std::vector<ParameterSpec>& parameter_specs() const override { return specs(); }
  void configure(const cueing::CueingContext& context, const ParameterValues& parameters) override;
  void activate(const PlatformState& current, const cueing::CueInput& input) override;
  cueing::StepResult update(const cueing::CueInput& input, double dt, PlatformState& command) override;

  static const std::vector<ParameterSpec>& specs() { return mpc_parameter_specs(); }

  void set_known_drive(std::shared_ptr<const std::vector<cueing::CueInput>> drive) override {
    drive_ = std::move(drive);
    drive_tick_ = 0;
  }
  void observe_future(const prediction::FutureView& future) override { view_ = future; }
  const prediction::PredictionStatus* prediction_status() const override { return &prediction_; }
  const prediction::CarFuture& car_future() const { return future_; }

  /// Called after every QP solve (not real-time: for evaluation tools only).
  void set_qp_observer(std::function<void(const QpRecord&)> observer) { observer_ = std::move(observer); }
  const MpcStatistics& statistics() const { return stats_; }
  /// A solve with the first move's tick bounds (see mpc_step) is cut short after this many active-set
  /// iterations (per solve) and counted infeasible.
  static constexpr int kTickSolveIterations = 12;
  int variables() const { return static_cast<int>(f_.size()); }
  int constraint_rows() const { return static_cast<int>(rows_.matrix().rows()); }
  /// workspace actuators: the MPC's translation bounds as a multiple of the box's (0 otherwise).
  double actuator_translation_scale() const { return rows_.actuator_translation_scale(); }
  double mpc_sample_time() const { return settings_.ts; }
  /// The felt reference of the last MPC step: (ω̂ (3), f̂ (3)) at t + i·Ts for i = 1..Hp.
  const Eigen::VectorXd& reference() const { return reference_.felt(); }
  /// 1, 2, 3, or 4 for preview; what the last MPC step used (preview without a drive uses 1).
  int reference_method() const { return static_cast<int>(settings_.reference_method); }

 private:
  void mpc_step(const cueing::CueInput& input);
  void report_prediction();
  void apply_move(const Input& u_new);
  /// The body-rate rows of every move, as rows_ holds them, into `solver` (by their bases).
  void update_body_rate_rows(qp::QpSolver& solver) const;

  // Configuration: the settings and the parts built from them.
  bool configured_ = false;
  MpcSettings settings_;
  Eigen::Matrix<double, kStates, kStates> ad_;  // the plant at Ts: x⁺ = Ad x + Bd u(k−1) + B1 Δu
  Eigen::Matrix<double, kStates, kInputs> bd_, b1_;
  Eigen::Matrix<double, kStates, kInputs> head_shift_;  // the otoliths' states are plant_ + head_shift_ u
  FeltReference reference_;
  prediction::CarFuture future_;  // the preview, route memory and pedal model
  prediction::FutureView view_;   // this tick's (observe_future), cleared after use
  prediction::PredictionStatus prediction_;
  CondensedCost drive_cost_, rest_cost_;  // driving, and at a standstill
  ConstraintRows rows_;
  LegRows legs_;
  std::array<vestibular::CanalTiltGuard, 3> canal_guard_{};  // the canals on the platform's body rates
  TickCanals tick_canals_;  // the same canals over the loop ticks of the first move (tick_canals.hpp)
  // The body-rate rows' attitude: roll and pitch over Hp from the prediction, (2Hp × n) and (2Hp × 34),
  // the plan's ξ and age (as the leg rows'), and the attitude per move (2Hu).
  Eigen::MatrixXd theta_attitude_, psi_attitude_;
  Eigen::VectorXd plan_xi_, move_attitude_;
  bool have_plan_ = false;
  int plan_age_ = 0;
  qp::QpSolver solver_, rest_solver_;  // the two costs' QPs (same constraints)
  std::vector<int> body_rate_basis_;   // per move its Euler-rate rows' basis id in both solvers
  std::function<void(const QpRecord&)> observer_;
  Eigen::VectorXd xi_, f_, lb_, ub_, plan_;  // ξ = (x, u(k−1)); the QP's linear term, move bounds, last plan
  Eigen::VectorXd tick_fallback_;            // the solution without the tick bounds while solving with them
  int linear_rows_ = 0;                      // the rows of f_ the state and reference reach: the moves'

  // Running state.
  Eigen::Matrix<double, kStates, 1> plant_;  // model states (vestibular parts are the model's own)
  Input u_applied_;                          // the move being applied (held over Ts)
  Input u_previous_;                         // u(k−1): the ramp's start over the current interval
  Input u_now_;                              // the ramp's present value at the loop rate
  std::shared_ptr<const std::vector<cueing::CueInput>> drive_;
  long drive_tick_ = 0;                  // index into drive_ of the present tick
  PlatformState state_;                  // integrated platform state
  std::array<double, 5> angle_parts_{};  // φ_r θ_r ψ φ_a θ_a
  bool moving_ = false;                  // the car was faster than standstill_speed
  bool stop_pending_ = false;            // it has stopped since the last MPC step
  bool stopped_ = false;                 // standing since a stop the MPC step has seen
  bool resting_ = false;                 // the last MPC step used the standstill cost
  int tick_ = 0;
  int plan_next_ = -1;  // next usable move of the last plan, −1 none
  int consecutive_failures_ = 0;
  bool fatal_ = false;
  MpcStatistics stats_;
};

}  // namespace otolith::mpc

// Model predictive motion cueing — the thesis' contribution [T §3.2.5–3.2.6, §4.6], algorithms.md
// §4. At every MPC step (sample time Ts, a multiple of the loop period) a condensed QP over the
// input moves ΔU is solved: the felt signals of the platform (the linear vestibular model driven by
// the platform's motion) track the vehicle's felt signals over the prediction horizon, angles,
// positions and velocities are weighted towards zero (the washout) and bounded by the workspace
// over the constraint horizon; inputs and input rates are bounded. Only the first move is applied.
//
// Between MPC steps the loop integrates the applied move at the loop rate (accelerations held,
// Euler rates ramped linearly), so the command is smooth at 100 Hz whatever Ts. Angles, positions
// and velocities are fed back from that integration at every MPC step (state feedback); the
// vestibular states are the model's own.
//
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
// mismatch (the Euler-rate ramp); the final safety limiter remains the hard guarantee.
#pragma once

#include <array>
#include <functional>

#include "controllers/algorithm/motion_cueing_algorithm.hpp"
#include "controllers/mpc/cueing_plant.hpp"
#include "controllers/qp/qp_solver.hpp"
#include "controllers/vehicle/bicycle_model.hpp"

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
  long solves = 0;
  double last_solve_time_s = 0.0;
  int last_iterations = 0;
};

class MpcCueing final : public cueing::MotionCueingAlgorithm {
 public:
  MpcCueing();
  std::string_view name() const override { return "mpc"; }
  const std::vector<ParameterSpec>& parameter_specs() const override { return specs(); }
  void configure(const cueing::CueingContext& context, const ParameterValues& parameters) override;
  void activate(const PlatformState& current, const cueing::CueInput& input) override;
  cueing::StepResult update(const cueing::CueInput& input, double dt, PlatformState& command) override;

  static const std::vector<ParameterSpec>& specs();

  /// Called after every QP solve (not real-time: for evaluation tools only).
  void set_qp_observer(std::function<void(const QpRecord&)> observer) { observer_ = std::move(observer); }
  const MpcStatistics& statistics() const { return stats_; }
  int variables() const { return n_; }
  int constraint_rows() const { return static_cast<int>(a_.rows()); }
  double mpc_sample_time() const { return ts_; }

 private:
  void mpc_step(const cueing::CueInput& input);
  void build_reference(const cueing::CueInput& input);
  void set_reference(int step, const Eigen::Matrix<double, 15, 1>& vestibular_state);
  void apply_move(const Eigen::Matrix<double, kInputs, 1>& u_new);
  void check_closed_loop(const Eigen::MatrixXd& a_xi, const Eigen::MatrixXd& b_xi,
                         const Eigen::MatrixXd& f_xi, const Eigen::MatrixXd& f_u) const;

  // Configuration.
  bool configured_ = false;
  double dt_ = 0.01, ts_ = 0.05;
  int steps_per_mpc_ = 5, hp_ = 18, hu_ = 6, hc_ = 6, n_ = 48;
  int reference_method_ = 1;
  int max_consecutive_failures_ = 10;
  std::vector<int> move_start_;          // step at which each move is applied (0-based)
  Eigen::Matrix<double, kInputs, 1> u_min_, u_max_, du_max_;
  Eigen::Matrix<double, kConstrainedOutputs, 1> y_min_, y_max_;
  Eigen::Matrix<double, kOutputs, 1> q_;

  // Plant at Ts (26 states) and the vestibular systems for the references.
  Eigen::Matrix<double, kStates, kStates> ad_;
  Eigen::Matrix<double, kStates, kInputs> bd_;
  Eigen::Matrix<double, 15, 15> vest_a_ts_, vest_a_dt_;
  Eigen::Matrix<double, 15, 6> vest_b_ts_, vest_b_dt_;
  Eigen::Matrix<double, 6, 15> vest_c_;
  Eigen::Matrix<double, 15, 15> vest_a_c_;
  Eigen::Matrix<double, 15, 6> vest_b_c_;

  // Condensed QP matrices (constant) and per-step vectors (preallocated).
  Eigen::MatrixXd psi_c_;       // constrained outputs over Hc: (9Hc × 34)
  Eigen::MatrixXd f_xi_;        // (n × 34)
  Eigen::MatrixXd f_ref_;       // (n × 6Hp): felt rows only
  Eigen::MatrixXd f_u_;         // (n × 8)
  Eigen::MatrixXd h_, a_;
  Eigen::VectorXd xi_, ref_, f_, lb_, ub_, lba_, uba_, psi_xi_, plan_;
  qp::QpSolver solver_;
  std::function<void(const QpRecord&)> observer_;

  // Running state.
  Eigen::Matrix<double, kStates, 1> plant_;            // model states (vestibular parts are the model's own)
  Eigen::Matrix<double, kInputs, 1> u_applied_;        // the move being applied (held over Ts)
  Eigen::Matrix<double, kInputs, 1> rate_start_;       // rates at the start of the current interval
  Eigen::Matrix<double, 15, 1> vehicle_felt_state_;    // vehicle side vestibular state at loop rate
  Eigen::Matrix<double, 6, 1> vehicle_input_;          // (f − f_rest, ω) at the head, last tick
  PlatformState state_;                                // integrated platform state
  std::array<double, 5> angle_parts_{};                // φ_r θ_r ψ φ_a θ_a
  std::array<double, 5> angle_rates_{};                // their rates
  int tick_ = 0;
  int plan_next_ = -1;                                 // next usable move of the last plan, −1 none
  int consecutive_failures_ = 0;
  bool fatal_ = false;
  vehicle::BicycleParameters bicycle_;
  vehicle::BicycleInputs last_bicycle_inputs_;
  bool have_last_inputs_ = false;
  MpcStatistics stats_;
};

}  // namespace otolith::mpc

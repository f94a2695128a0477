#include "controllers/mpc/mpc_cueing.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "controllers/frames/frames.hpp"
#include "controllers/mpc/prediction.hpp"

namespace otolith::mpc {
namespace {
const int kAnglePartInput[5] = {u::kRollRate, u::kPitchRate, u::kYawRate, u::kRollTiltRate, u::kPitchTiltRate};
}  // namespace

MpcCueing::MpcCueing() = default;

void MpcCueing::configure(const cueing::CueingContext& context, const ParameterValues& p) {
  configured_ = false;
  settings_ = read_mpc_settings(context, p);
  const MpcSettings& s = settings_;
  for (std::size_t axis = 0; axis < 3; ++axis) {
    canal_guard_[axis] = vestibular::CanalTiltGuard(context.vestibular.canal[axis], s.dt,
                                                    s.rotation_felt_fraction > 0.0 ? s.rotation_felt_fraction : 1.0);
    canal_guard_[axis].set_stop_check(s.ts);
  }
  tick_canals_.configure(context.vestibular, s.dt, s.steps_per_mpc, s.ramp_ticks);

  const Prediction prediction = build_prediction(cueing_plant(context.vestibular, s.head_offset_m), s);
  head_shift_ = head_state_shift(context.vestibular, s.head_offset_m);
  ad_ = prediction.ad;
  bd_ = prediction.bd;
  b1_ = prediction.b1;
  reference_.configure(context.vestibular, s);
  future_.configure(s.prediction, context.route, s.dt);
  drive_cost_ = condense_cost(prediction, s, s.q);
  rest_cost_ = condense_cost(prediction, s, s.q_rest);
  rows_.configure(prediction, s, context);
  theta_attitude_.resize(2 * s.hp, prediction.variables);
  psi_attitude_.resize(2 * s.hp, kAugmentedStates);
  for (int i = 0; i < s.hp; ++i)
    for (int k = 0; k < 2; ++k) {
      theta_attitude_.row(2 * i + k) = prediction.theta.row(prediction.row(i, k == 0 ? y::kRoll : y::kPitch));
      psi_attitude_.row(2 * i + k) = prediction.psi.row(prediction.row(i, k == 0 ? y::kRoll : y::kPitch));
    }
  plan_xi_ = Eigen::VectorXd::Zero(kAugmentedStates);
  move_attitude_ = Eigen::VectorXd::Zero(2 * s.hu);
  legs_.configure(prediction, s, context, rows_);
  check_closed_loop(prediction, drive_cost_, s.ts);
  check_closed_loop(prediction, rest_cost_, s.ts);

  qp::SolverSettings solver_settings;
  solver_settings.max_iterations = s.max_iterations;
  solver_settings.time_limit_s = s.time_budget_s;
  for (qp::QpSolver* solver : {&solver_, &rest_solver_}) {
    const qp::SetupStatus setup =
        solver->setup(solver == &solver_ ? drive_cost_.h : rest_cost_.h, rows_.matrix(), solver_settings);
    if (setup != qp::SetupStatus::kOk)
      throw std::invalid_argument(std::string("mpc: QP setup failed: ") + qp::to_string(setup));
  }
  // The rows replaced at every step are combinations of fixed rows: the solvers keep those rows'
  // scaled normals (QpSolver::add_row_basis), the same ids in both.
  body_rate_basis_.clear();
  for (int j = 0; j < s.hu; ++j) {
    const Eigen::MatrixXd basis = rows_.euler_rate_rows(j);
    const int id = solver_.add_row_basis(basis);
    if (id < 0 || rest_solver_.add_row_basis(basis) != id)
      throw std::logic_error("mpc: the body-rate rows' bases were refused");
    body_rate_basis_.push_back(id);
  }
  if (legs_.enabled())
    for (qp::QpSolver* solver : {&solver_, &rest_solver_}) legs_.add_bases(*solver);

  // The QP's variables: the moves, then the false-cue slacks (s ≥ 0).
  const int nu = prediction.variables, n = nu + s.slacks();
  linear_rows_ = nu;
  for (const CondensedCost* cost : {&drive_cost_, &rest_cost_})
    if (!cost->f_xi.bottomRows(n - nu).isZero(0.0) || !cost->f_ref.bottomRows(n - nu).isZero(0.0) ||
        !cost->f_u.bottomRows(n - nu).isZero(0.0))
      linear_rows_ = n;  // not as cost.hpp says: every row
  xi_ = Eigen::VectorXd::Zero(kAugmentedStates);
  f_ = Eigen::VectorXd::Zero(n);
  plan_ = Eigen::VectorXd::Zero(nu);
  tick_fallback_ = Eigen::VectorXd::Zero(n);
  lb_ = Eigen::VectorXd::Zero(n);
  ub_ = Eigen::VectorXd::Constant(n, ConstraintRows::kNoBound);
  for (int j = 0; j < s.hu; ++j) {
    lb_.segment(kInputs * j, kInputs) = -s.du_max;
    ub_.segment(kInputs * j, kInputs) = s.du_max;
  }
  solver_.update_bounds(lb_, ub_);
  rest_solver_.update_bounds(lb_, ub_);
  configured_ = true;
  activate(PlatformState{}, cueing::CueInput{});
}

void MpcCueing::activate(const PlatformState& current, const cueing::CueInput& input) {
  if (!configured_) return;
  const MpcSettings& s = settings_;
  state_ = current;
  // The present roll and pitch are taken over by the tilt parts (unfelt), yaw by ψ.
  angle_parts_ = {0.0, 0.0, current.pose(5), current.pose(3), current.pose(4)};
  u_applied_.setZero();
  u_applied_(u::kYawRate) = std::clamp(current.velocity(5), s.u_min(2), s.u_max(2));
  u_applied_(u::kRollTiltRate) = std::clamp(current.velocity(3), s.u_min(6), s.u_max(6));
  u_applied_(u::kPitchTiltRate) = std::clamp(current.velocity(4), s.u_min(7), s.u_max(7));
  for (int i = 0; i < 3; ++i)
    u_applied_(u::kAx + i) = std::clamp(current.acceleration(i), s.u_min(3 + i), s.u_max(3 + i));
  u_previous_ = u_applied_;
  u_now_ = u_applied_;
  for (auto& guard : canal_guard_) guard.reset();
  tick_canals_.reset();

  // Vestibular states at rest for the present sustained inputs (no start-up transient).
  plant_.setZero();
  const Eigen::Vector3d f_platform(current.acceleration(0) + kGravity * current.pose(4),
                                   current.acceleration(1) - kGravity * current.pose(3), current.acceleration(2));
  VestibularInput w_platform;
  w_platform << f_platform, 0.0, 0.0, 0.0;
  const VestibularState vest_platform = reference_.rest_state(w_platform);
  for (int axis = 0; axis < 3; ++axis) plant_.segment<2>(x::kOtoliths + 2 * axis) = vest_platform.segment<2>(2 * axis);
  plant_ -= head_shift_ * u_applied_;  // the plant's variables (cueing_plant.hpp)
  reference_.reset(input);
  future_.reset();
  prediction_ = prediction::PredictionStatus{};

  moving_ = false;
  stop_pending_ = false;
  stopped_ = false;
  resting_ = false;
  tick_ = 0;
  plan_next_ = -1;
  legs_.reset();
  have_plan_ = false;
  plan_age_ = 0;
  consecutive_failures_ = 0;
  fatal_ = false;
  stats_.preview_unavailable = s.reference_method == ReferenceMethod::kPreview && (!drive_ || drive_->empty());
  solver_.reset_warm_start();
  rest_solver_.reset_warm_start();
}

void MpcCueing::mpc_step(const cueing::CueInput& input) {
  const MpcSettings& s = settings_;
  // State feedback of the integrated platform motion into the model.
  plant_(x::kRollRotation) = angle_parts_[0];
  plant_(x::kPitchRotation) = angle_parts_[1];
  plant_(x::kYaw) = angle_parts_[2];
  plant_(x::kRollTilt) = angle_parts_[3];
  plant_(x::kPitchTilt) = angle_parts_[4];
  for (int axis = 0; axis < 3; ++axis) {
    plant_(x::kPx + 2 * axis) = state_.pose(axis);
    plant_(x::kVx + 2 * axis) = state_.velocity(axis);
  }
  xi_.head<kStates>() = plant_;
  xi_.tail<kInputs>() = u_applied_;
  if (stop_pending_) {
    // The car has just come to a standstill: the reference is from now on the simulator driver's
    // own after-effect plus the response to whatever the car does from here (see the header).
    reference_.take_platform_state(plant_ + head_shift_ * u_applied_);  // the otoliths' own states
    stop_pending_ = false;
    stopped_ = true;
  }
  reference_.build(input, &future_, drive_.get(), drive_tick_);
  report_prediction();
  // Standing still: the standstill cost; a new plan starts cold when the cost changes.
  const bool rest = !moving_ && stopped_;
  if (rest != resting_) {
    resting_ = rest;
    (rest ? rest_solver_ : solver_).reset_warm_start();
  }
  legs_.age_plan();
  qp::QpSolver& solver = rest ? rest_solver_ : solver_;
  const CondensedCost& cost = rest ? rest_cost_ : drive_cost_;

  // The slacks' rows of F_ξ, F_r and F_u are zero (cost.hpp): only the moves' rows are multiplied
  // (F_r is n × 6·Hp: with the false-cue slacks more than half of it is those zeros).
  const int moves = linear_rows_;
  f_.head(moves).noalias() = cost.f_xi.topRows(moves) * xi_;
  f_.head(moves).noalias() -= cost.f_ref.topRows(moves) * reference_.felt();
  f_.head(moves).noalias() += cost.f_u.topRows(moves) * u_applied_;
  f_.tail(f_.size() - moves).setZero();
  f_ += cost.f_const;
  rows_.set_state_bounds(xi_, u_applied_);
  rows_.set_false_cue_bounds(xi_, reference_.felt());
  // The body-rate rows about the attitude predicted for each move: the present one for the first,
  // the last solved plan's for the instant each later move starts (its last step held beyond its
  // end), or the present one when there is no plan.
  if (have_plan_) ++plan_age_;
  for (int j = 0; j < s.hu; ++j) {
    const int first = s.move_start[static_cast<std::size_t>(j)];
    if (first == 0 || !have_plan_) {
      move_attitude_(2 * j) = state_.pose(3);
      move_attitude_(2 * j + 1) = state_.pose(4);
    } else {
      const int i = std::min(first + plan_age_ - 1, s.hp - 1);
      move_attitude_.segment<2>(2 * j).noalias() = psi_attitude_.middleRows<2>(2 * i) * plan_xi_;
      move_attitude_.segment<2>(2 * j).noalias() += theta_attitude_.middleRows<2>(2 * i) * plan_;
    }
  }
  rows_.set_body_rate_rows(move_attitude_);
  update_body_rate_rows(solver);
  rows_.set_yaw_leak_bounds(u_applied_);  // kept by the fallbacks below (the predicted attitude's share)
  rows_.set_rate_bounds(u_applied_, reference_.rates(), reference_.felt(), canal_guard_, &tick_canals_);
  if (legs_.enabled()) legs_.set_rows(solver, rows_, xi_, state_.pose, plan_);
  rows_.keep_plain();
  const bool signed_bounds = rows_.set_felt_sign_bounds(u_applied_, reference_.felt());
  solver.update_linear_term(f_);
  solver.update_constraint_bounds(rows_.lower(), rows_.upper());
  stats_.last_solve_time_s = 0.0;
  stats_.last_iterations = 0;
  qp::SolveStatus status =
      legs_.solve(solver, rows_, stats_.last_solve_time_s, stats_.last_iterations, stats_.leg_rounds);
  bool sign_relaxed = false;
  if (status == qp::SolveStatus::kInfeasible && signed_bounds) {
    // The workspace comes first: stopping short of a bound may need the acceleration the felt-sign
    // bounds forbid (the cab moving back to render braking is stopped by accelerating forward).
    ++stats_.felt_sign_relaxed;
    sign_relaxed = true;
    rows_.relax();
    solver.update_constraint_bounds(rows_.lower(), rows_.upper());
    status = legs_.solve(solver, rows_, stats_.last_solve_time_s, stats_.last_iterations, stats_.leg_rounds);
  }
  if (status == qp::SolveStatus::kInfeasible && s.rotation_felt_fraction > 0.0) {
    // Then the felt rotation: the three body-rate rows of a move share the yaw and the tilts'
    // inputs, so their relaxation by reach need not leave a feasible point with the Euler-rate,
    // workspace and leg rows; the step is solved again with the rows about neutral (ω ≈ β̇: each
    // axis on its own inputs, feasible by the relaxation). (Widened to hold the present rates, and
    // then dropped for the step, the yaw rendering of a corner ran on unbounded: 173 and 179 false
    // yaw samples on mixed-drive with the thesis weights.)
    ++stats_.body_rate_relaxed;
    move_attitude_.setZero();
    rows_.set_body_rate_rows(move_attitude_);
    update_body_rate_rows(solver);
    rows_.set_rate_bounds(u_applied_, reference_.rates(), reference_.felt(), canal_guard_, nullptr);
    solver.update_constraint_bounds(rows_.lower(), rows_.upper());
    status = legs_.solve(solver, rows_, stats_.last_solve_time_s, stats_.last_iterations, stats_.leg_rounds);
  }
  // The first move's bounds over the loop ticks it commits (tick_canals.hpp) come last: where the
  // solution keeps them it is the QP's with them too; where not, the step is solved again with them,
  // and where they leave no feasible point (tighter than the guard's where the felt rate is at the
  // band's edge, with the other body rows sharing the yaw and the tilts) the solution without them
  // stands. Solving with them first and again without where infeasible cost a second solve on 4.5 %
  // of the slalom's steps with a 4 s preview, after 29–61 iterations each (its step p99 401 → 755 µs,
  // docs/results/benchmarks.md#the-tick-bounds-solved-last-2026-12-25).
  const Eigen::VectorXd* solution = &solver.solution();
  qp::SolveInfo info = solver.info();
  if (status == qp::SolveStatus::kSolved && !rows_.tick_bounds_hold(solver.solution())) {
    tick_fallback_ = solver.solution();
    rows_.apply_tick_bounds(true);
    solver.update_constraint_bounds(rows_.lower(), rows_.upper());
    ++stats_.tick_rows_solves;
    // From the solution without them a feasible solve with them took 0–6 active-set iterations
    // (8,085 of them, the ten built-in drives causal, with 0.5 s and with 4 s of preview); one that
    // ends infeasible took 3–61 (7.5 µs each). Cut short at kTickSolveIterations it counts as
    // infeasible.
    const int iterations_before = stats_.last_iterations;
    const int iteration_cap = solver.settings().max_iterations;
    solver.settings().max_iterations = std::min(iteration_cap, kTickSolveIterations);
    status = legs_.solve(solver, rows_, stats_.last_solve_time_s, stats_.last_iterations, stats_.leg_rounds);
    bool relaxed_here = false;
    if (status == qp::SolveStatus::kInfeasible && signed_bounds && !sign_relaxed) {
      // The felt rotation before the felt sign: with them, without the felt-sign bounds.
      ++stats_.felt_sign_relaxed;
      relaxed_here = true;
      rows_.relax();
      rows_.apply_tick_bounds(true);
      solver.update_constraint_bounds(rows_.lower(), rows_.upper());
      status = legs_.solve(solver, rows_, stats_.last_solve_time_s, stats_.last_iterations, stats_.leg_rounds);
    }
    solver.settings().max_iterations = iteration_cap;
    stats_.tick_rows_iterations += stats_.last_iterations - iterations_before;
    if (status == qp::SolveStatus::kSolved) {
      info = solver.info();
    } else if (status != qp::SolveStatus::kNonConvex && status != qp::SolveStatus::kInvalidInput) {
      ++stats_.tick_rows_relaxed;
      rows_.apply_tick_bounds(false);
      if (relaxed_here) rows_.set_felt_sign_bounds(u_applied_, reference_.felt());  // the fallback's own
      status = qp::SolveStatus::kSolved;
      solution = &tick_fallback_;
    }
  }
  ++stats_.solves;
  ++stats_.status_counts[static_cast<std::size_t>(status)];
  if (observer_) {
    observer_(QpRecord{&cost.h, &rows_.matrix(), &f_, &lb_, &ub_, &rows_.lower(), &rows_.upper(), solution, info});
  }

  Input u_new;
  if (status == qp::SolveStatus::kSolved) {
    plan_ = solution->head(plan_.size());
    if (legs_.enabled()) legs_.plan_solved(xi_);
    plan_xi_ = xi_;
    have_plan_ = true;
    plan_age_ = 0;
    u_new = u_applied_ + plan_.head<kInputs>();
    plan_next_ = 1;
    consecutive_failures_ = 0;
  } else if (status == qp::SolveStatus::kNonConvex || status == qp::SolveStatus::kInvalidInput) {
    fatal_ = true;
    return;
  } else {
    ++stats_.fallback_steps;
    ++consecutive_failures_;
    // The next move of the last solved plan, if it has one starting now; else hold what it held;
    // with no plan at all, brake every input towards zero within the move bounds.
    if (plan_next_ >= 0) {
      u_new = u_applied_;
      for (int j = 0; j < s.hu; ++j)
        if (s.move_start[static_cast<std::size_t>(j)] == plan_next_) u_new += plan_.segment<kInputs>(kInputs * j);
      ++plan_next_;
      if (plan_next_ >= s.hp) plan_next_ = -1;
    } else {
      u_new = u_applied_ - u_applied_.cwiseMax(-s.du_max).cwiseMin(s.du_max);
    }
    u_new = u_new.cwiseMax(s.u_min).cwiseMin(s.u_max);
  }
  // The model's own vestibular states advance with the applied ramp: ξ⁺ = Aξ ξ + Bξ Δu.
  plant_ = (ad_ * plant_ + bd_ * u_applied_ + b1_ * (u_new - u_applied_)).eval();
  apply_move(u_new);
}

// What the reference of this step predicts the car driver to feel at PredictionStatus::kAheadS (the
// reference's steps, linearly interpolated where an instant falls between two), and from what.
void MpcCueing::report_prediction() {
  prediction::PredictionStatus& r = prediction_;
  ++r.steps;
  r.predictor = future_.predictor();
  ++r.steps_by_predictor[static_cast<std::size_t>(r.predictor)];
  r.preview_weight = future_.preview_weight();
  r.route_weight = (1.0 - r.preview_weight) * future_.route_weight();
  r.pedal_weight = future_.pedal_weight();
  r.route_confidence = future_.route_confidence();
  r.preview = future_.preview_verdict();
  r.preview_verdicts = future_.preview_verdicts();
  const Eigen::VectorXd& felt = reference_.car_felt();  // against what the car's driver feels
  for (std::size_t j = 0; j < r.kAheadS.size(); ++j) {
    const double x = r.kAheadS[j] / settings_.ts - 1.0;  // reference step index (step i: t + (i+1)·Ts)
    const auto i0 = static_cast<int>(std::floor(x + 1e-9));
    const double u = std::max(0.0, x - i0);
    const int i1 = u > 1e-9 ? i0 + 1 : i0;
    r.has_ahead[j] = i0 >= 0 && i1 < settings_.hp;
    if (!r.has_ahead[j]) continue;
    // (ω̂, f̂) per step in the reference; (f̂, ω̂) in the report.
    const Eigen::Matrix<double, 6, 1> a = felt.segment<6>(6 * i0), b = felt.segment<6>(6 * i1);
    const Eigen::Matrix<double, 6, 1> v = (1.0 - u) * a + u * b;
    r.felt_ahead[j] << v.tail<3>(), v.head<3>();
  }
}

void MpcCueing::update_body_rate_rows(qp::QpSolver& solver) const {
  for (int j = 0; j < settings_.hu; ++j)
    solver.update_constraint_rows(body_rate_basis_[static_cast<std::size_t>(j)], rows_.body_map(j),
                                  rows_.layout().body_rate_row(j, 0));
}

void MpcCueing::apply_move(const Input& u_new) {
  u_previous_ = u_applied_;
  u_now_ = u_applied_;
  u_applied_ = u_new;
}

cueing::StepResult MpcCueing::update(const cueing::CueInput& input, double dt, PlatformState& command) {
  const MpcSettings& s = settings_;
  if (!configured_ || std::abs(dt - s.dt) > 1e-9 * s.dt) return cueing::StepResult::kError;
  // The car driver's felt state advances at the loop rate with what the driver feels now.
  if (!reference_.advance(input)) return cueing::StepResult::kError;
  future_.observe(input, view_);
  view_ = prediction::FutureView{};  // the preview it points to lives this tick only
  if (s.standstill_speed > 0.0) {
    const bool standing = input.velocity.norm() < s.standstill_speed;
    stop_pending_ = standing && (moving_ || stop_pending_);
    moving_ = !standing;
    if (moving_) stopped_ = false;
  }

  if (tick_ == 0) {
    mpc_step(input);
    if (fatal_ || consecutive_failures_ > s.max_consecutive_failures) return cueing::StepResult::kError;
  }
  tick_ = (tick_ + 1) % s.steps_per_mpc;
  ++drive_tick_;

  // Integrate one loop period of the input ramp exactly: over the first ramp_ticks ticks every input
  // ramps from u(k−1) to u(k) (slope j), then is held, so accelerations and rates are continuous and
  // the pose at the end of the interval is the plant's.
  // tick_ is now the index of the next tick; this one is tick_ − 1 of the interval (mod steps).
  const int this_tick = (tick_ + s.steps_per_mpc - 1) % s.steps_per_mpc;
  const bool ramping = this_tick < s.ramp_ticks;
  const Input slope = ramping ? Input((u_applied_ - u_previous_) / (s.ramp_ticks * s.dt)) : Input::Zero();
  const bool last_tick = this_tick == s.ramp_ticks - 1;
  for (int axis = 0; axis < 3; ++axis) {
    const int in = u::kAx + axis;
    const double a = u_now_(in), j = slope(in);
    state_.pose(axis) += state_.velocity(axis) * dt + 0.5 * a * dt * dt + j * dt * dt * dt / 6.0;
    state_.velocity(axis) += a * dt + 0.5 * j * dt * dt;
  }
  double alpha[5];
  for (int k = 0; k < 5; ++k) {
    const int in = kAnglePartInput[k];
    alpha[k] = slope(in);
    angle_parts_[static_cast<std::size_t>(k)] += u_now_(in) * dt + 0.5 * alpha[k] * dt * dt;
  }
  if (last_tick)
    u_now_ = u_applied_;  // exactly the move at the sample instant
  else
    u_now_ += slope * dt;
  for (int axis = 0; axis < 3; ++axis) state_.acceleration(axis) = u_now_(u::kAx + axis);
  state_.pose(3) = angle_parts_[0] + angle_parts_[3];
  state_.pose(4) = angle_parts_[1] + angle_parts_[4];
  state_.pose(5) = angle_parts_[2];
  state_.velocity(3) = u_now_(u::kRollRate) + u_now_(u::kRollTiltRate);
  state_.velocity(4) = u_now_(u::kPitchRate) + u_now_(u::kPitchTiltRate);
  state_.velocity(5) = u_now_(u::kYawRate);
  state_.acceleration(3) = alpha[0] + alpha[3];
  state_.acceleration(4) = alpha[1] + alpha[4];
  state_.acceleration(5) = alpha[2];
  // The canals on the command's body rates, ω = R(φ, θ)·β̇ (what the evaluator feels).
  const Vec3 body = frames::body_rates(state_.pose.segment<3>(3), state_.velocity.segment<3>(3));
  for (int axis = 0; axis < 3; ++axis) canal_guard_[static_cast<std::size_t>(axis)].advance(body(axis));
  tick_canals_.advance(body);
  command = state_;
  return command.all_finite() ? cueing::StepResult::kOk : cueing::StepResult::kError;
}

}  // namespace otolith::mpc

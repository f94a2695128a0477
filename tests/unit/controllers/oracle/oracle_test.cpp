// The oracle (controllers/oracle): its plant against the evaluator's vestibular model, its QP
// against optimality conditions derived without IPOPT (the unconstrained normal equations by LDLT,
// the project's own dense QP solver where a bound binds), and its defining property on a drive:
// no causal algorithm feels better, from neutral rest to neutral rest, inside every limit, with
// the safety limiter idle.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <random>

#include "controllers/evaluation/evaluation.hpp"
#include "controllers/oracle/oracle_cueing.hpp"
#include "controllers/qp/qp_solver.hpp"
#include "controllers/registry/algorithm_registry.hpp"
#include "controllers/vehicle/scenarios.hpp"
#include "tests/unit/support/allocation_counter.hpp"

using namespace otolith;
using oracle::OraclePlant;
using oracle::OracleProblem;

namespace {
constexpr double kDeg = M_PI / 180.0;

// A drive at 100 Hz at the driver's head: rest, then f_y(t) and ω_x(t) as given, then rest.
std::vector<VehicleSample> drive(double duration_s, double (*fy)(double), double (*wx)(double)) {
  std::vector<VehicleSample> d;
  for (int k = 0; k * 0.01 <= duration_s + 1e-9; ++k) {
    VehicleSample s;
    s.t = k * 0.01;
    s.specific_force.y() = fy(s.t);
    s.angular_velocity.x() = wx(s.t);
    d.push_back(s);
  }
  return d;
}
double bump(double t, double t0, double t1) {  // smooth 0→1→0 over [t0, t1]
  if (t <= t0 || t >= t1) return 0.0;
  const double x = (t - t0) / (t1 - t0);
  return std::pow(std::sin(M_PI * x), 2);
}

// The QP condensed onto the inputs: z = S·u (x_0 = 0, the dynamics eliminated). Independent of
// IPOPT: only the problem's transition A, B (the plant's, with the tick-sampled canal rows) and the
// sparse problem's data are used.
struct Condensed {
  Eigen::MatrixXd s;  // n_z × n_u
  Eigen::MatrixXd h;  // n_u × n_u
  Eigen::VectorXd c;
  std::vector<int> inputs;  // z index of each u
};
Condensed condense(const OracleProblem& p) {
  const int N = p.nodes, nx = OraclePlant::kStates, nu = OraclePlant::kInputs;
  Condensed r;
  r.s = Eigen::MatrixXd::Zero(p.qp.variables, nu * N);
  Eigen::MatrixXd x = Eigen::MatrixXd::Zero(nx, nu * N);  // x_j as a function of u
  for (int j = 0; j < N; ++j) {
    r.s.block(OracleProblem::state_index(j, 0), 0, nx, nu * N) = x;
    for (int i = 0; i < nu; ++i) {
      r.s(OracleProblem::input_index(j, i), nu * j + i) = 1.0;
      r.inputs.push_back(OracleProblem::input_index(j, i));
    }
    Eigen::MatrixXd next = p.a * x;
    next.block(0, nu * j, nx, nu) += p.b;
    x = next;
  }
  r.s.block(OracleProblem::state_index(N, 0), 0, nx, nu * N) = x;
  Eigen::MatrixXd hz = Eigen::MatrixXd::Zero(p.qp.variables, p.qp.variables);
  for (const auto& t : p.qp.hessian) {
    hz(t.row, t.col) += t.value;
    if (t.row != t.col) hz(t.col, t.row) += t.value;
  }
  r.h = r.s.transpose() * hz * r.s;
  r.h = 0.5 * (r.h + r.h.transpose()).eval();
  r.c = r.s.transpose() * p.qp.linear;
  return r;
}

oracle::OracleSettings small_settings() {
  oracle::OracleSettings s;
  s.sample_time_s = 0.05;
  return s;
}

double fy_gentle(double t) {
  return 0.3 * bump(t, 0.3, 1.3);
}
double wx_gentle(double t) {
  return 1.0 * kDeg * bump(t, 0.2, 0.8);
}
double fy_sustained(double t) {
  return 2.5 * bump(t, 0.1, 1.4);
}
double zero(double) {
  return 0.0;
}
}  // namespace

// The discrete plant (exact ZOH of the whole chain) felt signals against the evaluator's vestibular
// model fed, at 1 kHz, with the exact head motion of the same platform trajectory (small angles).
TEST(OraclePlant, FeltSignalsMatchTheVestibularModelOnAPitchAndSurgeManoeuvre) {
  const auto vest = vestibular::reid_nahon_parameters();
  const Vec3 r(0.0, 0.0, -1.0);
  const double ts = 0.05;
  const OraclePlant dut = oracle::make_plant(vest, r, ts);
  // GIVEN piecewise-constant pitch and surge accelerations over 40 steps.
  std::vector<double> pitch_acc(40), surge_acc(40);
  for (int j = 0; j < 40; ++j) {
    pitch_acc[j] = 0.3 * std::sin(0.4 * j);
    surge_acc[j] = j < 20 ? 0.8 : -0.5;
  }
  // The plant's outputs at the nodes.
  std::vector<Eigen::VectorXd> node_output, node_state;
  Eigen::VectorXd x = Eigen::VectorXd::Zero(OraclePlant::kStates);
  for (int j = 0; j < 40; ++j) {
    Eigen::VectorXd u = Eigen::VectorXd::Zero(6);
    u(0) = surge_acc[j];
    u(4) = pitch_acc[j];
    x = (dut.a * x + dut.b * u).eval();
    node_output.push_back(dut.c * x);
    node_state.push_back(x);
  }
  // The reference: 1 ms steps; step() returns the output before its input, so the call at
  // i = 50·(j+1) gives the state at node j+1. Inputs at the middle of each millisecond.
  vestibular::VestibularSystem reference(vest, 0.001, false);
  const double h = 0.001;
  double theta = 0.0, theta_rate = 0.0, vx = 0.0;
  double max_err_f = 0.0, max_err_w = 0.0, max_f = 0.0, max_w = 0.0;
  for (int i = 0; i <= 2000; ++i) {
    const int j = i / 50;
    const double acc = j < 40 ? pitch_acc[j] : 0.0, surge = j < 40 ? surge_acc[j] : 0.0;
    const double theta_mid = theta + theta_rate * h / 2 + acc * h * h / 8;
    const double rate_mid = theta_rate + acc * h / 2;
    // The head: f = (a_x + gθ + θ̈·r_z, 0, −g), ω_y = θ̇.
    const vestibular::Sensation felt =
        reference.step(Vec3(surge + kGravity * theta_mid + acc * r.z(), 0.0, -kGravity), Vec3(0.0, rate_mid, 0.0));
    if (i > 0 && i % 50 == 0) {
      const Eigen::VectorXd& y = node_output[static_cast<std::size_t>(j - 1)];
      const Eigen::VectorXd& xs = node_state[static_cast<std::size_t>(j - 1)];
      max_err_f = std::max(max_err_f, std::abs(y(0) - felt.specific_force.x()));
      max_err_w = std::max(max_err_w, std::abs(y(4) - felt.angular_velocity.y()));
      max_f = std::max(max_f, std::abs(felt.specific_force.x()));
      max_w = std::max(max_w, std::abs(felt.angular_velocity.y()));
      // The kinematic states the plant integrates exactly.
      EXPECT_NEAR(xs(OraclePlant::position(4)), theta, 1e-9);
      EXPECT_NEAR(xs(OraclePlant::velocity(4)), theta_rate, 1e-9);
      EXPECT_NEAR(xs(OraclePlant::velocity(0)), vx, 1e-9);
    }
    theta += theta_rate * h + 0.5 * acc * h * h;
    theta_rate += acc * h;
    vx += surge * h;
  }
  ASSERT_GT(max_f, 0.1);
  ASSERT_GT(max_w, 0.01);
  // Midpoint inputs at 1 ms against the exact ZOH chain: agreement to 0.5 %.
  EXPECT_LT(max_err_f, 0.005 * max_f);
  EXPECT_LT(max_err_w, 0.005 * max_w);
}

TEST(OracleProblem, ObjectiveIsTheModelsFeltMeanSquareWithoutRegularization) {
  auto s = small_settings();
  s.regularization = 0.0;
  const auto p = oracle::build_problem(drive(2.0, fy_gentle, wx_gentle), 0.01, platform::chalmers_workspace(),
                                       vestibular::reid_nahon_parameters(), s);
  std::mt19937 rng(7);
  std::normal_distribution<double> n01;
  for (int trial = 0; trial < 3; ++trial) {
    Eigen::VectorXd z(p.qp.variables);
    for (Eigen::Index i = 0; i < z.size(); ++i) z(i) = 0.1 * n01(rng);
    EXPECT_NEAR(p.qp.objective(z), p.model_felt_mean_square(z), 1e-9 * p.model_felt_mean_square(z));
  }
}

// (a) No constraint active: IPOPT's solution satisfies the normal equations of the equality-
// constrained QP (condensed; terminal rest as equalities, solved in their null space by LDLT).
TEST(OracleSolve, UnconstrainedCaseSatisfiesTheNormalEquations) {
  const auto s = small_settings();
  const auto p = oracle::build_problem(drive(2.0, fy_gentle, wx_gentle), 0.01, platform::chalmers_workspace(),
                                       vestibular::reid_nahon_parameters(), s);
  oracle::IpoptOptions o;
  o.tolerance = 1e-10;
  const auto r = oracle::solve_with_ipopt(p.qp, o);
  ASSERT_TRUE(r.solved) << r.status;
  // THEN no inequality is near its bound (the premise of the test).
  const Eigen::VectorXd g = p.qp.constraint_values(r.x);
  const int dynamics_rows = OraclePlant::kStates * p.nodes;
  for (int i = dynamics_rows; i < p.qp.constraints; ++i) {
    EXPECT_GT(p.qp.constraint_upper(i) - g(i), 1e-3) << i;
    EXPECT_GT(g(i) - p.qp.constraint_lower(i), 1e-3) << i;
  }
  for (int j = 1; j < p.nodes; ++j)
    for (int i = 0; i < 12; ++i) {
      const int v = OracleProblem::state_index(j, i);
      EXPECT_GT(p.qp.upper(v) - r.x(v), 1e-3) << v;
      EXPECT_GT(r.x(v) - p.qp.lower(v), 1e-3) << v;
    }
  const auto c = condense(p);
  // Terminal rest: platform positions and velocities at node N are 0 — 12 equality rows T u = 0.
  Eigen::MatrixXd t(12, c.s.cols());
  for (int i = 0; i < 12; ++i) t.row(i) = c.s.row(OracleProblem::state_index(p.nodes, i));
  const Eigen::MatrixXd z_basis = Eigen::FullPivLU<Eigen::MatrixXd>(t).kernel();
  ASSERT_EQ(z_basis.cols(), c.s.cols() - 12);
  const Eigen::MatrixXd hr = z_basis.transpose() * c.h * z_basis;
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(hr);
  ASSERT_EQ(ldlt.info(), Eigen::Success);
  const Eigen::VectorXd u = z_basis * ldlt.solve(-z_basis.transpose() * c.c);
  Eigen::VectorXd u_ipopt(c.inputs.size());
  for (std::size_t i = 0; i < c.inputs.size(); ++i) u_ipopt(static_cast<Eigen::Index>(i)) = r.x(c.inputs[i]);
  EXPECT_LT((u_ipopt - u).lpNorm<Eigen::Infinity>(), 1e-5 * std::max(1.0, u.lpNorm<Eigen::Infinity>()));
  ASSERT_GT(u.lpNorm<Eigen::Infinity>(), 1e-3);  // a non-trivial motion
  // And its states follow the dynamics (z = S u).
  EXPECT_LT((r.x - c.s * u_ipopt).lpNorm<Eigen::Infinity>(), 1e-7);
}

// (b) A position bound binds: IPOPT against the project's dense Goldfarb–Idnani solver on the
// condensed problem with every bound and inequality as general constraints.
TEST(OracleSolve, BindingPositionBoundMatchesTheDenseQpSolver) {
  auto limits = platform::chalmers_workspace();
  limits[Dof::kSway].position_min = -0.03;
  limits[Dof::kSway].position_max = 0.03;
  const auto s = small_settings();
  const auto p =
      oracle::build_problem(drive(1.5, fy_sustained, zero), 0.01, limits, vestibular::reid_nahon_parameters(), s);
  oracle::IpoptOptions o;
  o.tolerance = 1e-10;
  const auto r = oracle::solve_with_ipopt(p.qp, o);
  ASSERT_TRUE(r.solved) << r.status;

  const auto c = condense(p);
  const int nu = static_cast<int>(c.s.cols());
  std::vector<Eigen::VectorXd> rows;
  std::vector<double> lo, hi;
  auto add = [&](const Eigen::VectorXd& a, double l, double h) {
    rows.push_back(a);
    lo.push_back(l);
    hi.push_back(h);
  };
  // State bounds (inputs are boxes).
  std::vector<bool> is_input(static_cast<std::size_t>(p.qp.variables), false);
  for (int i : c.inputs) is_input[static_cast<std::size_t>(i)] = true;
  for (int i = OraclePlant::kStates; i < p.qp.variables; ++i) {
    if (is_input[static_cast<std::size_t>(i)]) continue;
    const double l = p.qp.lower(i), h = p.qp.upper(i);
    if (l <= -1e19 && h >= 1e19) continue;
    add(c.s.row(i).transpose(), l, h);
  }
  // Inequality rows of J (the dynamics rows vanish identically on z = S u).
  Eigen::MatrixXd jd = Eigen::MatrixXd::Zero(p.qp.constraints, p.qp.variables);
  for (const auto& t : p.qp.jacobian) jd(t.row, t.col) += t.value;
  const Eigen::MatrixXd js = jd * c.s;
  for (int i = OraclePlant::kStates * p.nodes; i < p.qp.constraints; ++i)
    add(js.row(i).transpose(), p.qp.constraint_lower(i), std::min(p.qp.constraint_upper(i), 1e20));
  Eigen::MatrixXd a(static_cast<Eigen::Index>(rows.size()), nu);
  Eigen::VectorXd lba(a.rows()), uba(a.rows()), lb(nu), ub(nu);
  for (std::size_t i = 0; i < rows.size(); ++i) {
    a.row(static_cast<Eigen::Index>(i)) = rows[i].transpose();
    lba(static_cast<Eigen::Index>(i)) = std::max(lo[i], -1e20);
    uba(static_cast<Eigen::Index>(i)) = hi[i];
  }
  for (int i = 0; i < nu; ++i) {
    lb(i) = p.qp.lower(c.inputs[static_cast<std::size_t>(i)]);
    ub(i) = p.qp.upper(c.inputs[static_cast<std::size_t>(i)]);
  }
  qp::QpSolver dense;
  qp::SolverSettings qs;
  qs.max_iterations = 5000;
  ASSERT_EQ(dense.setup(c.h, a, qs), qp::SetupStatus::kOk);
  dense.update_linear_term(c.c);
  dense.update_bounds(lb, ub);
  dense.update_constraint_bounds(lba, uba);
  ASSERT_EQ(dense.solve(false), qp::SolveStatus::kSolved);
  const Eigen::VectorXd u = dense.solution();

  Eigen::VectorXd u_ipopt(nu);
  for (int i = 0; i < nu; ++i) u_ipopt(i) = r.x(c.inputs[static_cast<std::size_t>(i)]);
  // The premise: sway is held at its bound (at rest at a node, the braking rows keep it
  // a_max·dt² inside p_max(1 − margin); the Bézier rows bound it between the nodes).
  double peak = 0.0;
  for (int j = 1; j < p.nodes; ++j)
    peak = std::max(peak, std::abs(r.x(OracleProblem::state_index(j, OraclePlant::position(1)))));
  const double top = 0.03 * (1.0 - s.margin) - limits[Dof::kSway].acceleration * 1e-4;
  EXPECT_NEAR(peak, top, 1e-5);
  // Same optimum: objective (½uᵀHu + cᵀu + c₀) and minimiser.
  const double f_dense = 0.5 * u.dot(c.h * u) + c.c.dot(u) + p.qp.constant;
  const double f_ipopt = 0.5 * u_ipopt.dot(c.h * u_ipopt) + c.c.dot(u_ipopt) + p.qp.constant;
  EXPECT_NEAR(f_ipopt, f_dense, 1e-7 * std::abs(f_dense));
  EXPECT_LT((u_ipopt - u).lpNorm<Eigen::Infinity>(), 1e-3 * u.lpNorm<Eigen::Infinity>());
}

namespace {
// These drives turn about one axis at a time (pitch on the step brake, roll on the sway drives), where
// ω = β̇ exactly: the second solve about the first (rotation_relinearizations, default 1) finds the
// same plan (step-brake: the same felt score to 1e-15) at twice the time, so it is left out here;
// body_rate_rule_test.cpp tests it on a drive that yaws while pitched.
std::unique_ptr<oracle::OracleCueing> configured_oracle(const cueing::CueingContext& context,
                                                        std::map<std::string, ParameterValue> overrides = {}) {
  ParameterValue once;
  once.numbers = {0.0};
  overrides.emplace("rotation_relinearizations", once);
  auto dut = std::make_unique<oracle::OracleCueing>();
  dut->configure(context, ParameterValues::resolve(oracle::OracleCueing::specs(), overrides));
  return dut;
}
}  // namespace

// (c) + (d) on a built-in scenario, through the engine and the evaluator like `otolith eval`.
TEST(OracleCueing, FeelsBetterThanEveryCausalAlgorithmFromRestToRestInsideEveryLimit) {
  evaluation::EvaluationSettings settings;
  settings.engine.vehicle_head_offset_m = Vec3(0.0, -0.37, -0.65);
  const auto motion = vehicle::generate_scenario("step-brake", 100.0);
  auto dut = configured_oracle(settings.context);
  const auto r = evaluation::evaluate(motion, std::move(dut), settings);

  // (d) Every limit respected, the limiter idle, no fault.
  EXPECT_EQ(r.violations, 0);
  EXPECT_EQ(r.limiter_active_samples, 0);
  for (const auto& s : r.samples) ASSERT_NE(s.mode, cueing::CueingMode::kFault) << s.t;
  const auto& limits = settings.context.limits;
  for (std::size_t k = 0; k < r.samples.size(); ++k) {
    const PlatformState& c = r.samples[k].command;
    for (std::size_t i = 0; i < kDofCount; ++i) {
      const auto e = static_cast<Eigen::Index>(i);
      ASSERT_LE(c.pose(e), limits.dof[i].position_max * (1 - 0.004)) << kDofNames[i] << " " << k;
      ASSERT_GE(c.pose(e), limits.dof[i].position_min * (1 - 0.004)) << kDofNames[i] << " " << k;
      ASSERT_LE(std::abs(c.velocity(e)), limits.dof[i].velocity * (1 - 0.004)) << kDofNames[i] << " " << k;
      ASSERT_LE(std::abs(c.acceleration(e)), limits.dof[i].acceleration * (1 - 0.004)) << kDofNames[i] << " " << k;
    }
  }
  // It moves (the workspace is used), starts and ends at neutral rest.
  double used = 0.0;
  for (std::size_t i = 0; i < kDofCount; ++i) used = std::max(used, r.workspace.position[i]);
  EXPECT_GT(used, 0.3);
  const PlatformState& first = r.samples.front().command;
  EXPECT_LT(first.pose.cwiseAbs().maxCoeff(), 5e-4);  // one tick of motion from rest
  EXPECT_LT(first.velocity.cwiseAbs().maxCoeff(), 0.1);
  const PlatformState& last = r.samples.back().command;
  EXPECT_LT(last.pose.cwiseAbs().maxCoeff(), 1e-6);  // IPOPT satisfies the dynamics to ~1e-9
  EXPECT_LT(last.velocity.cwiseAbs().maxCoeff(), 1e-6);

  // (c) No causal algorithm feels better on this drive and rig.
  for (const auto& name : cueing::algorithm_names()) {
    auto other = cueing::make_algorithm(name);
    other->configure(settings.context, ParameterValues::resolve(other->parameter_specs(), {}));
    const auto o = evaluation::evaluate(motion, std::move(other), settings);
    EXPECT_LT(r.felt_score, o.felt_score) << name;
  }
}

TEST(OracleCueing, IsEvalOnlyAndReplaysItsPlanWithoutAllocating) {
  for (const auto& n : cueing::algorithm_names()) EXPECT_NE(n, "oracle");
  EXPECT_EQ(cueing::make_algorithm("oracle"), nullptr);
  cueing::CueingContext context;
  auto dut = configured_oracle(context);
  PlatformState command;
  cueing::CueInput in;
  dut->activate(PlatformState{}, in);
  EXPECT_EQ(dut->update(in, 0.01, command), cueing::StepResult::kError);  // no drive, no plan
  auto d = std::make_shared<std::vector<cueing::CueInput>>(drive(2.0, fy_gentle, wx_gentle));
  dut->set_known_drive(d);
  dut->activate(PlatformState{}, in);
  {
    otolith::testing::AllocationGuard guard;
    for (std::size_t k = 0; k < d->size() + 10; ++k) ASSERT_EQ(dut->update(in, 0.01, command), cueing::StepResult::kOk);
    EXPECT_EQ(guard.count(), 0u);
  }
  // The plan at the loop rate is the QP's solution at its nodes (command k = state at t_(k+1)).
  const auto& p = dut->problem();
  for (int j = 1; j < p.nodes; ++j)
    for (int dof = 0; dof < 6; ++dof) {
      const auto& c = dut->plan()[static_cast<std::size_t>(j * p.steps_per_node - 1)];
      EXPECT_NEAR(c.pose(dof), dut->solution()(OracleProblem::state_index(j, OraclePlant::position(dof))), 1e-12);
      EXPECT_NEAR(c.velocity(dof), dut->solution()(OracleProblem::state_index(j, OraclePlant::velocity(dof))), 1e-12);
    }
  // Activated away from rest, it refuses (its plan starts at neutral rest).
  PlatformState moved;
  moved.pose(0) = 0.01;
  dut->activate(moved, in);
  EXPECT_EQ(dut->update(in, 0.01, command), cueing::StepResult::kError);
}

TEST(OracleCueing, RejectsBadParametersAndReportsAnIpoptFailureAsAnError) {
  cueing::CueingContext context;
  ParameterValue ts;
  ts.numbers = {0.015};  // not a multiple of 10 ms
  EXPECT_THROW(configured_oracle(context, {{"sample_time_s", ts}}), ParameterError);
  ParameterValue iterations;
  iterations.numbers = {1};
  auto dut = configured_oracle(context, {{"max_iterations", iterations}});
  auto d = std::make_shared<std::vector<cueing::CueInput>>(drive(2.0, fy_sustained, wx_gentle));
  try {
    dut->set_known_drive(d);
    FAIL() << "one IPOPT iteration solved the drive";
  } catch (const oracle::OracleError& e) {
    EXPECT_NE(std::string(e.what()).find("Maximum_Iterations_Exceeded"), std::string::npos) << e.what();
  }
  PlatformState command;
  dut->activate(PlatformState{}, cueing::CueInput{});
  EXPECT_EQ(dut->update(cueing::CueInput{}, 0.01, command), cueing::StepResult::kError);
}

namespace {
double fy_long(double t) {
  return 2.5 * bump(t, 0.1, 6.1);
}  // a 6 s corner: worth a fast roll tilt
double fy_hard(double t) {
  return 4.0 * bump(t, 0.1, 8.1);
}  // an 8 s, 0.4 g corner

ParameterValue number_value(double v) {
  ParameterValue p;
  p.numbers = {v};
  return p;
}

// The oracle on `motion` without and with one rule (`parameter` = `value`). The run with the rule
// stays inside every limit with the limiter idle, and feels no better than the unconstrained one
// (its plans are a subset).
struct RuleRuns {
  evaluation::AlgorithmEvaluation free, bound;
};
RuleRuns without_and_with(const std::vector<VehicleSample>& motion, const evaluation::EvaluationSettings& settings,
                          const std::string& parameter, double value) {
  RuleRuns r{
      evaluation::evaluate(motion, configured_oracle(settings.context), settings),
      evaluation::evaluate(motion, configured_oracle(settings.context, {{parameter, number_value(value)}}), settings)};
  EXPECT_EQ(r.bound.violations, 0) << parameter;
  EXPECT_EQ(r.bound.limiter_active_samples, 0) << parameter;
  EXPECT_GE(r.bound.felt_score, r.free.felt_score) << parameter;
  return r;
}
}  // namespace

// rotation_felt_fraction: the oracle of a zero-false-rotation-cue target. On a long sway force with
// no car rotation, the unconstrained optimum tilts in roll faster than the canals' threshold (a false
// roll cue: the yardstick trades it for the force); with the bound no tick has a false rotation cue
// by the evaluator's own count, the felt roll rate at every node stays within the bound, and the
// constrained optimum feels no better than the unconstrained one (it is a subset of its plans).
TEST(OracleCueing, RotationFeltFractionLeavesNoFalseRotationCueAndFeelsNoBetterThanTheUnconstrainedOne) {
  evaluation::EvaluationSettings settings;
  const auto motion = drive(8.0, fy_long, zero);
  const auto [free, bound] = without_and_with(motion, settings, "rotation_felt_fraction", 0.9);
  ASSERT_GT(free.channel_false_cues[3], 0) << "the drive does not tempt the oracle into a false roll cue";
  EXPECT_EQ(bound.channel_false_cues[3] + bound.channel_false_cues[4] + bound.channel_false_cues[5], 0);
  EXPECT_GT(bound.workspace.position[static_cast<std::size_t>(Dof::kRoll)], 0.0);  // it still tilts
  // The plan in its own model (the same solve as evaluate()'s, which owned and destroyed its own):
  // the felt roll rate within the bound at every node.
  const auto planner = configured_oracle(settings.context, {{"rotation_felt_fraction", number_value(0.9)}});
  planner->set_known_drive(evaluation::drive_at_head(motion, settings.engine.vehicle_head_offset_m));
  const OracleProblem& p = planner->problem();
  const double threshold = settings.context.vestibular.canal[0].threshold_rad_s;
  for (int j = 1; j <= p.nodes; ++j) {
    const Eigen::VectorXd x = planner->solution().segment(OracleProblem::state_index(j, 0), OraclePlant::kStates);
    EXPECT_LE(std::abs(p.plant.c.row(3).dot(x)), 0.9 * threshold * (1 + 1e-6)) << j;
  }
  // Out of range is refused.
  EXPECT_THROW(configured_oracle(settings.context, {{"rotation_felt_fraction", number_value(1.5)}}), ParameterError);
}

// vertical_tilt_fraction: the MPC's combined-tilt octagon. An 8 s, 0.4 g sway force asks for 24° of
// roll, which the z otolith feels (g(1 − cos 24°) = 0.85 m/s², over its 0.28 m/s² threshold: the
// evaluator's exact head motion counts f_z false cues); inside the octagon (vertices at r, g(1 − cos r)
// = 0.9 × that threshold) no tick has one, and every command's (φ, θ) lies inside it.
TEST(OracleCueing, VerticalTiltFractionKeepsTheTiltPairInsideTheOctagonAndUnfeltVertically) {
  evaluation::EvaluationSettings settings;
  const auto motion = drive(10.0, fy_hard, zero);
  const auto [free, bound] = without_and_with(motion, settings, "vertical_tilt_fraction", 0.9);
  ASSERT_GT(free.channel_false_cues[2], 0) << "the drive does not tempt the oracle into a vertical false cue";
  EXPECT_EQ(bound.channel_false_cues[2], 0);
  const double r = std::acos(1.0 - 0.9 * settings.context.vestibular.otolith[2].threshold_m_s2 / kGravity);
  double peak_roll = 0.0;
  for (const auto& s : bound.samples) {
    const double roll = s.command.pose(3), pitch = s.command.pose(4);
    peak_roll = std::max(peak_roll, std::abs(roll));
    for (int k = 0; k < 4; ++k) {
      const double a = (22.5 + 45.0 * k) * kDeg;
      ASSERT_LE(std::abs(std::cos(a) * roll + std::sin(a) * pitch), r * std::cos(22.5 * kDeg) * (1 + 1e-6)) << s.t;
    }
  }
  EXPECT_GT(peak_roll, 0.9 * r);  // it tilts up to the octagon's vertex, not short of it
  EXPECT_THROW(configured_oracle(settings.context, {{"vertical_tilt_fraction", number_value(-0.1)}}), ParameterError);
}

// force_felt_fraction: the rotation rule's twin on the otoliths. A 1.5 s sway pulse (a lane change's
// half) is worth more than the stroke gives, so the unconstrained optimum runs up to it the other way
// and brakes the cab back after it: sway felt the wrong way (false cues, the evaluator's count). With
// the rule no tick has a false surge or sway cue, the felt f_y at every node stays within the bound
// where the car's is under the threshold, and the constrained optimum feels no better.
namespace {
double fy_pulse(double t) {
  return 3.0 * bump(t, 1.0, 2.5);
}
}  // namespace

TEST(OracleCueing, ForceFeltFractionLeavesNoFalseSurgeOrSwayCueAndFeelsNoBetterThanTheUnconstrainedOne) {
  evaluation::EvaluationSettings settings;
  const auto motion = drive(6.0, fy_pulse, zero);
  const auto [free, bound] = without_and_with(motion, settings, "force_felt_fraction", 0.9);
  ASSERT_GT(free.channel_false_cues[1], 0) << "the drive does not tempt the oracle into a false sway cue";
  EXPECT_EQ(bound.channel_false_cues[0] + bound.channel_false_cues[1], 0);
  EXPECT_GT(bound.workspace.position[static_cast<std::size_t>(Dof::kSway)], 0.0);  // it still moves
  const auto planner = configured_oracle(settings.context, {{"force_felt_fraction", number_value(0.9)}});
  planner->set_known_drive(evaluation::drive_at_head(motion, settings.engine.vehicle_head_offset_m));
  const OracleProblem& p = planner->problem();
  const double threshold = settings.context.vestibular.otolith[1].threshold_m_s2;
  int unfelt_nodes = 0;
  for (int j = 1; j <= p.nodes; ++j) {
    if (std::abs(p.reference(1, j)) > threshold) continue;  // the car's sway is felt: any cue of its sign
    ++unfelt_nodes;
    const Eigen::VectorXd x = planner->solution().segment(OracleProblem::state_index(j, 0), OraclePlant::kStates);
    EXPECT_LE(std::abs(p.plant.c.row(1).dot(x)), 0.9 * threshold * (1 + 1e-6)) << j;
  }
  EXPECT_GT(unfelt_nodes, 0);
  EXPECT_THROW(configured_oracle(settings.context, {{"force_felt_fraction", number_value(1.5)}}), ParameterError);
}

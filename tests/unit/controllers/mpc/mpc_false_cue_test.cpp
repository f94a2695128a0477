// The MPC's false-cue cost (docs/design/mpc.md#false-cue-cost): slack variables on the platform's
// felt f̂x, f̂y, f̂z beyond a dead band where the car's felt f̂ does not make that cue.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <string>

#include "controllers/evaluation/evaluation.hpp"
#include "controllers/mpc/cueing_plant.hpp"
#include "controllers/mpc/mpc_cueing.hpp"
#include "controllers/vehicle/scenarios.hpp"
#include "controllers/vestibular/vestibular_model.hpp"
#include "server/config/server_config.hpp"
#include "server/eval/eval_inputs.hpp"
#include "tests/common/configured_mpc.hpp"
#include "tests/unit/support/allocation_counter.hpp"
#include "tests/unit/support/scenarios.hpp"

using namespace otolith;
namespace m = otolith::mpc;
using otolith::testing::configured_mpc;

namespace {
// The code defaults' moves: the thesis profile, six moves of eight inputs.
constexpr int kMoves = 6 * m::kInputs;

cueing::CueInput car(double f_x, double f_y) {
  cueing::CueInput in;
  in.specific_force = Vec3(f_x, f_y, -kGravity);
  return in;
}

// The thesis profile with the shipped configuration's weights (config/otolith.yaml, 2026-12-24):
// they render the car's braking with tilt as far as the rules allow.
std::map<std::string, ParameterValue> false_cue_cost(double weight, double interval_s) {
  std::map<std::string, ParameterValue> o;
  o["weights_preset"].choice = "custom";
  o["q_weights"].numbers = {3838.1, 862.38, 2358.7,  11.295, 24.67,  1681.9, 480.95, 115.33,
                            25,     32.554, 0.14018, 0.2,    56.786, 30,     15};
  o["s_weights"].numbers = {0.00010203, 110.23, 1320.6, 0.010922, 0.0001, 0.0001, 20, 31.86};
  o["r_weights"].numbers = {0.00061741, 0.0001, 0.0001, 1.3648, 1.0e-05, 3.0898, 0.0020224, 31400};
  o["terminal_weight"].numbers = {0.13332};
  o["false_cue_weight"].numbers = {weight};
  o["false_cue_interval_s"].numbers = {interval_s};
  return o;
}

// A car braking at 4 m/s² for 3 s, then accelerating at 3 m/s² and swerving (a lateral sine): the
// cab pitched nose down for the braking cannot tilt back within the tilt-rate limit before the car
// accelerates, so the platform's felt f̂x is backwards while the car's is forwards.
cueing::CueInput braking_then_swerve(int k) {
  return car(k < 300 ? -4.0 : 3.0, k < 300 ? 0.0 : 3.0 * std::sin(0.02 * (k - 300)));
}
}  // namespace

TEST(MpcFalseCueCost, AddsThreeSlacksAndSixRowsPerFalseCueStep) {
  // GIVEN the thesis profile (Hp 18 at Ts 0.05 s) with the cost every 0.1 s: steps 2, 4, …, 18
  cueing::CueingContext c;
  const auto plain = configured_mpc(c);
  const auto costed = configured_mpc(c, false_cue_cost(1.0, 0.1));
  // THEN nine false-cue steps: 27 slacks after the 48 moves, 54 rows after the others
  EXPECT_EQ(plain->variables(), kMoves);
  EXPECT_EQ(costed->variables(), kMoves + 3 * 9);
  EXPECT_EQ(costed->constraint_rows(), plain->constraint_rows() + 6 * 9);
}

// KKT: a slack's cost w·(s/τ + (s/τ)²) grows with s ≥ 0, and s enters only its own two rows (f̂ − s
// ≤ hi, f̂ + s ≥ lo), so at the optimum s is the least that satisfies them: max(0, f̂ − hi, lo − f̂).
// Whichever row carries a bound gives f̂'s free response; f̂ at the first false-cue step (t + Ts)
// is then checked against a stand-alone otolith driven by the platform's specific force a + g·θ
// (x), a − g·φ (y), the plant's small-angle input, at the loop rate.
TEST(MpcFalseCueCost, EachSlackIsTheFeltExcessAndTheRowsPredictTheFeltForce) {
  // GIVEN the cost at every step (0.05 s)
  cueing::CueingContext c;
  const auto dut = configured_mpc(c, false_cue_cost(5.0, 0.05));
  const double band_x = 0.9 * c.vestibular.otolith[0].threshold_m_s2,
               band_y = 0.9 * c.vestibular.otolith[1].threshold_m_s2;
  const int n = dut->variables(), rows = dut->constraint_rows(), slacks = n - kMoves, first_row = rows - 2 * slacks;
  ASSERT_EQ(slacks, 3 * 18);
  Eigen::Vector2d predicted = Eigen::Vector2d::Zero();
  bool have = false;
  int positive = 0, records = 0;
  dut->set_qp_observer([&](const m::QpRecord& q) {
    if (q.info.status != qp::SolveStatus::kSolved) return;
    ++records;
    const Eigen::VectorXd& x = *q.solution;
    const Eigen::MatrixXd& a = *q.constraint_matrix;
    for (int k = 0; k < slacks; ++k) {
      const int r = first_row + 2 * k, col = kMoves + k;
      ASSERT_EQ(a(r, col), -1.0);
      ASSERT_EQ(a(r + 1, col), 1.0);
      const double felt_part = a.row(r).head(kMoves).dot(x.head(kMoves));  // f̂ less its free response
      const double hi = (*q.constraint_upper)(r), lo = (*q.constraint_lower)(r + 1);
      double excess = 0.0;
      if (hi < 1e19) excess = std::max(excess, felt_part - hi);
      if (lo > -1e19) excess = std::max(excess, lo - felt_part);
      // THEN each slack is the felt excess beyond its band (to the solver's tolerance)
      ASSERT_NEAR(x(col), excess, 1e-7) << "slack " << k;
      positive += x(col) > 1e-6 ? 1 : 0;
      if (k < 2) {
        // the free response from whichever side is bounded: hi = F·τ − free, lo = −F·τ − free
        const double band = k == 0 ? band_x : band_y;
        const double free = hi < 1e19 ? band - hi : -band - lo;
        predicted(k) = felt_part + free;
      }
    }
    have = true;
  });
  vestibular::Otolith ox(c.vestibular.otolith[0], 0.01, false), oy(c.vestibular.otolith[1], 0.01, false);
  dut->activate(PlatformState{}, car(0.0, 0.0));
  PlatformState cmd;
  int compared = 0;
  double worst = 0.0;
  for (int k = 0; k < 800; ++k) {
    const bool check = k % 5 == 4 && have;  // the 5th tick after a solve ends at t + Ts
    const Eigen::Vector2d expected = predicted;
    ASSERT_EQ(dut->update(braking_then_swerve(k), 0.01, cmd), cueing::StepResult::kOk) << k;
    // the platform's specific force over this tick: the commanded acceleration and tilt
    const double fx = ox.step(cmd.acceleration(0) + kGravity * cmd.pose(4));
    const double fy = oy.step(cmd.acceleration(1) - kGravity * cmd.pose(3));
    if (check) {
      // THEN the rows' f̂ at t + Ts is the felt force the platform's motion gives
      worst = std::max({worst, std::abs(fx - expected(0)), std::abs(fy - expected(1))});
      ++compared;
    }
  }
  EXPECT_GT(records, 100);
  EXPECT_GT(compared, 100);
  EXPECT_GT(positive, 0) << "no slack was ever needed: the drive does not test the cost";
  // (the otolith here holds each tick's end value where the plant ramps the input within the tick:
  // 0.015 m/s² measured, against the 0.17 m/s² threshold)
  EXPECT_LT(worst, 0.025) << "m/s²";
}

TEST(MpcFalseCueCost, EachSlackCostsWOverTauLinearlyAndWOverTauSquaredQuadratically) {
  // GIVEN the cost with weight w = 3 at every 0.1 s
  cueing::CueingContext c;
  const double w = 3.0;
  const auto dut = configured_mpc(c, false_cue_cost(w, 0.1));
  Eigen::MatrixXd h;
  Eigen::VectorXd f;
  dut->set_qp_observer([&](const m::QpRecord& q) {
    h = *q.hessian;
    f = *q.linear_term;
  });
  PlatformState cmd;
  ASSERT_EQ(dut->update(car(-2.0, 1.0), 0.01, cmd), cueing::StepResult::kOk);
  ASSERT_EQ(h.rows(), kMoves + 27);
  // THEN J = Σ w·(s/τ + (s/τ)²) = ½ sᵀ diag(2w/τ²) s + (w/τ)ᵀ s, the slacks uncoupled from the moves
  for (int k = 0; k < 27; ++k) {
    const double tau = c.vestibular.otolith[static_cast<std::size_t>(k % 3)].threshold_m_s2;
    const int i = kMoves + k;
    EXPECT_NEAR(h(i, i), 2.0 * w / (tau * tau), 1e-9) << k;
    EXPECT_NEAR(f(i), w / tau, 1e-12) << k;
    EXPECT_EQ(h.row(i).head(kMoves).cwiseAbs().maxCoeff(), 0.0) << k;
    EXPECT_EQ(h.col(i).head(kMoves).cwiseAbs().maxCoeff(), 0.0) << k;
    EXPECT_EQ(h.row(i).tail(27).cwiseAbs().sum(), h(i, i)) << k;
  }
}

// The false surge and sway cues after two pulses of the car (3 m/s² forwards for 1 s from 1 s, then
// 3 m/s² sideways for 1 s from 4 s; the evaluator's detector evaluation::is_false_cue on stand-alone
// otoliths driven by the car's and the platform's specific force), without and with the cost: after
// each pulse the plain MPC washes the cab out (surge and sway back, tilt back) faster than the
// driver does not feel it, the washout felt the other way while the car's felt force has decayed.
TEST(MpcFalseCueCost, FewerFalseCuesInTheWashoutAfterAPulse) {
  cueing::CueingContext c;
  auto count = [&](double weight) {
    const auto dut = configured_mpc(c, false_cue_cost(weight, 0.05));
    vestibular::Otolith px(c.vestibular.otolith[0], 0.01, false), py(c.vestibular.otolith[1], 0.01, false);
    vestibular::Otolith vx(c.vestibular.otolith[0], 0.01, false), vy(c.vestibular.otolith[1], 0.01, false);
    dut->activate(PlatformState{}, car(0.0, 0.0));
    PlatformState cmd;
    int false_cues = 0;
    for (int k = 0; k < 800; ++k) {
      const cueing::CueInput in = car(k >= 100 && k < 200 ? 3.0 : 0.0, k >= 400 && k < 500 ? 3.0 : 0.0);
      EXPECT_EQ(dut->update(in, 0.01, cmd), cueing::StepResult::kOk) << k;
      const double fx = px.step(cmd.acceleration(0) + kGravity * cmd.pose(4));
      const double fy = py.step(cmd.acceleration(1) - kGravity * cmd.pose(3));
      const double cx = vx.step(in.specific_force.x()), cy = vy.step(in.specific_force.y());
      false_cues += evaluation::is_false_cue(cx, fx, c.vestibular.otolith[0].threshold_m_s2) ? 1 : 0;
      false_cues += evaluation::is_false_cue(cy, fy, c.vestibular.otolith[1].threshold_m_s2) ? 1 : 0;
    }
    return false_cues;
  };
  const int without = count(0.0), with = count(10.0);
  // THEN (the premise) the plain MPC's washout is felt, and the cost takes most of it away (measured
  // 430 → 124 samples; what is left is the tilt's way back, bounded by the tilt-rate rule)
  EXPECT_GT(without, 100);
  EXPECT_LT(with, without / 2) << "without " << without;
}

TEST(MpcFalseCueCost, TheStepDoesNotAllocate) {
  // GIVEN the cost at every step, warmed up (the first solves size the solver's work space)
  cueing::CueingContext c;
  const auto dut = configured_mpc(c, false_cue_cost(10.0, 0.05));
  dut->activate(PlatformState{}, car(0.0, 0.0));
  PlatformState cmd;
  for (int k = 0; k < 100; ++k) ASSERT_EQ(dut->update(braking_then_swerve(k), 0.01, cmd), cueing::StepResult::kOk);
  // THEN 700 more ticks (140 QPs, the slacks active after the braking) allocate nothing
  const otolith::testing::AllocationGuard guard;
  for (int k = 100; k < 800; ++k) ASSERT_EQ(dut->update(braking_then_swerve(k), 0.01, cmd), cueing::StepResult::kOk);
  EXPECT_EQ(guard.count(), 0u);
}

// Issue 24's target: the shipped MPC's false specific-force cues (evaluator's channel-samples) no
// more than the classical washout's on every built-in drive, axis by axis. Before the false-cue cost
// was shipped, the MPC had more on the slalom (f_x 22 against 0) and on mixed-drive (f_x 1,914
// against 1,559) (docs/results/mpc.md#false-cue-cost); before the heave margin and weight, f_z on
// bumpy-road (7 against 0), thesis-lane-change-brake (9) and mixed-drive (6)
// (docs/results/mpc.md#heave-false-cues).
class MpcSpecificForceFalseCues : public ::testing::TestWithParam<std::string> {};

TEST_P(MpcSpecificForceFalseCues, NoMoreThanTheClassicalWashoutsWithTheShippedConfiguration) {
  static const server::ServerConfig config = server::load_config(OTOLITH_SOURCE_DIR "/config/otolith.yaml");
  const auto drive = vehicle::generate_scenario(GetParam(), 100.0);
  const auto mpc = evaluation::evaluate(drive, server::make_configured_algorithm(config, "mpc"),
                                        server::evaluation_settings(config));
  const auto classical = evaluation::evaluate(drive, server::make_configured_algorithm(config, "classical"),
                                              server::evaluation_settings(config));
  EXPECT_LE(mpc.channel_false_cues[0], classical.channel_false_cues[0]) << "f_x";
  EXPECT_LE(mpc.channel_false_cues[1], classical.channel_false_cues[1]) << "f_y";
  EXPECT_LE(mpc.channel_false_cues[2], classical.channel_false_cues[2]) << "f_z";
  EXPECT_EQ(mpc.violations, 0);
  EXPECT_EQ(mpc.limiter_active_samples, 0);
}

INSTANTIATE_TEST_SUITE_P(BuiltInScenarios, MpcSpecificForceFalseCues,
                         ::testing::ValuesIn(otolith::testing::builtin_scenario_names()),
                         otolith::testing::ParamName());

// Another driver on the built-in routes, with 0.003 rad of 1 Hz steering noise (the held-out copies
// of docs/results/mpc.md#a-002-s-sample-time): the shipped MPC keeps the platform engaged to the end,
// without a violation or the limiter, and meets issue 24's targets there as on the built-in drives:
// no false rotation cue, no more false specific-force cues than the classical washout, felt closer
// to the car. At Ts 0.02 s with each move ramped in over one tick (input_ramp_fraction 0.6) the roll
// accelerations reversed at full authority and the oscillation watchdog parked the platform 0.66 s
// into the slalom; with the wheel's raw rate held 0.2 s ahead, false yaw cues on the slalom (5) and
// braking-into-turn (8), and on bumpy-road 140 false lateral force cues against none
// (docs/results/prediction.md#the-steering-wheels-rate-low-passed).
class MpcWithSteeringNoise : public ::testing::TestWithParam<std::string> {};

TEST_P(MpcWithSteeringNoise, StaysEngagedWithinTheLimitsAndMakesNoFalseRotationCue) {
  static const server::ServerConfig config = server::load_config(OTOLITH_SOURCE_DIR "/config/otolith.yaml");
  const vehicle::DriverVariation driver = otolith::testing::held_out_driver();
  const auto drive = vehicle::generate_scenario(GetParam(), 100.0, driver);
  const auto mpc = evaluation::evaluate(drive, server::make_configured_algorithm(config, "mpc"),
                                        server::evaluation_settings(config));
  const auto classical = evaluation::evaluate(drive, server::make_configured_algorithm(config, "classical"),
                                              server::evaluation_settings(config));
  int faulted = 0;
  for (const auto& sample : mpc.samples) faulted += sample.mode == cueing::CueingMode::kFault ? 1 : 0;
  EXPECT_EQ(faulted, 0);
  EXPECT_GT(mpc.window_samples, 0u);
  EXPECT_EQ(mpc.violations, 0);
  EXPECT_EQ(mpc.limiter_active_samples, 0);
  EXPECT_EQ(mpc.channel_false_cues[3] + mpc.channel_false_cues[4] + mpc.channel_false_cues[5], 0) << "rotation";
  for (int axis = 0; axis < 3; ++axis)
    EXPECT_LE(mpc.channel_false_cues[axis], classical.channel_false_cues[axis]) << "force axis " << axis;
  EXPECT_LT(mpc.felt_score, classical.felt_score);
}

INSTANTIATE_TEST_SUITE_P(Drives, MpcWithSteeringNoise,
                         ::testing::Values("slalom", "bumpy-road", "step-brake", "braking-into-turn", "full-throttle"),
                         otolith::testing::ParamName());

// The same held-out braking-into-turn with the drive's own preview, as `otolith eval --preview`
// hands it to the engine (issue 29: no false rotation cue under any predictor). Before the first
// move's loop ticks were bounded (controllers/mpc/tick_canals.hpp) every preview from 0.1 s to 2 s
// left two false roll cues at 13.00 and 13.01 s: the cab yawing at 0.45 rad/s pitched 5° (felt in
// roll), its felt roll 1.12 × the threshold and falling as the car's fell under it, the canal guard
// allowed the step a body roll rate of 0.37 × the threshold (its first instant, 0.05 s ahead, back
// inside the band), and the next two ticks were felt at 1.05 and 1.01 × it against the car's 0.99 and
// 0.83.
TEST(MpcWithSteeringNoiseAndAPreview, MakesNoFalseRotationCueOnBrakingIntoTurn) {
  static const server::ServerConfig config = server::load_config(OTOLITH_SOURCE_DIR "/config/otolith.yaml");
  const vehicle::DriverVariation driver = otolith::testing::held_out_driver();
  const auto drive = vehicle::generate_scenario("braking-into-turn", 100.0, driver);
  for (const double preview_s : {0.1, 0.5, 2.0}) {
    evaluation::EvaluationSettings settings = server::evaluation_settings(config);
    settings.preview_s = preview_s;
    const auto mpc = evaluation::evaluate(drive, server::make_configured_algorithm(config, "mpc"), settings);
    ASSERT_TRUE(mpc.predictor.has_value()) << preview_s;
    EXPECT_EQ(*mpc.predictor, prediction::Predictor::kPreview) << preview_s;
    EXPECT_EQ(mpc.violations, 0) << preview_s;
    EXPECT_EQ(mpc.limiter_active_samples, 0) << preview_s;
    EXPECT_EQ(mpc.channel_false_cues[3], 0) << "roll, preview " << preview_s << " s";
    EXPECT_EQ(mpc.channel_false_cues[4], 0) << "pitch, preview " << preview_s << " s";
    EXPECT_EQ(mpc.channel_false_cues[5], 0) << "yaw, preview " << preview_s << " s";
  }
}

// A yaw while the cab is tilted is felt in roll and pitch: the body rates' share of the yaw is
// ψ̇·(−sin θ) in ω_x and ψ̇·sin φ cos θ in ω_y (R's yaw column, docs/design/frames.md#body-rates).
// Held-out braking-into-turn in a real car (the pedals' lags): the cab pitched 10.6° and rolled 4.7°
// yaws at 28 °/s (the car at 47 °/s) towards its yaw bound and stops there at 200 °/s²; the share
// (5.3 °/s) goes faster than the tilts can take it back, the body-rate rows left no feasible point
// and the fallback about neutral let it be felt: 6 roll and 5 pitch samples without the bound. With
// yaw_tilt_leak_deg_s (shipped 2) the share, computed here from the commanded attitude and yaw rate,
// stays within 2 °/s (5 % for the attitude's change within a move) and nothing is felt.
TEST(MpcYawTiltLeak, AYawStoppedWhileTheCabIsTiltedIsNotFeltInRollOrPitch) {
  static const server::ServerConfig config = server::load_config(OTOLITH_SOURCE_DIR "/config/otolith.yaml");
  const auto drive = vehicle::generate_scenario("braking-into-turn", 100.0, otolith::testing::held_out_driver(),
                                                otolith::testing::real_car());
  auto run = [&](const std::string& item, double* share_deg_s) {
    const auto r =
        evaluation::evaluate(drive, server::configured_choice("test", config, server::parse_choice("test", item)),
                             server::evaluation_settings(config));
    double share = 0.0;
    for (const auto& sample : r.samples) {
      if (sample.mode != cueing::CueingMode::kActive && sample.mode != cueing::CueingMode::kEngaging) continue;
      const double phi = sample.command.pose(3), theta = sample.command.pose(4), yaw_rate = sample.command.velocity(5);
      share = std::max(
          share, std::abs(yaw_rate) * std::max(std::abs(std::sin(theta)), std::abs(std::sin(phi) * std::cos(theta))));
    }
    *share_deg_s = share * 180.0 / M_PI;
    EXPECT_EQ(r.violations + r.limiter_active_samples, 0) << item;
    return r.channel_false_cues[3] + r.channel_false_cues[4] + r.channel_false_cues[5];
  };
  ASSERT_DOUBLE_EQ(config.algorithm_parameters.at("mpc").number("yaw_tilt_leak_deg_s"), 2.0);
  double share = 0.0;
  EXPECT_GT(run("mpc:yaw_tilt_leak_deg_s=0", &share), 0) << "the premise: felt without the bound";
  EXPECT_GT(share, 4.0) << "the premise";
  EXPECT_EQ(run("mpc", &share), 0);
  EXPECT_LE(share, 2.0 * 1.05);
  EXPECT_EQ(run("mpc:use_pedals=0", &share), 0) << "causal";
  EXPECT_LE(share, 2.0 * 1.05);
}

// The first move's tick bounds come last (mpc_step): a step whose solution without them keeps them
// is done; one that does not is solved again with them, cut short after kTickSolveIterations
// active-set iterations, and where that fails the solution without them stands. Solved with them
// first and again without where infeasible, the slalom with a 4 s preview spent 29–61 iterations
// in each of 34 infeasible solves (its step p99 395 → 752 µs, docs/results/benchmarks.md). Here,
// through the eval's engine with the shipped configuration: both branches are taken, no step spends
// more than the cap per solve in them, every solution handed on keeps the bounds its record says
// (the fallback's are the guard's alone), and no false rotation cue is made.
TEST(MpcTickBounds, AreSolvedLastWithinTheirIterationCapAndTheSolutionKeepsItsBounds) {
  static const server::ServerConfig config = server::load_config(OTOLITH_SOURCE_DIR "/config/otolith.yaml");
  evaluation::EvaluationSettings settings = server::evaluation_settings(config);
  settings.preview_s = 4.0;
  auto algorithm = server::make_configured_algorithm(config, "mpc");
  auto* mpc = dynamic_cast<m::MpcCueing*>(algorithm.get());
  ASSERT_NE(mpc, nullptr);
  long solves = 0, relaxed = 0, records = 0, worst_step = 0, last_iterations = 0, last_solves = 0, last_rounds = 0;
  double worst_violation = 0.0;
  mpc->set_qp_observer([&](const m::QpRecord& r) {
    const m::MpcStatistics& s = mpc->statistics();
    // The tick solves of this step and their leg rounds (each a solve under the cap too).
    const long step_solves = s.tick_rows_solves - last_solves, step_rounds = s.leg_rounds - last_rounds;
    const long step_iterations = s.tick_rows_iterations - last_iterations;
    if (step_solves > 0)
      worst_step =
          std::max(worst_step, step_iterations - m::MpcCueing::kTickSolveIterations * (2 * step_solves + step_rounds));
    last_solves = s.tick_rows_solves;
    last_rounds = s.leg_rounds;
    last_iterations = s.tick_rows_iterations;
    solves = s.tick_rows_solves;
    relaxed = s.tick_rows_relaxed;
    const Eigen::VectorXd ax = *r.constraint_matrix * *r.solution;
    for (Eigen::Index i = 0; i < ax.size(); ++i)
      worst_violation = std::max({worst_violation, (*r.constraint_lower)(i)-ax(i), ax(i) - (*r.constraint_upper)(i)});
    ++records;
  });
  const auto result = evaluation::evaluate(vehicle::generate_scenario("slalom", 100.0), std::move(algorithm), settings);
  ASSERT_GT(records, 0);
  EXPECT_GT(solves, 0) << "the test's premise: solutions without the tick bounds that leave them";
  EXPECT_GT(relaxed, 0) << "the test's premise: tick bounds that leave no feasible point";
  EXPECT_LE(worst_step, 0) << "iterations beyond the cap";
  EXPECT_LT(worst_violation, 1e-6);
  EXPECT_EQ(result.channel_false_cues[3] + result.channel_false_cues[4] + result.channel_false_cues[5], 0);
  EXPECT_EQ(result.violations + result.limiter_active_samples, 0);
}

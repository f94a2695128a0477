// `otolith tune`'s pieces (server/tune/): the --parameters list, the unit-cube mapping, the
// objective's handling of infeasible and refused parameter sets, the search itself on a short real
// drive, and the YAML fragment it writes.
#include <gtest/gtest.h>

#include <cmath>

#include "controllers/classical/classical_washout.hpp"
#include "controllers/registry/algorithm_registry.hpp"
#include "controllers/vehicle/scenarios.hpp"
#include "server/cli/command_line.hpp"
#include "server/config/config_file.hpp"
#include "server/config/server_config.hpp"
#include "server/eval/eval_inputs.hpp"
#include "server/tune/tune_report.hpp"

using namespace otolith;
using namespace otolith::server;
using namespace otolith::server::tune;

namespace {
const ServerConfig& defaults() {
  static const ServerConfig c = default_config();
  return c;
}
const std::map<std::string, ParameterValue>& classical_start() {
  return defaults().algorithm_parameters.at("classical").all();
}
const std::vector<ParameterSpec>& classical_specs() {
  return cueing::ClassicalWashout::specs();
}

std::vector<FreeParameter> parse(const std::string& list) {
  return parse_free_parameters(list, classical_specs(), classical_start());
}

// The UsageError's text for `list` ("" if it parses).
std::string parse_error(const std::string& list, const std::vector<ParameterSpec>& specs,
                        const std::map<std::string, ParameterValue>& start) {
  try {
    parse_free_parameters(list, specs, start);
  } catch (const UsageError& e) {
    return e.what();
  }
  return "";
}
std::string parse_error(const std::string& list) {
  return parse_error(list, classical_specs(), classical_start());
}

TuningObjective objective(const std::string& parameters, std::map<std::string, ParameterValue> base,
                          const std::vector<std::string>& scenarios, int threads = 1, double rate_hz = 100.0) {
  evaluation::EvaluationSettings settings = evaluation_settings(defaults());
  settings.context.sample_time_s = 1.0 / rate_hz;
  std::vector<Drive> drives;
  for (const auto& s : scenarios) drives.push_back({s, load_drive(s, "", rate_hz)});
  auto free = parse_free_parameters(parameters, classical_specs(), base);
  return TuningObjective(settings.context, settings, "classical", std::move(base), std::move(free), std::move(drives),
                         threads);
}

// An independent evaluation of the classical washout with `values` on `scenario`.
evaluation::AlgorithmEvaluation evaluate_directly(const std::map<std::string, ParameterValue>& values,
                                                  const std::string& scenario) {
  auto dut = cueing::make_algorithm("classical");
  dut->configure(defaults().context, ParameterValues::resolve(dut->parameter_specs(), values));
  return evaluation::evaluate(load_drive(scenario, "", 100.0), std::move(dut), evaluation_settings(defaults()));
}
}  // namespace

// --- the parameter list ---

TEST(TuneParameters, ElementsScalarsAndWholeVectorsWithTheirDefaultBounds) {
  const auto free = parse("translation_scale[1],tilt_tracking_gain_1_s,tilt_scale");
  ASSERT_EQ(free.size(), 4u);
  EXPECT_EQ(free[0].label(), "translation_scale[1]");
  EXPECT_EQ(free[0].index, 1u);
  EXPECT_DOUBLE_EQ(free[0].start, 0.4);  // the built-in default
  // Positive: log space, two decades below the start, capped by the spec's max 2.
  EXPECT_TRUE(free[0].log_space);
  EXPECT_DOUBLE_EQ(free[0].lower, 0.004);
  EXPECT_DOUBLE_EQ(free[0].upper, 2.0);
  // A scalar: no index in its label; spec [0.1, 100] tighter than 5 · 10^±2.
  EXPECT_EQ(free[1].label(), "tilt_tracking_gain_1_s");
  EXPECT_DOUBLE_EQ(free[1].lower, 0.1);
  EXPECT_DOUBLE_EQ(free[1].upper, 100.0);
  // A bare vector: every element free on its own.
  EXPECT_EQ(free[2].label(), "tilt_scale[0]");
  EXPECT_EQ(free[3].label(), "tilt_scale[1]");
}

// An element by its name, as the specs name it (issue 27: the washouts' tilt pairs changed order, an
// index alone is easy to get wrong): tilt_scale[pitch] is tilt_scale[1], the same parameter.
TEST(TuneParameters, AnElementByItsName) {
  const auto free = parse("tilt_scale[pitch],translation_scale[z]");
  ASSERT_EQ(free.size(), 2u);
  EXPECT_EQ(free[0].name, "tilt_scale");
  EXPECT_EQ(free[0].index, 1u);
  EXPECT_EQ(free[0].label(), "tilt_scale[1]");
  EXPECT_EQ(free[1].index, 2u);
  EXPECT_NE(parse_error("tilt_scale[pitch],tilt_scale[1]").find("tilt_scale[1] is given twice"), std::string::npos);
}

TEST(TuneParameters, ExplicitBoundsAndLinearParameters) {
  const auto free = parse("translation_scale[0]=0.2:0.8");
  ASSERT_EQ(free.size(), 1u);
  EXPECT_DOUBLE_EQ(free[0].lower, 0.2);
  EXPECT_DOUBLE_EQ(free[0].upper, 0.8);
  EXPECT_TRUE(free[0].log_space);
  // A parameter that may be negative is searched linearly; a wide range needs explicit bounds.
  const std::vector<ParameterSpec> specs = {number_parameter("offset_m", 0.0, -1e6, 1e6, "m", "test"),
                                            number_parameter("trim", 0.1, -1.0, 1.0, "-", "test")};
  const std::map<std::string, ParameterValue> start = {{"offset_m", {{0.0}, ""}}, {"trim", {{0.1}, ""}}};
  const auto trim = parse_free_parameters("trim", specs, start);
  EXPECT_FALSE(trim[0].log_space);
  EXPECT_DOUBLE_EQ(trim[0].lower, -1.0);
  EXPECT_DOUBLE_EQ(trim[0].upper, 1.0);
  EXPECT_NE(parse_error("offset_m", specs, start).find("offset_m: starts at 0 and its range"), std::string::npos);
  const auto offset = parse_free_parameters("offset_m=-0.5:0.5", specs, start);
  EXPECT_FALSE(offset[0].log_space);
  EXPECT_DOUBLE_EQ(offset[0].lower, -0.5);
}

TEST(TuneParameters, EveryErrorNamesTheParameter) {
  const std::string prefix = "otolith tune: --parameters: ";
  EXPECT_EQ(parse_error("magic_gain").rfind(prefix + "magic_gain: unknown parameter (tunable: translation_scale", 0),
            0u)
      << parse_error("magic_gain");
  EXPECT_NE(parse_error("translation_scale[3]")
                .find("translation_scale[3]: index 3 is out of range (translation_scale has 3 elements"),
            std::string::npos);
  EXPECT_NE(parse_error("translation_scale[w]")
                .find("translation_scale[w]: no element 'w' (an index from 0, or one of x, y, z)"),
            std::string::npos);
  EXPECT_NE(parse_error("translation_scale[]").find("translation_scale[]: an element is written NAME[INDEX]"),
            std::string::npos);
  EXPECT_NE(parse_error("tilt_tracking_gain_1_s[0]").find("tilt_tracking_gain_1_s[0]: is not a vector"),
            std::string::npos);
  EXPECT_NE(parse_error("tilt_scale,tilt_scale[1]").find("tilt_scale[1]: tilt_scale[1] is given twice"),
            std::string::npos);
  EXPECT_NE(parse_error("tilt_scale[0]=1:0.5").find("tilt_scale[0]=1:0.5: the bounds 1:0.5 are not LO < HI"),
            std::string::npos);
  EXPECT_NE(parse_error("tilt_scale[0]=0.1:5").find("leave the parameter's own [0, 2]"), std::string::npos);
  EXPECT_NE(parse_error("tilt_scale[0]=0.1").find("tilt_scale[0]=0.1: bounds must be =LO:HI"), std::string::npos);
  EXPECT_NE(parse_error("translation_scale[0]=0.5:1").find("the start value 0.4 lies outside the bounds 0.5:1"),
            std::string::npos);
  EXPECT_NE(parse_error("tilt_scale,").find("--parameters 'tilt_scale,' has an empty name"), std::string::npos);
  EXPECT_NE(parse_error("").find("--parameters needs at least one name"), std::string::npos);
  // Choices and integers are not searched (the MPC's profile, its horizon).
  auto mpc = cueing::make_algorithm("mpc");
  const auto& mpc_start = defaults().algorithm_parameters.at("mpc").all();
  EXPECT_NE(parse_error("profile", mpc->parameter_specs(), mpc_start).find("profile: is not a continuous number"),
            std::string::npos);
  EXPECT_NE(parse_error("prediction_horizon", mpc->parameter_specs(), mpc_start)
                .find("prediction_horizon: is not a continuous"),
            std::string::npos);
  // The MPC's weights element-wise, in log space.
  const auto q = parse_free_parameters("q_weights[3]", mpc->parameter_specs(), mpc_start);
  EXPECT_EQ(q[0].label(), "q_weights[3]");
  EXPECT_TRUE(q[0].log_space);
  EXPECT_DOUBLE_EQ(q[0].lower, q[0].start / 100.0);
}

// --- the unit-cube mapping ---

TEST(TuneMapping, LogSpaceRoundTripsAndStaysWithinItsBounds) {
  FreeParameter p;
  p.lower = 0.004;
  p.upper = 2.0;
  p.log_space = true;
  p.start = 0.7;
  EXPECT_EQ(from_unit(p, to_unit(p, 0.7)), 0.7);  // the start exactly (exp(log(0.7)) need not be)
  // The geometric midpoint is the unit midpoint in log space: √(0.004 · 2) ↔ 0.5.
  EXPECT_NEAR(to_unit(p, std::sqrt(0.004 * 2.0)), 0.5, 1e-14);
  EXPECT_NEAR(from_unit(p, 0.5), std::sqrt(0.004 * 2.0), 1e-15);
  // A decade is a fixed step: log10(2/0.004) = 2.69897 decades span the cube.
  EXPECT_NEAR(to_unit(p, 0.04) - to_unit(p, 0.004), 1.0 / std::log10(2.0 / 0.004), 1e-12);
  for (double v = 0.004; v <= 2.0; v *= 1.37) EXPECT_NEAR(from_unit(p, to_unit(p, v)) / v, 1.0, 1e-13) << v;
  // The bounds themselves exactly; outside the cube clamped; NaN to the lower bound.
  EXPECT_EQ(from_unit(p, 0.0), 0.004);
  EXPECT_EQ(from_unit(p, 1.0), 2.0);
  EXPECT_EQ(from_unit(p, -0.3), 0.004);
  EXPECT_EQ(from_unit(p, 7.0), 2.0);
  EXPECT_EQ(from_unit(p, std::nan("")), 0.004);
  for (double u = 0.0; u <= 1.0; u += 0.001) {
    const double v = from_unit(p, u);
    EXPECT_GE(v, p.lower);
    EXPECT_LE(v, p.upper);
  }
}

TEST(TuneMapping, LinearRoundTripsAndDecimalsReadBack) {
  FreeParameter p;
  p.lower = -1.0;
  p.upper = 3.0;
  EXPECT_DOUBLE_EQ(to_unit(p, 1.0), 0.5);
  EXPECT_DOUBLE_EQ(from_unit(p, 0.25), 0.0);
  for (double v = -1.0; v <= 3.0; v += 0.3) EXPECT_NEAR(from_unit(p, to_unit(p, v)), v, 1e-15);
  EXPECT_EQ(shortest_decimal(0.4), "0.4");
  EXPECT_EQ(shortest_decimal(50.0), "50");
  EXPECT_EQ(shortest_decimal(20000.0), "20000");
  EXPECT_EQ(shortest_decimal(1e-9), "1e-09");
  EXPECT_EQ(shortest_decimal(123.456), "123.456");
  EXPECT_EQ(shortest_decimal(0.1 + 0.2), "0.30000000000000004");
  EXPECT_EQ(round_significant(0.123456789, 5), 0.12346);
  EXPECT_EQ(round_significant(12345.678, 5), 12346.0);
}

// --- the objective ---

TEST(TuneObjective, GeometricMeanOfTheDrives) {
  std::vector<DriveScore> d(2);
  d[0].felt_score = 1.0;
  d[1].felt_score = 4.0;
  EXPECT_DOUBLE_EQ(geometric_mean_felt(d), 2.0);
  d[1].felt_score = 0.0;
  EXPECT_TRUE(std::isinf(geometric_mean_felt(d)));
  EXPECT_TRUE(std::isinf(geometric_mean_felt({})));
}

TEST(TuneObjective, TheStartIsScoredAsTheEvaluatorScoresItWhateverTheThreadCount) {
  const std::vector<std::string> drives = {"thesis-lane-change-brake", "step-brake", "double-lane-change"};
  const auto serial = objective("tilt_scale[0]", classical_start(), drives, 1);
  const auto one = serial.evaluate_unit(serial.start_unit());
  const auto two = objective("tilt_scale[0]", classical_start(), drives, 2).evaluate_values(classical_start());
  ASSERT_TRUE(one.configured) << one.error;
  ASSERT_TRUE(one.feasible());
  double log_sum = 0.0;
  for (std::size_t i = 0; i < drives.size(); ++i) {
    const auto direct = evaluate_directly(classical_start(), drives[i]);
    EXPECT_EQ(one.drives[i].drive, drives[i]);
    EXPECT_EQ(one.drives[i].felt_score, direct.felt_score);
    EXPECT_EQ(two.drives[i].felt_score, direct.felt_score);  // same order, same bits on two threads
    EXPECT_EQ(one.drives[i].samples, static_cast<int>(direct.samples.size()));
    log_sum += std::log(direct.felt_score);
  }
  EXPECT_NEAR(one.felt, std::exp(log_sum / 3.0), 1e-15);
  EXPECT_EQ(TuningObjective::penalised(one, 123.0), one.felt);
}

TEST(TuneObjective, LimiterActionIsInfeasibleAndPenalisedByItsShare) {
  // Three times the default translation scale and a slow high-pass: the brake runs into the limits.
  auto values = classical_start();
  values["translation_scale"].numbers = {1.2, 1.2, 1.2};
  values["translation_hp_frequency_rad_s"].numbers = {1.0, 1.0, 1.0};
  const auto e = objective("tilt_scale[0]", classical_start(), {"step-brake"}).evaluate_values(values);
  const auto direct = evaluate_directly(values, "step-brake");
  ASSERT_TRUE(e.configured) << e.error;
  ASSERT_GT(direct.limiter_active_samples + direct.violations, 0) << "the test's premise";
  EXPECT_FALSE(e.feasible());
  EXPECT_EQ(e.drives[0].limiter_active_samples, direct.limiter_active_samples);
  const double share =
      (direct.violations + direct.limiter_active_samples) / (2.0 * static_cast<double>(direct.samples.size()));
  EXPECT_DOUBLE_EQ(e.infeasibility, share);
  EXPECT_DOUBLE_EQ(TuningObjective::penalised(e, 10.0), direct.felt_score + 10.0 * (1.0 + std::sqrt(share)));
}

// Seen with `tune --algorithm mpc:profile=custom:…` (a 4 s horizon) from a start with 7 false
// rotation-cue samples on eight drives: with the penalty linear in the share, 500 evaluations
// followed the felt score and kept all 7 (with the square root: feasible at evaluation 496).
// Two infeasible sets as that search met them: one with 7 bad samples and a felt score 0.1
// better, one with a single bad sample. The one nearer to feasible must cost less, with the
// penalty the search uses (10 × a felt score of 2.6).
TEST(TuneObjective, AnInfeasibleSetNearerToFeasibleCostsLessThanABetterFeelingOneFurtherAway) {
  auto infeasible = [](double felt, int bad_samples) {
    Evaluation e;
    e.configured = true;
    e.felt = felt;
    constexpr double kSamples = 8 * 1700;                    // eight drives of ~17 s at 100 Hz
    e.infeasibility = bad_samples / 3.0 / (3.0 * kSamples);  // rotation false cues, as evaluate()
    return e;
  };
  const Evaluation far = infeasible(2.0, 7), near = infeasible(2.1, 1);
  ASSERT_FALSE(far.feasible());
  ASSERT_FALSE(near.feasible());
  const double penalty = 26.0;
  EXPECT_LT(TuningObjective::penalised(near, penalty), TuningObjective::penalised(far, penalty));
  // and a feasible set beats both, even one feeling worse than them by almost the penalty
  Evaluation feasible;
  feasible.configured = true;
  feasible.felt = 2.1 + penalty * 0.99;
  feasible.infeasibility = 0.0;
  EXPECT_LT(TuningObjective::penalised(feasible, penalty), TuningObjective::penalised(near, penalty));
}

TEST(TuneObjective, ASetThatConfigureRefusesIsInfeasibleNotACrash) {
  // At 50 Hz the classical washout refuses a tilt tracking gain above 50 1/s (k·dt > 1).
  auto values = classical_start();
  values["tilt_tracking_gain_1_s"].numbers = {60.0};
  const auto e =
      objective("tilt_scale[0]", classical_start(), {"thesis-lane-change-brake"}, 1, 50.0).evaluate_values(values);
  EXPECT_FALSE(e.configured);
  EXPECT_FALSE(e.feasible());
  EXPECT_NE(e.error.find("thesis-lane-change-brake: tilt_tracking_gain_1_s: k·dt = 1.2"), std::string::npos) << e.error;
  EXPECT_EQ(TuningObjective::penalised(e, 7.0), 21.0);
}

// --- the search ---

TEST(TuneSearch, ASmallRealRunIsNoWorseThanTheStartFeasibleAndReproducible) {
  const auto dut = objective("translation_scale[1],tilt_scale[1]", classical_start(), {"thesis-lane-change-brake"});
  TuningSettings settings;
  settings.max_evaluations = 12;
  std::atomic<bool> stop{false};
  int calls = 0;
  const TuningResult r = run_tuning(
      dut, settings, [&](const Progress& p) { EXPECT_EQ(p.evaluation, ++calls); }, stop);
  EXPECT_EQ(r.evaluations, 12);
  EXPECT_EQ(calls, 12);
  EXPECT_EQ(r.stop_reason, "max evaluations");
  ASSERT_TRUE(r.found_feasible);
  EXPECT_TRUE(r.best.feasible());
  EXPECT_LE(r.best.felt, r.start.felt);
  // The reported best, evaluated again from its values by the evaluator alone, scores the same.
  // (To the last few bits: the same values evaluated inside the objective and here have been seen
  // to differ by 2 ulp, 9e-16 relative, since the canal guard; not explained.)
  const auto direct = evaluate_directly(dut.values_at(r.best_unit), "thesis-lane-change-brake");
  EXPECT_NEAR(direct.felt_score, r.best.felt, 1e-12 * r.best.felt);
  EXPECT_EQ(direct.violations, 0);
  EXPECT_EQ(direct.limiter_active_samples, 0);
  // And the same search again takes the same path.
  const TuningResult again = run_tuning(dut, settings, nullptr, stop);
  EXPECT_EQ(again.best_unit, r.best_unit);
}

TEST(TuneSearch, AnInfeasibleStartIsLeftForAFeasibleSet) {
  auto start = classical_start();
  start["translation_scale"].numbers = {1.2, 0.4, 0.4};
  start["translation_hp_frequency_rad_s"].numbers = {1.0, 4.0, 3.0};
  const auto dut = objective("translation_scale[0]", start, {"step-brake"});
  TuningSettings settings;
  settings.max_evaluations = 25;
  settings.initial_step = 0.2;
  std::atomic<bool> stop{false};
  const TuningResult r = run_tuning(dut, settings, nullptr, stop);
  ASSERT_TRUE(r.start.configured);
  ASSERT_FALSE(r.start.feasible()) << "the test's premise";
  ASSERT_TRUE(r.found_feasible) << r.evaluations << " evaluations";
  EXPECT_TRUE(r.best.feasible());
  EXPECT_LT(dut.values_at(r.best_unit).at("translation_scale").numbers[0], 1.2);
}

// Feasibility first: from the same infeasible start, the search scores every evaluation by the
// infeasibility alone (√share, the felt score relative to the start's a 1e-3 tie-break) until the
// first feasible set, then by the penalised felt score; without it, by the penalised felt score
// throughout. (Where it matters, `tune` of the 4 s MPC from a start with 30 limiter samples and 9
// false rotation cues, 500 evaluations: first feasible at 430 instead of 496,
// docs/results/tuning.md.)
TEST(TuneSearch, FeasibilityFirstScoresByTheInfeasibilityAloneUntilTheFirstFeasibleSet) {
  auto start = classical_start();
  start["translation_scale"].numbers = {1.2, 0.4, 0.4};
  start["translation_hp_frequency_rad_s"].numbers = {1.0, 4.0, 3.0};
  const auto dut = objective("translation_scale[0]", start, {"step-brake"});
  std::atomic<bool> stop{false};
  for (const bool first : {true, false}) {
    TuningSettings settings;
    settings.max_evaluations = 25;
    settings.initial_step = 0.2;
    settings.feasibility_first = first;
    std::vector<Progress> seen;
    const TuningResult r = run_tuning(
        dut, settings, [&](const Progress& p) { seen.push_back(p); }, stop);
    ASSERT_FALSE(r.start.feasible()) << "the test's premise";
    ASSERT_TRUE(r.found_feasible) << first;
    ASSERT_GE(r.first_feasible_evaluation, 2);
    const double start_felt = r.start.felt, penalty = 10.0 * start_felt;
    for (const Progress& p : seen) {
      const bool before = p.evaluation <= r.first_feasible_evaluation;
      if (p.evaluation < r.first_feasible_evaluation) EXPECT_FALSE(p.result.feasible()) << p.evaluation;
      if (p.evaluation == r.first_feasible_evaluation) EXPECT_TRUE(p.result.feasible());
      // The start is scored before either search begins, with the penalty its own felt score sets
      // (it was scored with a penalty of 1).
      EXPECT_EQ(p.feasibility_phase, first && before && p.evaluation > 1) << first << " " << p.evaluation;
      const double expected = p.feasibility_phase
                                  ? std::sqrt(p.result.infeasibility) + 1e-3 * p.result.felt / start_felt
                                  : TuningObjective::penalised(p.result, penalty);
      EXPECT_NEAR(p.objective, expected, 1e-12 * std::abs(expected)) << first << " " << p.evaluation;
    }
    EXPECT_TRUE(r.best.feasible());
  }
}

TEST(TuneSearch, RefusedSetsAreSkippedAndTheBestConfigures) {
  // At 50 Hz the gain is refused above 50 1/s; a large first step (10^(2·(0.35 + 0.5)) ≈ 50.1) lands there.
  const auto dut = objective("tilt_tracking_gain_1_s=1:100", classical_start(), {"thesis-lane-change-brake"}, 1, 50.0);
  TuningSettings settings;
  settings.max_evaluations = 10;
  settings.initial_step = 0.5;
  std::atomic<bool> stop{false};
  int refused = 0;
  const TuningResult r = run_tuning(
      dut, settings, [&](const Progress& p) { refused += p.result.configured ? 0 : 1; }, stop);
  EXPECT_GT(refused, 0);
  ASSERT_TRUE(r.found_feasible);
  EXPECT_LE(dut.values_at(r.best_unit).at("tilt_tracking_gain_1_s").numbers[0], 50.0);
}

TEST(TuneSearch, AStopRequestEndsTheSearchWithTheBestSoFar) {
  const auto dut = objective("translation_scale[1]", classical_start(), {"thesis-lane-change-brake"});
  TuningSettings settings;
  settings.max_evaluations = 50;
  std::atomic<bool> stop{false};
  double best_seen = INFINITY;
  const TuningResult r = run_tuning(
      dut, settings,
      [&](const Progress& p) {
        if (p.result.feasible()) best_seen = std::min(best_seen, p.result.felt);
        if (p.evaluation == 3) stop = true;
      },
      stop);
  EXPECT_EQ(r.evaluations, 3);
  EXPECT_EQ(r.stop_reason, "interrupted");
  EXPECT_EQ(r.best.felt, best_seen);
}

TEST(TuneSearch, EveryMethodRunsAndKeepsTheStartAsAFloor) {
  const auto dut = objective("translation_scale[1]", classical_start(), {"thesis-lane-change-brake"});
  std::atomic<bool> stop{false};
  for (const auto& m : method_names()) {
    TuningSettings settings;
    settings.method = m;
    settings.max_evaluations = 5;
    const TuningResult r = run_tuning(dut, settings, nullptr, stop);
    EXPECT_EQ(r.evaluations, 5) << m;
    EXPECT_TRUE(r.found_feasible) << m;
    EXPECT_LE(r.best.felt, r.start.felt) << m;
  }
  TuningSettings bad;
  bad.method = "newton";
  EXPECT_THROW(run_tuning(dut, bad, nullptr, stop), std::invalid_argument);
}

// --- the YAML fragment ---

TEST(TuneReport, TheFragmentLoadsAsTheConfigurationsAlgorithmsSection) {
  Report r;
  r.algorithm = "classical";
  r.method = "LN_SBPLX";
  r.config_file = "config/otolith.yaml";
  r.date = "2026-12-15";
  r.free = parse("translation_scale[1],tilt_tracking_gain_1_s");
  r.tuned = {0.51234, 7.5};
  r.values = apply_values(r.free, r.tuned, classical_start());
  r.before.drives = {{"slalom", 1.0, 0, 0, 100}};
  r.after.drives = {{"slalom", 0.9, 0, 0, 100}};
  r.before.felt = 1.0;
  r.after.felt = 0.9;
  const std::string yaml = yaml_fragment(r, classical_specs());
  EXPECT_NE(yaml.find("  classical:\n    translation_scale: [0.4, 0.51234, 0.4]\n    tilt_tracking_gain_1_s: 7.5\n"),
            std::string::npos)
      << yaml;
  EXPECT_NE(yaml.find("LN_SBPLX"), std::string::npos);
  EXPECT_NE(yaml.find("2026-12-15"), std::string::npos);
  const ServerConfig c = load_config_from_string("algorithms:\n" + yaml, "fragment", ".");
  const auto& p = c.algorithm_parameters.at("classical");
  EXPECT_EQ(p.vector("translation_scale"), (std::vector<double>{0.4, 0.51234, 0.4}));
  EXPECT_EQ(p.number("tilt_tracking_gain_1_s"), 7.5);
}

TEST(TuneObjective, FalseRotationCuesAreInfeasibleWhenForbiddenAndPenalisedByTheirShare) {
  // The classical washout with the yaw high-pass it had before 2026-12-18 (0.5, 1 rad/s, ζ 1):
  // its phase lead makes the platform's yaw felt opposite to the car's on the double lane change.
  auto values = classical_start();
  values["rotation_scale"].numbers = {0.5, 0.5, 0.5};
  values["rotation_hp_frequency_rad_s"].numbers = {1.0, 1.0, 1.0};
  values["rotation_hp_damping"].numbers = {1.0, 1.0, 1.0};
  // The canal guard off: it bounds the rotation channel too since 2026-12-24 and removes these.
  values["tilt_felt_rate_fraction"].numbers = {100.0};
  const auto direct = evaluate_directly(values, "double-lane-change");
  const int rotation = direct.channel_false_cues[3] + direct.channel_false_cues[4] + direct.channel_false_cues[5];
  ASSERT_GT(rotation, 0) << "the test's premise";
  ASSERT_EQ(direct.violations + direct.limiter_active_samples, 0) << "the test's premise";

  evaluation::EvaluationSettings settings = evaluation_settings(defaults());
  std::vector<Drive> drives = {{"double-lane-change", load_drive("double-lane-change", "", 100.0)}};
  auto free = parse_free_parameters("tilt_scale[0]", classical_specs(), classical_start());
  const TuningObjective allowed(settings.context, settings, "classical", classical_start(), free, drives, 1);
  const TuningObjective forbidden(settings.context, settings, "classical", classical_start(), free, drives, 1,
                                  FeasibilityRules{true});
  // THEN allowed, the set is feasible; forbidden, it is not, by its share of rotation false cues
  const auto a = allowed.evaluate_values(values), f = forbidden.evaluate_values(values);
  EXPECT_TRUE(a.feasible());
  EXPECT_EQ(f.drives[0].rotation_false_cues, rotation);
  EXPECT_FALSE(f.feasible());
  EXPECT_DOUBLE_EQ(f.infeasibility, rotation / 3.0 / (3.0 * static_cast<double>(direct.samples.size())));
  EXPECT_EQ(f.felt, a.felt);
  // AND the default set (the yaw chosen with false cues forbidden) is feasible under the rule
  EXPECT_TRUE(forbidden.evaluate_values(classical_start()).feasible());
}

// The rule tune enforces is the evaluator's false-cue count, on the body rates the canals feel
// (ω = R(φ, θ)·β̇, issue 24), not on the Euler rates the platform is commanded in. A classical set
// that never rolls (no roll tilt, no roll rotation cue: the commanded roll rate is zero at every
// tick) but renders a quick 30 °/s swerve's yaw in full (scale 1, high-pass at 1 rad/s: about 22 °/s
// at its peak) while pitched nose-up by a sustained acceleration is felt in roll: by hand,
// ω_x = φ̇ − ψ̇ sin θ = −22 °/s × sin 10.6° (asin(0.6·3/g)) = −4.0 °/s, over the 3.0 °/s threshold
// while the car does not roll. An Euler-rate rule would pass it; tune counts those samples and
// refuses it (this held before issue 24 too: tune's rule is the evaluator's count).
TEST(TuneObjective, TheFalseRotationRuleCountsBodyRatesAYawFeltInRollDuringAPitchTilt) {
  std::vector<VehicleSample> drive;
  for (int k = 0; k <= 1600; ++k) {
    VehicleSample s;
    s.t = k * 0.01;
    // a quick swerve at t = 9 s: 0.2 s up to 30 °/s, 0.4 s held, 0.2 s down
    const double turn = std::clamp(std::min((s.t - 9.0) / 0.2, (9.8 - s.t) / 0.2), 0.0, 1.0);
    s.specific_force = Vec3(3.0 * std::clamp((s.t - 2.0) / 0.5, 0.0, 1.0), 4.4 * turn, -kGravity);
    s.angular_velocity.z() = 30.0 * M_PI / 180.0 * turn;
    drive.push_back(s);
  }
  auto values = classical_start();
  values["tilt_scale"].numbers = {0.0, 0.6};           // roll, pitch: no roll tilt
  values["rotation_scale"].numbers = {0.0, 0.0, 1.0};  // no roll or pitch cue; the yaw in full
  values["rotation_hp_frequency_rad_s"].numbers = {1.0, 1.0, 1.0};
  // The canal guard off: it bounds the rotation channel too since 2026-12-24 (the yaw by its leak
  // into roll; the test below).
  values["tilt_felt_rate_fraction"].numbers = {100.0};
  evaluation::EvaluationSettings settings = evaluation_settings(defaults());
  settings.engine.vehicle_head_offset_m = settings.simulator_head_offset_m = Vec3::Zero();
  auto dut = cueing::make_algorithm("classical");
  dut->configure(settings.context, ParameterValues::resolve(dut->parameter_specs(), values));
  const auto direct = evaluation::evaluate(drive, std::move(dut), settings);
  // The premise: never a roll rate commanded, a pitch tilt and a large yaw rate
  double peak_roll_rate = 0.0, peak_pitch = 0.0, peak_yaw_rate = 0.0;
  for (const auto& s : direct.samples) {
    peak_roll_rate = std::max(peak_roll_rate, std::abs(s.command.velocity(3)));
    peak_pitch = std::max(peak_pitch, s.command.pose(4));
    peak_yaw_rate = std::max(peak_yaw_rate, s.command.velocity(5));
  }
  ASSERT_EQ(peak_roll_rate, 0.0);
  ASSERT_GT(peak_pitch, 9.0 * M_PI / 180.0);
  ASSERT_GT(peak_yaw_rate, 20.0 * M_PI / 180.0);
  ASSERT_GT(direct.channel_false_cues[3], 0) << "the evaluator feels the yaw in roll";
  ASSERT_EQ(direct.violations + direct.limiter_active_samples, 0);

  std::vector<Drive> drives = {{"accelerating turn", drive}};
  auto free = parse_free_parameters("tilt_scale[0]", classical_specs(), values);
  const TuningObjective forbidden(settings.context, settings, "classical", values, free, drives, 1,
                                  FeasibilityRules{true});
  const auto f = forbidden.evaluate_values(values);
  EXPECT_EQ(f.drives[0].rotation_false_cues,
            direct.channel_false_cues[3] + direct.channel_false_cues[4] + direct.channel_false_cues[5]);
  EXPECT_FALSE(f.feasible());

  // AND with the canal guard on (its default 0.8), which bounds the rotation channel's yaw by what
  // it makes felt in every body axis (issue 24, docs/design/canal-guard.md#the-washouts-rotation-channel),
  // the same set is felt in roll no more than the guard allows: no false roll cue, the yaw held
  // below what it was (the car does not roll, so the roll band is ±0.8 × 3.0 °/s: at θ ≈ 10.6° a
  // yaw of at most about 2.4 / sin 10.6° ≈ 13 °/s, less the canal's overshoot of a held rate)
  values["tilt_felt_rate_fraction"].numbers = {0.8};
  auto guarded = cueing::make_algorithm("classical");
  guarded->configure(settings.context, ParameterValues::resolve(guarded->parameter_specs(), values));
  const auto on = evaluation::evaluate(drive, std::move(guarded), settings);
  double guarded_yaw_rate = 0.0, felt_roll = 0.0;
  for (const auto& s : on.samples) {
    guarded_yaw_rate = std::max(guarded_yaw_rate, s.command.velocity(5));
    felt_roll = std::max(felt_roll, std::abs(s.felt_platform.angular_velocity.x()));
  }
  EXPECT_EQ(on.channel_false_cues[3], 0);
  EXPECT_LT(guarded_yaw_rate, peak_yaw_rate);
  EXPECT_LE(felt_roll, 3.0 * M_PI / 180.0);
  EXPECT_EQ(on.violations + on.limiter_active_samples, 0);
}

// Issue 24: the felt score rewards tracking, and a search left free buys it with false specific-force
// cues. With caps (the CLI's --false-cues force: the start's counts) a set over its cap on a drive is
// infeasible by the samples over it; at the cap it is feasible.
TEST(TuneObjective, FalseForceCuesOverTheCapAreInfeasibleByTheSamplesOverIt) {
  const auto direct = evaluate_directly(classical_start(), "double-lane-change");
  const int force = direct.channel_false_cues[0] + direct.channel_false_cues[1] + direct.channel_false_cues[2];
  ASSERT_GT(force, 10) << "the test's premise: the classical washout's false sway on the double lane change";
  ASSERT_EQ(direct.violations + direct.limiter_active_samples, 0) << "the test's premise";
  const double samples = static_cast<double>(direct.samples.size());

  evaluation::EvaluationSettings settings = evaluation_settings(defaults());
  std::vector<Drive> drives = {{"double-lane-change", load_drive("double-lane-change", "", 100.0)}};
  auto free = parse_free_parameters("tilt_scale[0]", classical_specs(), classical_start());
  const auto objective = [&](bool rotation, std::vector<int> caps) {
    FeasibilityRules rules;
    rules.forbid_rotation_false_cues = rotation;
    rules.force_false_cue_caps = std::move(caps);
    return TuningObjective(settings.context, settings, "classical", classical_start(), free, drives, 1, rules);
  };
  // AT the cap: feasible, the count the evaluator's
  const auto at = objective(false, {force}).evaluate_values(classical_start());
  EXPECT_EQ(at.drives[0].force_false_cues, force);
  EXPECT_TRUE(at.feasible());
  // OVER it by 10: (10 / 3) / (3 · samples), and with the rotation rule a fourth term in the divisor
  const auto over = objective(false, {force - 10}).evaluate_values(classical_start());
  EXPECT_FALSE(over.feasible());
  EXPECT_DOUBLE_EQ(over.infeasibility, 10.0 / 3.0 / (3.0 * samples));
  const auto both = objective(true, {force - 10}).evaluate_values(classical_start());
  EXPECT_EQ(both.drives[0].rotation_false_cues, 0);
  EXPECT_DOUBLE_EQ(both.infeasibility, 10.0 / 3.0 / (4.0 * samples));
  EXPECT_EQ(over.felt, at.felt);
  // AND a cap list that is not one per drive is refused
  EXPECT_THROW(objective(false, {force, force}), std::invalid_argument);
}

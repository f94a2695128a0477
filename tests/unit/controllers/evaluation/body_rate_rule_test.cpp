// One rotation rule, in body rates (docs/design/frames.md#body-rates, docs/design/canal-guard.md; issue 24): the canals
// feel the platform's body rates ω = R(φ, θ)·β̇, so a yaw rate during a sustained pitch tilt is felt in roll, ω_x = φ̇ −
// ψ̇ sin θ. The evaluator (the yardstick) feels exactly that; the washouts' canal guard, the rules oracle and `otolith
// tune` must bound the same quantity.
#include <gtest/gtest.h>

#include <cmath>

#include "controllers/algorithm/motion_cueing_algorithm.hpp"
#include "controllers/evaluation/evaluation.hpp"
#include "controllers/evaluation/perception.hpp"
#include "controllers/oracle/oracle_cueing.hpp"
#include "server/config/server_config.hpp"
#include "server/eval/eval_inputs.hpp"

using namespace otolith;

namespace {
constexpr double kDeg = M_PI / 180.0;

double ramp(double t, double t0, double length) {
  return std::clamp((t - t0) / length, 0.0, 1.0);
}

// Accelerating through a tight turn (a corner's exit under power), at the driver's head, 100 Hz:
// a 3 m/s² acceleration from t = 2 s (by default; ramped in over 0.5 s) held to the end; from
// t = 9 s, still accelerating, a right turn: the yaw rate ramps to 30 °/s over 1 s with its centripetal
// f_y = v·r = 4.4 m/s² (30 km/h); the car itself neither rolls nor pitches (its felt roll and pitch
// are zero, so any felt platform roll or pitch is a false cue). Accelerating, the cab is pitched
// nose-up (θ > 0) and the yaw leaks into felt roll as −ψ̇ sin θ < 0, the sign of the roll tilt the
// right turn asks for (φ = −asin(f_y/g) < 0): they add. (Braking into the turn they oppose at the
// onset; the built-in braking-turn drive has both.)
std::vector<VehicleSample> accelerating_turn(double accelerate_at = 2.0, double turn_at = 9.0, double end = 16.0) {
  std::vector<VehicleSample> d;
  for (int k = 0; k <= static_cast<int>(std::lround(end * 100.0)); ++k) {
    VehicleSample s;
    s.t = k * 0.01;
    const double turn = ramp(s.t, turn_at, 1.0);
    s.specific_force = Vec3(3.0 * ramp(s.t, accelerate_at, 0.5), 4.4 * turn, -kGravity);
    s.angular_velocity.z() = 30.0 * kDeg * turn;
    s.angular_acceleration.z() = s.t > turn_at && s.t < turn_at + 1.0 ? 30.0 * kDeg : 0.0;
    d.push_back(s);
  }
  return d;
}

evaluation::EvaluationSettings settings_without_head_offsets() {
  evaluation::EvaluationSettings s;
  s.engine.vehicle_head_offset_m = Vec3::Zero();
  s.simulator_head_offset_m = Vec3::Zero();
  return s;
}

int rotation_false_cues(const evaluation::AlgorithmEvaluation& r) {
  return r.channel_false_cues[3] + r.channel_false_cues[4] + r.channel_false_cues[5];
}

// No false rotation cue, the felt roll rate within `bound` over the window, the platform within its
// limits without the limiter.
void expect_no_roll_felt(const evaluation::AlgorithmEvaluation& r, double bound) {
  double peak_felt_roll = 0.0;
  for (const auto& s : r.samples)
    if (s.in_window) peak_felt_roll = std::max(peak_felt_roll, std::abs(s.felt_platform.angular_velocity.x()));
  EXPECT_EQ(rotation_false_cues(r), 0) << "roll " << r.channel_false_cues[3] << " pitch " << r.channel_false_cues[4]
                                       << " yaw " << r.channel_false_cues[5];
  EXPECT_LE(peak_felt_roll, bound) << "peak felt roll " << peak_felt_roll / kDeg << " °/s";
  EXPECT_EQ(r.violations, 0);
  EXPECT_EQ(r.limiter_active_samples, 0);
}

std::unique_ptr<oracle::OracleCueing> rules_oracle(const cueing::CueingContext& context, int relinearizations) {
  auto dut = std::make_unique<oracle::OracleCueing>();
  ParameterValue fraction, head, passes;
  fraction.numbers = {0.9};
  head.numbers = {0.0, 0.0, 0.0};
  passes.numbers = {static_cast<double>(relinearizations)};
  dut->configure(context,
                 ParameterValues::resolve(oracle::OracleCueing::specs(), {{"rotation_felt_fraction", fraction},
                                                                          {"vertical_tilt_fraction", fraction},
                                                                          {"head_offset_m", head},
                                                                          {"rotation_relinearizations", passes}}));
  return dut;
}

// The largest difference, per axis, between the solved oracle's felt rotation at the QP nodes in
// its own model (C·x_j) and the evaluator's: a vestibular model on the body rates of the plan's
// commands (platform_head_motion), aligned as evaluate() aligns them (sample k sees the state at
// t_k, the command of tick k − 1).
Vec3 model_against_evaluator(const oracle::OracleCueing& dut, const cueing::CueingContext& context,
                             std::size_t samples) {
  const oracle::OracleProblem& p = dut.problem();
  vestibular::VestibularSystem felt(context.vestibular, context.sample_time_s, false);
  Vec3 worst = Vec3::Zero();
  PlatformState now;  // neutral at t_0
  for (std::size_t k = 0; k < samples; ++k) {
    const vestibular::Sensation y =
        felt.step(Vec3(0.0, 0.0, -kGravity), evaluation::platform_head_motion(now, Vec3::Zero()).angular_velocity);
    const int j = static_cast<int>(k) / p.steps_per_node;
    if (static_cast<int>(k) % p.steps_per_node == 0 && j <= p.nodes) {
      const Eigen::VectorXd x =
          dut.solution().segment(oracle::OracleProblem::state_index(j, 0), oracle::OraclePlant::kStates);
      const Eigen::Vector3d model = p.plant.c.bottomRows(3) * x;
      worst = worst.cwiseMax((model - y.angular_velocity).cwiseAbs());
    }
    now = dut.plan()[k];
  }
  return worst;
}
}  // namespace

// The yardstick: the evaluator's felt platform rotation is driven by the body rates of the
// command's attitude and Euler rates. By hand, at φ = 4°, θ = −13° with (φ̇, θ̇, ψ̇) =
// (1, −2, 8) °/s (sin 13° = 0.2249511, cos 13° = 0.9743701, sin 4° = 0.0697565, cos 4° = 0.9975641):
// ω_x = φ̇ − ψ̇ sin θ = 1 + 8·0.2249511 = 2.7996088 °/s,
// ω_y = θ̇ cos φ + ψ̇ sin φ cos θ = −1.9951281 + 8·0.0697565·0.9743701 = −1.4513791 °/s,
// ω_z = −θ̇ sin φ + ψ̇ cos φ cos θ = 0.1395129 + 8·0.9975641·0.9743701 = 7.9154853 °/s.
TEST(BodyRateRule, TheEvaluatorFeelsTheBodyRatesOfTheCommand) {
  PlatformState c;
  c.pose(3) = 4.0 * kDeg;
  c.pose(4) = -13.0 * kDeg;
  c.velocity(3) = 1.0 * kDeg;
  c.velocity(4) = -2.0 * kDeg;
  c.velocity(5) = 8.0 * kDeg;
  const auto head = evaluation::platform_head_motion(c, Vec3::Zero());
  EXPECT_NEAR(head.angular_velocity.x() / kDeg, 2.7996088, 1e-6);
  EXPECT_NEAR(head.angular_velocity.y() / kDeg, -1.4513791, 1e-6);
  EXPECT_NEAR(head.angular_velocity.z() / kDeg, 7.9154853, 1e-6);
}

// The washouts on the accelerating turn. By hand: the acceleration tilts the cab nose-up (the
// classical washout's asin(0.6·3/g) = 10.6°; the LQ filters less), and the turn's yaw cue then
// leaks into felt roll, ω_x = φ̇ − ψ̇ sin θ: the classical washout's yaw channel (scale 0.28,
// high-passed) peaks at about 5.3 °/s, at θ = 10.5° a leak of −5.3·0.182 = −0.97 °/s, and the roll
// tilt for the turn's f_y (φ̇ < 0) came on top of it at the guard's 80 % of the 3.0 °/s threshold,
// 2.4 °/s: felt roll 2.4 + 0.97 = 3.4 °/s, beyond the threshold while the car's is zero (measured on
// the Euler-rate guard: 3.23 °/s, 54 false roll samples; adaptive 3.49 °/s, 105; optimal and
// nonlinear, whose yaw is weaker, 2.89 and 2.88 °/s, over their 90 % × 1.05 = 2.835 °/s). Bounding
// the body rate, the roll tilt gets what the leak leaves.
class WashoutBodyRateRule : public ::testing::TestWithParam<std::string> {};

TEST_P(WashoutBodyRateRule, YawDuringASustainedPitchTiltIsNotFeltInRoll) {
  static const server::ServerConfig config = server::load_config(OTOLITH_SOURCE_DIR "/config/otolith.yaml");
  const evaluation::EvaluationSettings settings = settings_without_head_offsets();
  const auto r =
      evaluation::evaluate(accelerating_turn(), server::make_configured_algorithm(config, GetParam()), settings);
  // The premise: the cab is pitched well down when the turn comes, and yaws
  double pitch_at_turn = 0.0, peak_yaw_rate = 0.0;
  for (const auto& s : r.samples) {
    if (std::abs(s.t - 9.0) < 1e-9) pitch_at_turn = s.command.pose(4);
    peak_yaw_rate = std::max(peak_yaw_rate, std::abs(s.command.velocity(5)));
  }
  ASSERT_GT(pitch_at_turn, 5.0 * kDeg);
  ASSERT_GT(peak_yaw_rate, 2.0 * kDeg);
  const double fraction = config.algorithm_parameters.at(GetParam()).number("tilt_felt_rate_fraction");
  // The guard predicts with the rate held (5 % for that, as in canal_guard_test)
  expect_no_roll_felt(r, fraction * 1.05 * settings.context.vestibular.canal[0].threshold_rad_s);
}

INSTANTIATE_TEST_SUITE_P(Washouts, WashoutBodyRateRule,
                         ::testing::Values("classical", "adaptive", "optimal", "nonlinear"));

// The rules oracle on the same drive: its rows bound the felt rates of its own model, which must be
// the evaluator's (body rates, each loop tick's rate held over the tick), or the evaluator finds
// the yaw it plans during the tilt in roll. Solved about rest (ω ≈ β̇, rotation_relinearizations=0:
// the model of main but for the sampling) the evaluator counts false roll cues (main, on the 16 s
// drive: 360); re-linearised once about that solution (the default) none, and the model's felt
// rotation at every node agrees with the evaluator's (a vestibular model on the body rates of the
// plan's commands, aligned as evaluate() aligns them: sample k sees the state at t_k) within the
// rule's 10 % margin. Measured on this 8 s drive: 1.20/0.62/0.34 °/s (roll/pitch/yaw) and 2 false
// roll samples about rest, 0.10/0.18/0.04 °/s re-linearised once; on the 16 s one 2.28/1.11/0.71,
// 0.26/0.36/0.22 once, 0.09/0.01/0.02 twice.
TEST(OracleBodyRateRule, ReLinearisedTheRulesOracleFeelsWhatTheEvaluatorFeelsAndHasNoFalseRotationCue) {
  const evaluation::EvaluationSettings settings = settings_without_head_offsets();
  // The oracle knows the drive in advance and tilts before the acceleration: the same turn, sooner
  // and shorter (8 s: three solves of it are the suite's longest test).
  const auto motion = accelerating_turn(0.5, 4.0, 8.0);
  struct Outcome {
    Vec3 model_error = Vec3::Zero();
    evaluation::AlgorithmEvaluation evaluation;
    double peak_pitch = 0.0, peak_yaw_rate = 0.0;
  };
  auto run = [&](int relinearizations) {
    auto dut = rules_oracle(settings.context, relinearizations);
    dut->set_known_drive(evaluation::drive_at_head(motion, Vec3::Zero()));
    Outcome o;
    o.model_error = model_against_evaluator(*dut, settings.context, motion.size());
    for (const auto& c : dut->plan()) {
      o.peak_pitch = std::max(o.peak_pitch, std::abs(c.pose(4)));
      o.peak_yaw_rate = std::max(o.peak_yaw_rate, std::abs(c.velocity(5)));
    }
    o.evaluation = evaluation::evaluate(motion, std::move(dut), settings);  // the same drive: not solved again
    return o;
  };
  const Outcome rest = run(0), relinearised = run(1);
  // The premise: the plan pitches and yaws, and about rest the model misses the yaw felt in roll
  ASSERT_GT(relinearised.peak_pitch, 5.0 * kDeg);
  ASSERT_GT(relinearised.peak_yaw_rate, 3.0 * kDeg);
  EXPECT_GT(rest.model_error.x(), 1.0 * kDeg);
  EXPECT_GT(rest.evaluation.channel_false_cues[3], 0);
  // THEN re-linearised, the model feels what the evaluator feels, within the rule's margin
  for (std::size_t a = 0; a < 3; ++a)
    EXPECT_LT(relinearised.model_error(static_cast<Eigen::Index>(a)),
              0.1 * settings.context.vestibular.canal[a].threshold_rad_s)
        << "axis " << a << ": " << relinearised.model_error(static_cast<Eigen::Index>(a)) / kDeg << " °/s";
  const auto& r = relinearised.evaluation;
  EXPECT_EQ(rotation_false_cues(r), 0) << "roll " << r.channel_false_cues[3] << " pitch " << r.channel_false_cues[4]
                                       << " yaw " << r.channel_false_cues[5];
  EXPECT_EQ(r.violations + r.limiter_active_samples, 0);
}

// Where ω = β̇ exactly (roll alone: a sway force's tilt, no yaw), the model about rest is the
// evaluator's to rounding, sampling included: the canals see each loop tick's rate held over the
// tick, as the evaluator's do. (Continuous canals, driven between the ticks too, differ by up to
// dt/2 of the rate's change, 0.3 °/s at the slalom's roll accelerations, over the rule's 10 %
// margin: re-linearised but continuous, the rules oracle left 1 false roll and 2 false yaw samples
// on the slalom, 2 false roll samples on the double lane change.)
TEST(OracleBodyRateRule, WithoutYawTheModelIsTheEvaluatorTickByTick) {
  const evaluation::EvaluationSettings settings = settings_without_head_offsets();
  std::vector<VehicleSample> motion;
  for (int k = 0; k <= 800; ++k) {
    VehicleSample s;
    s.t = k * 0.01;
    s.specific_force.y() = 2.5 * std::pow(std::sin(M_PI * std::clamp((s.t - 0.5) / 6.0, 0.0, 1.0)), 2);
    motion.push_back(s);
  }
  auto dut = rules_oracle(settings.context, 0);
  dut->set_known_drive(evaluation::drive_at_head(motion, Vec3::Zero()));
  double peak_roll_rate = 0.0;
  for (const auto& c : dut->plan()) peak_roll_rate = std::max(peak_roll_rate, std::abs(c.velocity(3)));
  ASSERT_GT(peak_roll_rate, 1.0 * kDeg);  // the premise: it tilts
  const Vec3 error = model_against_evaluator(*dut, settings.context, motion.size());
  EXPECT_LT(error.maxCoeff(), 1e-9) << error.transpose() / kDeg << " °/s";
}

// The MPC on the accelerating turn, shipped configuration. By hand: accelerating at 3 m/s² the MPC
// pitches the cab nose-up to render the sustained surge (θ > 0), and the turn's 30 °/s yaw, which it
// renders as a yaw cue (its felt-rotation band lets the yaw be felt up to rotation_cue_fraction 0.6
// of the car's felt yaw: up to ~15 °/s of platform yaw at the turn's onset), then leaks into felt
// roll as −ψ̇ sin θ: at θ = 5° a 10 °/s yaw is felt as −0.87 °/s of roll, on top of the roll tilt the
// turn's f_y asks for (φ̇ < 0, the same sign), which its Euler-rate rows let reach the band
// 0.9 × 3.0 °/s: the sum beyond the roll threshold while the car feels no roll. Bounding the body
// rates ω = R(φ, θ)·β̇ (linearised about the predicted attitude) the roll tilt gets what the leak
// leaves, and the yaw's felt share in pitch and yaw (ω_y ∋ ψ̇ sin φ cos θ) is counted too.
TEST(MpcBodyRateRule, YawDuringASustainedPitchTiltIsNotFeltInRoll) {
  static const server::ServerConfig config = server::load_config(OTOLITH_SOURCE_DIR "/config/otolith.yaml");
  const evaluation::EvaluationSettings settings = settings_without_head_offsets();
  const auto r = evaluation::evaluate(accelerating_turn(), server::make_configured_algorithm(config, "mpc"), settings);
  double pitch_at_turn = 0.0, peak_yaw_rate = 0.0;
  for (const auto& s : r.samples) {
    if (std::abs(s.t - 9.0) < 1e-9) pitch_at_turn = s.command.pose(4);
    peak_yaw_rate = std::max(peak_yaw_rate, std::abs(s.command.velocity(5)));
  }
  // The premise: the cab is pitched nose-up when the turn comes, and yaws
  ASSERT_GT(pitch_at_turn, 2.0 * kDeg);
  ASSERT_GT(peak_yaw_rate, 3.0 * kDeg);
  const double fraction = config.algorithm_parameters.at("mpc").number("rotation_felt_fraction");
  expect_no_roll_felt(r, fraction * 1.05 * settings.context.vestibular.canal[0].threshold_rad_s);
}

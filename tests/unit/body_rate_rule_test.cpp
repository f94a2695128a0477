// One rotation rule, in body rates (algorithms.md §1, §4; issue 24): the canals feel the platform's
// body rates ω = R(φ, θ)·β̇, so a yaw rate during a sustained pitch tilt is felt in roll,
// ω_x = φ̇ − ψ̇ sin θ. The evaluator (the yardstick) feels exactly that; the washouts' canal guard,
// the rules oracle and `otolith tune` must bound the same quantity.
#include <gtest/gtest.h>

#include <cmath>

#include "controllers/algorithm/motion_cueing_algorithm.hpp"
#include "controllers/evaluation/evaluation.hpp"
#include "controllers/evaluation/perception.hpp"
#include "server/config/server_config.hpp"
#include "server/eval/eval_inputs.hpp"

using namespace otolith;

namespace {
constexpr double kDeg = M_PI / 180.0;

double ramp(double t, double t0, double length) { return std::clamp((t - t0) / length, 0.0, 1.0); }

// Accelerating through a tight turn (a corner's exit under power), at the driver's head, 100 Hz:
// a 3 m/s² acceleration from t = 2 s (ramped in over 0.5 s) held to the end; from t = 9 s, still
// accelerating, a right turn: the yaw rate ramps to 30 °/s over 1 s with its centripetal
// f_y = v·r = 4.4 m/s² (30 km/h); the car itself neither rolls nor pitches (its felt roll and pitch
// are zero, so any felt platform roll or pitch is a false cue). Accelerating, the cab is pitched
// nose-up (θ > 0) and the yaw leaks into felt roll as −ψ̇ sin θ < 0, the sign of the roll tilt the
// right turn asks for (φ = −asin(f_y/g) < 0): they add. (Braking into the turn they oppose at the
// onset; the built-in braking-turn drive has both.)
std::vector<VehicleSample> accelerating_turn() {
  std::vector<VehicleSample> d;
  for (int k = 0; k <= 1600; ++k) {
    VehicleSample s;
    s.t = k * 0.01;
    const double turn = ramp(s.t, 9.0, 1.0);
    s.specific_force = Vec3(3.0 * ramp(s.t, 2.0, 0.5), 4.4 * turn, -kGravity);
    s.angular_velocity.z() = 30.0 * kDeg * turn;
    s.angular_acceleration.z() = s.t > 9.0 && s.t < 10.0 ? 30.0 * kDeg : 0.0;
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
  const auto r = evaluation::evaluate(accelerating_turn(), server::make_configured_algorithm(config, GetParam()), settings);
  // The premise: the cab is pitched well down when the turn comes, and yaws
  double pitch_at_turn = 0.0, peak_yaw_rate = 0.0;
  for (const auto& s : r.samples) {
    if (std::abs(s.t - 9.0) < 1e-9) pitch_at_turn = s.command.pose(4);
    peak_yaw_rate = std::max(peak_yaw_rate, std::abs(s.command.velocity(5)));
  }
  ASSERT_GT(pitch_at_turn, 5.0 * kDeg);
  ASSERT_GT(peak_yaw_rate, 2.0 * kDeg);
  const double fraction = config.algorithm_parameters.at(GetParam()).number("tilt_felt_rate_fraction");
  double peak_felt_roll = 0.0;
  for (const auto& s : r.samples)
    if (s.in_window) peak_felt_roll = std::max(peak_felt_roll, std::abs(s.felt_platform.angular_velocity.x()));
  EXPECT_EQ(rotation_false_cues(r), 0) << "roll " << r.channel_false_cues[3] << " pitch " << r.channel_false_cues[4]
                                       << " yaw " << r.channel_false_cues[5];
  // The guard predicts with the rate held (5 % for that, as in canal_guard_test)
  EXPECT_LE(peak_felt_roll, fraction * 1.05 * settings.context.vestibular.canal[0].threshold_rad_s)
      << "peak felt roll " << peak_felt_roll / kDeg << " °/s";
  EXPECT_EQ(r.violations, 0);
  EXPECT_EQ(r.limiter_active_samples, 0);
}

INSTANTIATE_TEST_SUITE_P(Washouts, WashoutBodyRateRule, ::testing::Values("classical", "adaptive", "optimal", "nonlinear"));

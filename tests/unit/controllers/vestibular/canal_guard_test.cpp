// The canal guard (controllers/vestibular/canal_guard.hpp): the tilt is not felt as rotation, also
// when it reverses or rides on a rotation cue; and the washouts that use it have no false rotation
// cue on any built-in scenario (issue 10's target, docs/design/evaluation.md#false-cues).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "controllers/algorithm/motion_cueing_algorithm.hpp"
#include "controllers/evaluation/evaluation.hpp"
#include "controllers/registry/algorithm_registry.hpp"
#include "controllers/vehicle/scenarios.hpp"
#include "controllers/vestibular/canal_guard.hpp"
#include "server/config/server_config.hpp"
#include "server/eval/eval_inputs.hpp"
#include "tests/unit/support/scenarios.hpp"

using namespace otolith;
using vestibular::CanalTiltGuard;

namespace {
constexpr double kDeg = M_PI / 180.0;

// The canal's response to a unit rate step, by partial fractions of
// T_L·T_A·s / ((T_A s + 1)(T_L s + 1)(T_S s + 1)) = (s/T_S) / ((s + a)(s + l)(s + σ)):
// independent of the state-space realisation and of the ZOH code the guard uses.
double canal_step_response(const vestibular::CanalParameters& p, double t) {
  const double a = 1.0 / p.t_adapt_s, l = 1.0 / p.t_long_s, s = 1.0 / p.t_short_s;
  const double k = 1.0 / p.t_short_s;
  return k * (-a * std::exp(-a * t) / ((l - a) * (s - a)) + -l * std::exp(-l * t) / ((a - l) * (s - l)) +
              -s * std::exp(-s * t) / ((a - s) * (l - s)));
}

// Its response to a unit ramp (u(t) = t): the step response integrated, term by term.
double canal_ramp_response(const vestibular::CanalParameters& p, double t) {
  if (t <= 0.0) return 0.0;
  const double a = 1.0 / p.t_adapt_s, l = 1.0 / p.t_long_s, s = 1.0 / p.t_short_s;
  const double k = 1.0 / p.t_short_s;
  return k * ((std::exp(-a * t) - 1.0) / ((l - a) * (s - a)) + (std::exp(-l * t) - 1.0) / ((a - l) * (s - l)) +
              (std::exp(-s * t) - 1.0) / ((a - s) * (l - s)));
}

vestibular::CanalParameters pitch_canal() {
  return vestibular::reid_nahon_parameters().canal[1];
}
}  // namespace

TEST(CanalTiltGuard, AtRestTheBandIsTheLimitOverThePeakOfTheHeldRateResponse) {
  // GIVEN the pitch canal at rest, a guard at 80 % of its 3.6 °/s threshold
  const auto p = pitch_canal();
  const CanalTiltGuard dut(p, 0.01, 0.8);
  // THEN with nothing else moving, the band is ±0.8·threshold over the largest response at the
  // prediction instants (the step response rises with T_S = 0.1 s and decays with T_L)
  double peak = 0.0;
  for (double tau : CanalTiltGuard::kHorizons) peak = std::max(peak, canal_step_response(p, tau));
  ASSERT_GT(peak, 0.9);  // a band-pass of gain ~1 between 1/T_L and 1/T_S
  const auto band = dut.tilt_rate_interval(0.0);
  EXPECT_NEAR(band.hi, 0.8 * p.threshold_rad_s / peak, 1e-9);
  EXPECT_NEAR(band.lo, -0.8 * p.threshold_rad_s / peak, 1e-9);
  // AND another motion's rate on the axis takes its share: the tilt gets what is left
  const double other = 1.0 * kDeg;
  const auto shared = dut.tilt_rate_interval(other);
  EXPECT_NEAR(shared.hi, 0.8 * p.threshold_rad_s / peak - other, 1e-9);
}

TEST(CanalTiltGuard, TheBandAlwaysContainsZeroSoTheTiltCanAlwaysBeHeld) {
  const auto p = pitch_canal();
  CanalTiltGuard dut(p, 0.01, 0.8);
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> rate(-30.0 * kDeg, 30.0 * kDeg);
  for (int k = 0; k < 20000; ++k) {
    const auto band = dut.tilt_rate_interval(rate(rng));
    ASSERT_LE(band.lo, 0.0) << k;
    ASSERT_GE(band.hi, 0.0) << k;
    dut.advance(rate(rng));
  }
}

// The washouts' guard in body rates (BodyRateTiltGuard): each tilt gets, on every axis it enters,
// what the rest of the motion leaves, in body rates. At rest, at φ = 5°, θ = 10° with the platform
// yawing at ψ̇ = 1.5 °/s (no rotation cue on roll or pitch): the yaw is felt as ω_x = −ψ̇ sin θ =
// −0.2605 °/s, ω_y = ψ̇ sin φ cos θ = 0.1287 °/s, ω_z = ψ̇ cos φ cos θ = 1.4716 °/s (all inside the
// bands at 80 %: 2.4, 2.88 and 2.08 °/s); by superposition on the canal's step response s(τ), peak
// P over the prediction instants, the roll tilt may add r_φ ∈ [−L_x/P_x − ω_x, L_x/P_x − ω_x], the
// pitch tilt (cos φ·r_θ on y, −sin φ·r_θ on z) the intersection of [−L_y/P_y − ω_y, L_y/P_y − ω_y]/cos φ
// and [−L_z/P_z − ω_z, L_z/P_z − ω_z]/(−sin φ).
TEST(BodyRateTiltGuard, EachTiltGetsWhatTheYawLeavesOnEveryAxisItEnters) {
  const auto v = vestibular::reid_nahon_parameters();
  const vestibular::BodyRateTiltGuard dut(v, 0.01, 0.8);
  const double phi = 5.0 * kDeg, theta = 10.0 * kDeg, yaw_rate = 1.5 * kDeg;
  const double wx = -yaw_rate * std::sin(theta), wy = yaw_rate * std::sin(phi) * std::cos(theta),
               wz = yaw_rate * std::cos(phi) * std::cos(theta);
  ASSERT_NEAR(wx / kDeg, -0.26047, 1e-5);
  ASSERT_NEAR(wy / kDeg, 0.12875, 1e-5);
  ASSERT_NEAR(wz / kDeg, 1.47159, 1e-5);
  auto band = [&](std::size_t axis, double other) {  // [lo, hi] of the body rate the tilt may add
    double peak = 0.0;
    for (double tau : CanalTiltGuard::kHorizons) peak = std::max(peak, canal_step_response(v.canal[axis], tau));
    const double l = 0.8 * v.canal[axis].threshold_rad_s;
    return std::pair<double, double>{-l / peak - other, l / peak - other};
  };
  const auto b = dut.tilt_rate_intervals(Vec3(phi, theta, 0.3), Vec3(0.0, 0.0, yaw_rate));
  const auto [xl, xh] = band(0, wx);
  EXPECT_NEAR(b.roll.lo, xl, 1e-9);
  EXPECT_NEAR(b.roll.hi, xh, 1e-9);
  const auto [yl, yh] = band(1, wy);
  const auto [zl, zh] = band(2, wz);
  const double s = -std::sin(phi);  // z: the bounds swap through the negative coefficient
  EXPECT_NEAR(b.pitch.lo, std::max(yl / std::cos(phi), zh / s), 1e-9);
  EXPECT_NEAR(b.pitch.hi, std::min(yh / std::cos(phi), zl / s), 1e-9);
  // AND the Euler-rate guard of before saw none of the yaw on roll: its band was ±L_x/P_x, wider by
  // |ω_x| on the side the yaw already uses
  const CanalTiltGuard euler(v.canal[0], 0.01, 0.8);
  EXPECT_NEAR(euler.tilt_rate_interval(0.0).lo - b.roll.lo, wx, 1e-9);
  // AND the canals advance on the body rates: a pure Euler yaw rate at θ = 10° is felt in roll
  vestibular::BodyRateTiltGuard felt(v, 0.01, 0.8);
  vestibular::SemicircularCanal roll(v.canal[0], 0.01, false);
  for (int k = 0; k < 100; ++k) {
    felt.advance(Vec3(0.0, theta, 0.0), Vec3(0.0, 0.0, 20.0 * kDeg));
    roll.step(-20.0 * kDeg * std::sin(theta));
  }
  EXPECT_NEAR(felt.felt().x(), roll.step(0.0), 1e-12);
  EXPECT_LT(felt.felt().x(), -2.0 * kDeg);
}

// The washouts' rotation channel (issue 24, held-out drives): an Euler rate's band is the
// intersection, over the body axes it enters (R(φ, θ)'s column), of the canal's band for that body
// rate less the other rates' share, divided by the coefficient; on an axis where the car's felt
// rate is perceived the band reaches out to it on its side.
TEST(BodyRateTiltGuard, AnEulerRateGetsTheBandsThatFollowTheCarOnEveryBodyAxisItEnters) {
  const auto v = vestibular::reid_nahon_parameters();
  vestibular::BodyRateTiltGuard dut(v, 0.01, 0.8);
  // GIVEN the car yawing at 20 °/s for 0.5 s: its felt yaw is the canal's step response at 0.5 s
  // (the ZOH of a held rate is exact), beyond the threshold, and predicted with the rate held
  // τ ahead it is the step response at 0.5 s + τ
  const double car_rate = 20.0 * kDeg, threshold = v.canal[2].threshold_rad_s;
  for (int k = 0; k < 50; ++k) dut.observe_car(Vec3(0.0, 0.0, car_rate));
  const double car_felt = car_rate * canal_step_response(v.canal[2], 0.5);
  ASSERT_NEAR(dut.car_felt().z(), car_felt, 1e-12);
  ASSERT_GT(car_felt, threshold);
  const auto bands = dut.car_bands();
  for (std::size_t j = 0; j < CanalTiltGuard::kPredictions; ++j) {
    const double ahead = car_rate * canal_step_response(v.canal[2], 0.5 + CanalTiltGuard::kHorizons[j]);
    ASSERT_GT(ahead, threshold);
    // perceived now and then: from −0.8·threshold to the smaller of the two
    EXPECT_NEAR(bands[2][j].lo, -0.8 * threshold, 1e-15);
    EXPECT_NEAR(bands[2][j].hi, std::min(car_felt, ahead), 1e-12);
    for (std::size_t b = 0; b < 2; ++b) {  // the car does not roll nor pitch
      EXPECT_NEAR(bands[b][j].lo, -0.8 * v.canal[b].threshold_rad_s, 1e-15);
      EXPECT_NEAR(bands[b][j].hi, 0.8 * v.canal[b].threshold_rad_s, 1e-15);
    }
  }
  // WHEN the yaw rate's interval is asked with the cab at φ = 5°, θ = 20° and a roll rate of 1 °/s
  const double phi = 5.0 * kDeg, theta = 20.0 * kDeg, roll_rate = 1.0 * kDeg;
  const auto yaw = dut.euler_rate_interval(2, Vec3(phi, theta, 0.3), Vec3(roll_rate, 0.0, 0.0), bands);
  // THEN it is what each body axis allows — the platform's canals at rest feel g(τ_j)·(other + r) at
  // τ_j, g the step response: r within [lo_j/g(τ_j) − other, hi_j/g(τ_j) − other] at every τ_j —
  // through R(φ, θ)'s yaw column (−sin θ, sin φ cos θ, cos φ cos θ), the intersection over the three
  const double coefficient[3] = {-std::sin(theta), std::sin(phi) * std::cos(theta), std::cos(phi) * std::cos(theta)};
  const double other[3] = {roll_rate, 0.0, 0.0};
  double lo[3], hi[3];
  for (std::size_t b = 0; b < 3; ++b) {
    double body_lo = -1e300, body_hi = 1e300;
    for (std::size_t j = 0; j < CanalTiltGuard::kPredictions; ++j) {
      const double g = canal_step_response(v.canal[b], CanalTiltGuard::kHorizons[j]);
      body_lo = std::max(body_lo, bands[b][j].lo / g - other[b]);
      body_hi = std::min(body_hi, bands[b][j].hi / g - other[b]);
    }
    lo[b] = std::min(body_lo / coefficient[b], body_hi / coefficient[b]);
    hi[b] = std::max(body_lo / coefficient[b], body_hi / coefficient[b]);
  }
  EXPECT_NEAR(yaw.lo, std::max({lo[0], lo[1], lo[2]}), 1e-9);
  EXPECT_NEAR(yaw.hi, std::min({hi[0], hi[1], hi[2]}), 1e-9);
  // AND with the car turning, the yaw the car's side allows is bounded by its leak into roll: a
  // positive yaw at θ = 20° is felt as a negative roll the car does not make
  EXPECT_LT(hi[0], hi[2]);
  EXPECT_NEAR(yaw.hi, hi[0], 1e-9);
  EXPECT_GT(yaw.hi, 0.0);
  EXPECT_LT(yaw.lo, 0.0);
}

// The car's felt rate predicted with its angular acceleration (car_bands): from rest, a rate rising
// at α for the span T and then held is felt at τ as α·(R(τ) − R(τ − T)), R the ramp response.
TEST(CanalTiltGuard, APredictionWithAnAccelerationAddsTheResponseToARampCappedAtItsSpan) {
  const auto p = vestibular::reid_nahon_parameters().canal[2];
  CanalTiltGuard dut(p, 0.01, 0.8);
  const double rate = 5.0 * kDeg, acceleration = 100.0 * kDeg;
  const auto held = dut.predicted(rate);
  dut.set_ramp(0.1);
  const auto ramped = dut.predicted(rate, acceleration);
  for (std::size_t j = 0; j < CanalTiltGuard::kPredictions; ++j) {
    const double tau = CanalTiltGuard::kHorizons[j];
    EXPECT_NEAR(held[j], rate * canal_step_response(p, tau), 1e-12) << tau;
    EXPECT_NEAR(ramped[j],
                rate * canal_step_response(p, tau) +
                    acceleration * (canal_ramp_response(p, tau) - canal_ramp_response(p, tau - 0.1)),
                1e-12)
        << tau;
  }
  // AND without a span the acceleration is not used
  dut.set_ramp(0.0);
  EXPECT_EQ(dut.predicted(rate, acceleration)[3], held[3]);
}

// The MPC's use (rate_interval with a felt band and the stop check): a canal adapted to a long
// rotation at R feels the stop the other way; the interval is the one the analytic step response
// gives, by superposition, for the rate held over τ_j and for the rate held over h and then stopped.
TEST(CanalTiltGuard, TheStopCheckBoundsTheAfterEffectOfALongRotation) {
  const auto p = vestibular::reid_nahon_parameters().canal[2];  // yaw: T_L 10.2 s
  const double dt = 0.01, h = 0.05, big_r = -12.0 * kDeg, seconds = 5.0;
  CanalTiltGuard dut(p, dt, 0.6);
  dut.set_stop_check(h);
  const int ticks = static_cast<int>(std::lround(seconds / dt));
  for (int k = 0; k < ticks; ++k) dut.advance(big_r);
  // GIVEN the car feels −5 °/s (perceived): the band is [−5 °/s, 0.6·threshold]
  const double lo_felt = -5.0 * kDeg, hi_felt = 0.6 * p.threshold_rad_s;
  // THEN the interval is the intersection of each prediction's, from s(t), the unit-step response
  const double t0 = ticks * dt;
  auto s = [&](double t) { return canal_step_response(p, t); };
  double lo = -1e300, hi = 1e300;
  auto clamp_to = [&](double without, double gain) {
    const double l = std::min(lo_felt, without), u = std::max(hi_felt, without);
    const double a = (l - without) / gain, b = (u - without) / gain;
    lo = std::max(lo, std::min(a, b));
    hi = std::min(hi, std::max(a, b));
  };
  for (double tau : CanalTiltGuard::kHorizons) clamp_to(big_r * (s(t0 + tau) - s(tau)), s(tau));
  for (double tau : CanalTiltGuard::kStopHorizons)
    clamp_to(big_r * (s(t0 + h + tau) - s(h + tau)), s(h + tau) - s(tau));
  const auto band = dut.rate_interval(0.0, lo_felt, hi_felt);
  EXPECT_NEAR(band.lo, lo, 1e-6);
  EXPECT_NEAR(band.hi, hi, 1e-6);
  // AND the premise: the stop is what binds; without it the guard would allow a faster rotation
  CanalTiltGuard held_only(p, dt, 0.6);
  for (int k = 0; k < ticks; ++k) held_only.advance(big_r);
  EXPECT_LT(held_only.rate_interval(0.0, lo_felt, hi_felt).lo, band.lo - 1.0 * kDeg);
  EXPECT_LE(band.lo, 0.0);
  EXPECT_GE(band.hi, 0.0);
}

// A tilt that reverses from −R to +R every 3 s at 10 °/s² (a braking car that stops, the tilt
// coming back): R = 2.9 °/s is 80 % of the pitch threshold, yet the canal feels up to ~2R.
TEST(CanalTiltGuard, AReversingTiltClampedToTheBandIsNotFelt) {
  const auto p = pitch_canal();
  const double dt = 0.01, r_max = 2.9 * kDeg, a_max = 10.0 * kDeg;
  auto run = [&](bool guarded) {
    CanalTiltGuard guard(p, dt, 0.8);
    vestibular::SemicircularCanal felt(p, dt, false);  // an independent canal: what the driver feels
    double rate = 0.0, worst = 0.0;
    for (int k = 0; k < 3000; ++k) {
      const double wanted = (k / 300) % 2 == 0 ? -r_max : r_max;
      double desired = wanted;
      if (guarded) {
        const auto band = guard.tilt_rate_interval(0.0);
        desired = std::clamp(desired, band.lo, band.hi);
      }
      rate = std::clamp(desired, rate - a_max * dt, rate + a_max * dt);
      guard.advance(rate);
      worst = std::max(worst, std::abs(felt.step(rate)));
    }
    return worst;
  };
  // GIVEN the premise: unguarded, the reversal is felt beyond the threshold
  ASSERT_GT(run(false), p.threshold_rad_s);
  // THEN guarded, the felt rate stays within the guard's 80 % (5 % for the held-input prediction)
  EXPECT_LE(run(true), 0.8 * 1.05 * p.threshold_rad_s);
}

// Issue 10: zero false rotation cues (the sensitive definition) for the washouts, with their
// default configuration, on every built-in scenario.
class WashoutRotationFalseCues : public ::testing::TestWithParam<std::string> {};

TEST_P(WashoutRotationFalseCues, NoneOnAnyBuiltInScenario) {
  for (const auto& scenario : vehicle::builtin_scenarios()) {
    evaluation::EvaluationSettings s;
    s.engine.vehicle_head_offset_m = Vec3(0.0, -0.37, -0.65);
    auto dut = cueing::make_algorithm(GetParam());
    dut->configure(s.context, ParameterValues::resolve(dut->parameter_specs(), {}));
    const auto r = evaluation::evaluate(vehicle::generate_scenario(scenario.name, 100.0), std::move(dut), s);
    EXPECT_EQ(r.channel_false_cues[3], 0) << scenario.name << " roll";
    EXPECT_EQ(r.channel_false_cues[4], 0) << scenario.name << " pitch";
    EXPECT_EQ(r.channel_false_cues[5], 0) << scenario.name << " yaw";
    EXPECT_EQ(r.violations, 0) << scenario.name;
    EXPECT_EQ(r.limiter_active_samples, 0) << scenario.name;
  }
}

// And with the shipped configuration, whose canal guards allow more (tilt_felt_rate_fraction 0.9
// for adaptive, optimal and nonlinear; classical keeps 0.8, with which alone it has none).
TEST_P(WashoutRotationFalseCues, NoneOnAnyBuiltInScenarioWithTheShippedConfiguration) {
  static const server::ServerConfig config = server::load_config(OTOLITH_SOURCE_DIR "/config/otolith.yaml");
  for (const auto& scenario : vehicle::builtin_scenarios()) {
    const auto r = evaluation::evaluate(vehicle::generate_scenario(scenario.name, 100.0),
                                        server::make_configured_algorithm(config, GetParam()),
                                        server::evaluation_settings(config));
    EXPECT_EQ(r.channel_false_cues[3], 0) << scenario.name << " roll";
    EXPECT_EQ(r.channel_false_cues[4], 0) << scenario.name << " pitch";
    EXPECT_EQ(r.channel_false_cues[5], 0) << scenario.name << " yaw";
    EXPECT_EQ(r.violations, 0) << scenario.name;
    EXPECT_EQ(r.limiter_active_samples, 0) << scenario.name;
  }
}

// Issue 24: on drives the project had not seen (built-in ones driven by another driver: 10 %
// faster, 0.1 s slower to react, steering noise) the washouts' rotation channels made false cues of
// their own before the canal guard bounded them with the bands that follow the car (through the
// CLI's held-out copies: braking-into-turn classical 421 samples, adaptive 86, optimal 17; the
// double lane change classical 14, the slalom 9): a yaw during an 11° pitch tilt felt in roll
// against the car's, the yaw high-pass's return felt against the car's turn. With the car's rate
// held in its prediction (not its angular acceleration) the adaptive washout's yaw still outlasted
// a fast reversal of the car's on braking-into-turn by 40 ms (4 samples).
TEST_P(WashoutRotationFalseCues, NoneOnHeldOutDrivesWithTheShippedConfiguration) {
  static const server::ServerConfig config = server::load_config(OTOLITH_SOURCE_DIR "/config/otolith.yaml");
  const vehicle::DriverVariation driver = otolith::testing::held_out_driver();
  for (const char* name : {"braking-into-turn", "double-lane-change", "slalom"}) {
    const auto r = evaluation::evaluate(vehicle::generate_scenario(name, 100.0, driver),
                                        server::make_configured_algorithm(config, GetParam()),
                                        server::evaluation_settings(config));
    EXPECT_EQ(r.channel_false_cues[3], 0) << name << " roll";
    EXPECT_EQ(r.channel_false_cues[4], 0) << name << " pitch";
    EXPECT_EQ(r.channel_false_cues[5], 0) << name << " yaw";
    EXPECT_EQ(r.violations, 0) << name;
    EXPECT_EQ(r.limiter_active_samples, 0) << name;
  }
}

INSTANTIATE_TEST_SUITE_P(Washouts, WashoutRotationFalseCues,
                         ::testing::Values("classical", "adaptive", "optimal", "nonlinear"));

TEST(WashoutRotationFalseCues, WithoutTheGuardTheClassicalTiltIsFeltAfterAStop) {
  // The guard is what removes them: off (fraction 100), the classical washout's pitch tilt reverses
  // after the step brake's stop and is felt (111 samples before the guard existed).
  evaluation::EvaluationSettings s;
  s.engine.vehicle_head_offset_m = Vec3(0.0, -0.37, -0.65);
  auto dut = cueing::make_algorithm("classical");
  ParameterValue off;
  off.numbers = {100.0};
  dut->configure(s.context, ParameterValues::resolve(dut->parameter_specs(), {{"tilt_felt_rate_fraction", off}}));
  const auto r = evaluation::evaluate(vehicle::generate_scenario("step-brake", 100.0), std::move(dut), s);
  EXPECT_GT(r.channel_false_cues[4], 50);
}

// Issue 10: the MPC too, with the shipped configuration (config/otolith.yaml: its tuned weights and
// the evaluator's head offsets) and with the code's defaults (the thesis' platform weights). Before
// the MPC's own canal guard (rotation_felt_fraction) the shipped MPC had false pitch cues on the
// braking drives (the tilt coming back after the stop, at the tilt-rate limit, felt by a canal
// adapted to the other direction: step-brake 58 samples), false roll cues on the slalom and the
// double lane change (an over-rendered roll cue outlasting the car's: 97 and 58) and false yaw cues
// on steady-corner and mixed-drive (160 and 1476).
namespace {
const server::ServerConfig& shipped() {
  static const server::ServerConfig c = server::load_config(OTOLITH_SOURCE_DIR "/config/otolith.yaml");
  return c;
}
}  // namespace

class MpcRotationFalseCues : public ::testing::TestWithParam<std::string> {};

TEST_P(MpcRotationFalseCues, NoneWithTheShippedConfiguration) {
  const auto& config = shipped();
  const auto r =
      evaluation::evaluate(vehicle::generate_scenario(GetParam(), 100.0),
                           server::make_configured_algorithm(config, "mpc"), server::evaluation_settings(config));
  EXPECT_EQ(r.channel_false_cues[3], 0) << "roll";
  EXPECT_EQ(r.channel_false_cues[4], 0) << "pitch";
  EXPECT_EQ(r.channel_false_cues[5], 0) << "yaw";
  EXPECT_EQ(r.violations, 0);
  EXPECT_EQ(r.limiter_active_samples, 0);
}

TEST_P(MpcRotationFalseCues, NoneWithTheThesisWeights) {
  evaluation::EvaluationSettings s;
  s.engine.vehicle_head_offset_m = Vec3(0.0, -0.37, -0.65);
  auto dut = cueing::make_algorithm("mpc");
  dut->configure(s.context, ParameterValues::resolve(dut->parameter_specs(), {}));
  const auto r = evaluation::evaluate(vehicle::generate_scenario(GetParam(), 100.0), std::move(dut), s);
  EXPECT_EQ(r.channel_false_cues[3], 0) << "roll";
  EXPECT_EQ(r.channel_false_cues[4], 0) << "pitch";
  EXPECT_EQ(r.channel_false_cues[5], 0) << "yaw";
  EXPECT_EQ(r.violations, 0);
  EXPECT_EQ(r.limiter_active_samples, 0);
}

INSTANTIATE_TEST_SUITE_P(BuiltInScenarios, MpcRotationFalseCues,
                         ::testing::ValuesIn(otolith::testing::builtin_scenario_names()),
                         otolith::testing::ParamName());

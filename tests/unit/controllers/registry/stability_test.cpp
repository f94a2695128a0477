// Every algorithm's configure() rejects parameter sets whose discrete filter is unstable at the
// configured loop rate, at the slowest (10 Hz) and fastest (2000 Hz) rates the YAML allows
// (loop.rate_hz), with a ParameterError naming the parameter; accepted sets give a bounded
// closed-loop response to a step input.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <string>

#include "controllers/algorithm/motion_cueing_algorithm.hpp"
#include "controllers/registry/algorithm_registry.hpp"
#include "controllers/supervisor/cueing_engine.hpp"

using namespace otolith;

namespace {
using Overrides = std::map<std::string, ParameterValue>;

cueing::CueingContext at(double rate_hz) {
  cueing::CueingContext c;
  c.sample_time_s = 1.0 / rate_hz;
  return c;
}

std::unique_ptr<cueing::MotionCueingAlgorithm> configure(const std::string& name, double rate_hz,
                                                         const Overrides& o = {}) {
  auto a = cueing::make_algorithm(name);
  a->configure(at(rate_hz), ParameterValues::resolve(a->parameter_specs(), o));
  return a;
}

// The ParameterError configure() throws (its name and message), or "" if it accepts the set.
std::string rejection(const std::string& name, double rate_hz, const Overrides& o, std::string* message = nullptr) {
  try {
    configure(name, rate_hz, o);
  } catch (const ParameterError& e) {
    if (message) *message = e.what();
    return e.name();
  }
  return "";
}

ParameterValue numbers(std::vector<double> v) {
  ParameterValue p;
  p.numbers = std::move(v);
  return p;
}
ParameterValue choice(std::string c) {
  ParameterValue p;
  p.choice = std::move(c);
  return p;
}

// A step of the vehicle's motion: braking with a turn for 4 s, then straight driving for 16 s.
cueing::CueInput step_input(double t) {
  cueing::CueInput in;
  if (t < 4.0) {
    in.specific_force = Vec3(-4.0, 3.0, -kGravity - 1.0);
    in.angular_velocity = Vec3(0.05, -0.05, 0.3);
  }
  return in;
}

// Runs the algorithm alone (its own feedback loop, no limiter) through the step and checks that its
// request stays finite and bounded (within twice the workspace) and is back near neutral at the
// end; then runs it through the engine (limiter, output check, watchdog) and checks nothing faults.
void expect_bounded_step_response(const std::string& name, double rate_hz, const Overrides& o = {}) {
  SCOPED_TRACE(name + " at " + std::to_string(rate_hz) + " Hz");
  cueing::CueingContext c = at(rate_hz);
  auto dut = configure(name, rate_hz, o);
  const double dt = c.sample_time_s;
  const int ticks = static_cast<int>(std::lround(20.0 / dt));
  PlatformState cmd;
  double peak = 0.0;
  for (int k = 0; k < ticks; ++k) {
    ASSERT_EQ(dut->update(step_input(k * dt), dt, cmd), cueing::StepResult::kOk) << k;
    ASSERT_TRUE(cmd.all_finite()) << k;
    for (std::size_t i = 0; i < kDofCount; ++i) {
      const auto e = static_cast<Eigen::Index>(i);
      const auto& l = c.limits.dof[i];
      peak = std::max({peak, std::abs(cmd.pose(e)) / l.position_max, std::abs(cmd.velocity(e)) / l.velocity,
                       std::abs(cmd.acceleration(e)) / l.acceleration});
    }
  }
  EXPECT_LT(peak, 2.0);
  // 16 s after the step: inside the workspace and quiet (no ringing left).
  EXPECT_FALSE(platform::check(cmd, c.limits).has_value());
  for (std::size_t i = 0; i < kDofCount; ++i) {
    const auto e = static_cast<Eigen::Index>(i);
    EXPECT_LT(std::abs(cmd.acceleration(e)), 0.1 * c.limits.dof[i].acceleration) << kDofNames[i];
  }

  cueing::EngineSettings s;
  c.limiter.tracking_frequency_rad_s = std::min(15.0, 0.5 * rate_hz);  // as the YAML bounds it
  cueing::CueingEngine engine(c, s, configure(name, rate_hz, o));
  for (int k = 0; k < ticks; ++k) {
    const VehicleSample v = step_input(k * dt);
    const auto& out = engine.step(&v, true);
    ASSERT_NE(out.mode, cueing::CueingMode::kFault) << k << ": " << engine.fault_reason();
  }
}
}  // namespace

// ---- classical ---------------------------------------------------------------------------------

TEST(Stability, ClassicalDefaultsAreAcceptedAndBoundedAtTheSlowestAndFastestRates) {
  expect_bounded_step_response("classical", 10.0);
  expect_bounded_step_response("classical", 2000.0);
}

TEST(Stability, ClassicalRejectsATiltTrackingGainTooFastForTenHertz) {
  // k·dt = 100 · 0.1 = 10: the trapezoid tracking step is unstable from k·dt = 2.
  std::string message;
  EXPECT_EQ(rejection("classical", 10.0, {{"tilt_tracking_gain_1_s", numbers({100.0})}}, &message),
            "tilt_tracking_gain_1_s");
  EXPECT_NE(message.find("unstable"), std::string::npos) << message;
  EXPECT_EQ(rejection("classical", 10.0, {{"tilt_tracking_gain_1_s", numbers({10.0})}}), "");
  EXPECT_EQ(rejection("classical", 2000.0, {{"tilt_tracking_gain_1_s", numbers({100.0})}}), "");
}

TEST(Stability, ClassicalZohFiltersAreStableAtEitherRateEvenAtTheParameterBounds) {
  // The filters are discretized exactly (ZOH): e^{λ·dt} is inside the unit circle for every stable
  // continuous pole, so no filter parameter inside its bounds is unstable at 10 or 2000 Hz; only the
  // explicit tilt tracking step depends on the rate (above).
  const Overrides corners = {{"translation_hp_frequency_rad_s", numbers({50.0, 50.0, 50.0})},
                             {"translation_hp_damping", numbers({0.1, 0.1, 0.1})},
                             {"rotation_hp_frequency_rad_s", numbers({50.0, 50.0, 50.0})},
                             {"rotation_hp_damping", numbers({0.1, 0.1, 0.1})},
                             {"tilt_lp_frequency_rad_s", numbers({50.0, 50.0})},
                             {"tilt_lp_damping", numbers({0.1, 0.1})}};
  expect_bounded_step_response("classical", 10.0, corners);
  Overrides fast = corners;
  fast["tilt_tracking_gain_1_s"] = numbers({100.0});
  expect_bounded_step_response("classical", 2000.0, fast);
}

// ---- adaptive ----------------------------------------------------------------------------------

TEST(Stability, AdaptiveDefaultsAreAcceptedAndBoundedAtTheSlowestAndFastestRates) {
  expect_bounded_step_response("adaptive", 10.0);
  expect_bounded_step_response("adaptive", 2000.0);
}

TEST(Stability, AdaptiveRejectsTheReportedDampingAtTenHertz) {
  // The report: loop.rate_hz 10 with damping 25 was accepted (d·dt = 2.5) and bang-banged at 5 Hz.
  std::string message;
  EXPECT_EQ(rejection("adaptive", 10.0, {{"translation_damping_1_s", numbers({25.0, 6.0, 6.0})}}, &message),
            "translation_damping_1_s");
  EXPECT_NE(message.find("unstable"), std::string::npos) << message;
  EXPECT_NE(message.find("x:"), std::string::npos) << message;
  // d·dt = 1.8 is stable but a pole sits at −0.8: a 5 Hz ringing, rejected too.
  EXPECT_EQ(rejection("adaptive", 10.0, {{"translation_damping_1_s", numbers({7.0, 18.0, 6.0})}}, &message),
            "translation_damping_1_s");
  EXPECT_NE(message.find("y:"), std::string::npos) << message;
  // The same damping is fine at 100 Hz.
  EXPECT_EQ(rejection("adaptive", 100.0, {{"translation_damping_1_s", numbers({25.0, 6.0, 6.0})}}), "");
}

TEST(Stability, AdaptiveRejectsTooLittleDampingForTheStiffnessAtTwoKilohertz) {
  // det = 1 − d·dt + e·dt²/2 > 1 for d < e·dt/2 = 0.25 1/s: the explicit step adds energy.
  EXPECT_EQ(rejection("adaptive", 2000.0,
                      {{"translation_damping_1_s", numbers({0.1, 6.0, 6.0})},
                       {"translation_stiffness_1_s2", numbers({1000.0, 9.0, 9.0})}}),
            "translation_damping_1_s");
  expect_bounded_step_response("adaptive", 2000.0,
                               {{"translation_damping_1_s", numbers({1.0, 6.0, 6.0})},
                                {"translation_stiffness_1_s2", numbers({1000.0, 9.0, 9.0})}});
}

TEST(Stability, AdaptiveRejectsAnAdaptationRateThatFlipsTheGainEveryTick) {
  // G·dt·f² = 50 · 0.1 · 25 = 125 ≫ 2: the gain would jump between its bounds every tick.
  EXPECT_EQ(rejection("adaptive", 10.0, {{"translation_adaptation_rate", numbers({50.0, 0.5, 0.5})}}),
            "translation_adaptation_rate");
  // A rotation gain's curvature is W_θ·ω² (ω up to 20°/s): with W_θ = 1 the implicit W_p = 1 pull
  // keeps any G stable; with W_θ = 1000 a fast G flips the gain.
  EXPECT_EQ(rejection("adaptive", 10.0, {{"rotation_adaptation_rate", numbers({1000.0, 0.5, 1000.0})}}), "");
  EXPECT_EQ(rejection("adaptive", 10.0,
                      {{"rotation_adaptation_rate", numbers({1000.0, 0.5, 0.5})},
                       {"tilt_rate_error_weight", numbers({1000.0, 1000.0})}}),
            "rotation_adaptation_rate");
  EXPECT_EQ(rejection("adaptive", 10.0, {{"tilt_adaptation_rate", numbers({1000.0, 0.001})}}), "tilt_adaptation_rate");
  EXPECT_EQ(rejection("adaptive", 2000.0, {{"translation_adaptation_rate", numbers({1000.0, 0.5, 0.5})}}),
            "translation_adaptation_rate");
}

// ---- optimal and nonlinear ---------------------------------------------------------------------

TEST(Stability, OptimalDefaultsAreAcceptedAndBoundedAtTheSlowestAndFastestRates) {
  expect_bounded_step_response("optimal", 10.0);
  expect_bounded_step_response("optimal", 2000.0);
}

TEST(Stability, NonlinearDefaultsAreAcceptedAndBoundedAtTheSlowestAndFastestRates) {
  expect_bounded_step_response("nonlinear", 10.0);
  expect_bounded_step_response("nonlinear", 2000.0);
}

// ---- mpc ---------------------------------------------------------------------------------------

TEST(Stability, MpcThesisProfileIsRejectedAtTenHertzWithTheReason) {
  // The thesis profile solves every 0.05 s: faster than a 10 Hz loop can apply it.
  std::string message;
  EXPECT_EQ(rejection("mpc", 10.0, {}, &message), "profile");
  EXPECT_NE(message.find("whole multiple of the loop period 0.1 s"), std::string::npos) << message;
  EXPECT_EQ(rejection("mpc", 10.0, {{"profile", choice("platform-rate")}}), "profile");
  // A custom profile at Ts = 0.2 s works at 10 Hz. (At Ts = 0.1 s, one tick per MPC step, the moves
  // ramp over the whole interval, a first-order hold, and the thesis-weighted loop rings at the
  // Nyquist frequency (pole −0.69): rejected.)
  EXPECT_EQ(rejection("mpc", 10.0, {{"profile", choice("custom")}, {"sample_time_s", numbers({0.1})}}),
            "prediction_horizon");
  expect_bounded_step_response("mpc", 10.0, {{"profile", choice("custom")}, {"sample_time_s", numbers({0.2})}});
}

TEST(Stability, MpcDefaultsAreAcceptedAndBoundedAtTwoKilohertz) {
  expect_bounded_step_response("mpc", 2000.0);
}

// The mode machine: PARKED → ENGAGING → ACTIVE → PARKING → PARKED, FAULT, and no jumps.
#include <gtest/gtest.h>

#include <algorithm>
#include <string>

#include "controllers/classical/classical_washout.hpp"
#include "controllers/supervisor/cueing_engine.hpp"
#include "tests/unit/support/allocation_counter.hpp"

using namespace otolith;
using cueing::CueingMode;

namespace {
std::unique_ptr<cueing::MotionCueingAlgorithm> classical(const cueing::CueingContext& c) {
  auto a = std::make_unique<cueing::ClassicalWashout>();
  a->configure(c, ParameterValues::resolve(cueing::ClassicalWashout::specs(), {}));
  return a;
}

// An algorithm that fails on purpose after n steps (ros2_control-style test double).
class FailingAlgorithm final : public cueing::MotionCueingAlgorithm {
 public:
  explicit FailingAlgorithm(int ok_steps) : ok_steps_(ok_steps) {}
  std::string_view name() const override { return "failing"; }
  const std::vector<ParameterSpec>& parameter_specs() const override { return specs_; }
  void configure(const cueing::CueingContext&, const ParameterValues&) override {}
  void activate(const PlatformState& s, const cueing::CueInput&) override { state_ = s; }
  cueing::StepResult update(const cueing::CueInput&, double, PlatformState& out) override {
    out = state_;
    return --ok_steps_ >= 0 ? cueing::StepResult::kOk : cueing::StepResult::kError;
  }

 private:
  int ok_steps_;
  PlatformState state_;
  std::vector<ParameterSpec> specs_;
};

VehicleSample braking() {
  VehicleSample s;
  s.specific_force = Vec3(-5.0, 0.0, -kGravity);
  return s;
}
}  // namespace

TEST(CueingEngine, StartsParkedAndStaysThereWithoutInput) {
  cueing::CueingContext c;
  cueing::CueingEngine dut(c, {}, classical(c));
  for (int k = 0; k < 100; ++k) {
    const auto& out = dut.step(nullptr, false);
    EXPECT_EQ(out.mode, CueingMode::kParked);
    EXPECT_EQ(out.command.pose.norm(), 0.0);
  }
}

TEST(CueingEngine, EngagesWithAFadeThenParksWhenInputGoesStale) {
  cueing::CueingContext c;
  cueing::EngineSettings s;
  s.engage_time_s = 1.0;
  cueing::CueingEngine dut(c, s, classical(c));
  const VehicleSample in = braking();
  EXPECT_EQ(dut.step(&in, true).mode, CueingMode::kEngaging);
  int k = 1;
  for (; k < 200 && dut.mode() == CueingMode::kEngaging; ++k) dut.step(&in, true);
  EXPECT_EQ(dut.mode(), CueingMode::kActive);
  EXPECT_NEAR(k * 0.01, 1.0, 0.02);  // the fade took engage_time_s
  for (int j = 0; j < 200; ++j) dut.step(&in, true);
  EXPECT_LT(dut.output().command.pose(4), -0.05);  // pitched nose-down for the braking

  // WHEN the input goes stale THEN it parks smoothly and ends exactly at neutral.
  PlatformState previous = dut.output().command;
  EXPECT_EQ(dut.step(&in, false).mode, CueingMode::kParking);
  int parking_ticks = 0;
  while (dut.mode() == CueingMode::kParking && parking_ticks < 6000) {
    const auto& out = dut.step(&in, false);
    ASSERT_LE((out.command.velocity - previous.velocity).cwiseAbs().maxCoeff(), 0.6 * kGravity * 0.01 + 1e-9);
    previous = out.command;
    ++parking_ticks;
  }
  EXPECT_EQ(dut.mode(), CueingMode::kParked);
  EXPECT_EQ(dut.output().command.pose.norm(), 0.0);

  // AND fresh input brings it back through ENGAGING.
  EXPECT_EQ(dut.step(&in, true).mode, CueingMode::kEngaging);
}

TEST(CueingEngine, ReengagesFromMidParkingWithoutAJump) {
  cueing::CueingContext c;
  cueing::CueingEngine dut(c, {}, classical(c));
  const VehicleSample in = braking();
  for (int k = 0; k < 500; ++k) dut.step(&in, true);
  for (int k = 0; k < 50; ++k) dut.step(&in, false);  // half a second of PARKING
  ASSERT_EQ(dut.mode(), CueingMode::kParking);
  PlatformState previous = dut.output().command;
  for (int k = 0; k < 400; ++k) {
    const auto& out = dut.step(&in, true);
    ASSERT_LE((out.command.pose - previous.pose).cwiseAbs().maxCoeff(), 0.01) << k;
    ASSERT_LE((out.command.velocity - previous.velocity).cwiseAbs().maxCoeff(), 0.06) << k;
    previous = out.command;
  }
  EXPECT_EQ(dut.mode(), CueingMode::kActive);
}

TEST(CueingEngine, OperatorParkHoldsUntilEngage) {
  cueing::CueingContext c;
  cueing::CueingEngine dut(c, {}, classical(c));
  const VehicleSample in = braking();
  for (int k = 0; k < 300; ++k) dut.step(&in, true);
  dut.request_park();
  for (int k = 0; k < 5000; ++k) dut.step(&in, true);
  EXPECT_EQ(dut.mode(), CueingMode::kParked);  // fresh input does not re-engage by itself
  dut.request_engage();
  EXPECT_EQ(dut.step(&in, true).mode, CueingMode::kEngaging);
}

TEST(CueingEngine, WaitsForTheOperatorWhenAutoEngageIsOff) {
  cueing::CueingContext c;
  cueing::EngineSettings s;
  s.auto_engage = false;
  cueing::CueingEngine dut(c, s, classical(c));
  const VehicleSample in = braking();
  for (int k = 0; k < 100; ++k) EXPECT_EQ(dut.step(&in, true).mode, CueingMode::kParked);
  dut.request_engage();
  EXPECT_EQ(dut.step(&in, true).mode, CueingMode::kEngaging);
}

TEST(CueingEngine, AFailingAlgorithmFaultsAndTheCommandReturnsToNeutral) {
  cueing::CueingContext c;
  cueing::CueingEngine dut(c, {}, std::make_unique<FailingAlgorithm>(10));
  const VehicleSample in = braking();
  for (int k = 0; k < 11; ++k) dut.step(&in, true);
  EXPECT_EQ(dut.step(&in, true).mode, CueingMode::kFault);
  EXPECT_STRNE(dut.fault_reason(), "");
  for (int k = 0; k < 100; ++k) EXPECT_EQ(dut.step(&in, true).mode, CueingMode::kFault);
}

TEST(CueingEngine, StepDoesNotAllocate) {
  cueing::CueingContext c;
  cueing::CueingEngine dut(c, {}, classical(c));
  const VehicleSample in = braking();
  dut.step(&in, true);
  otolith::testing::AllocationGuard guard;
  for (int k = 0; k < 2000; ++k) dut.step(&in, k < 1000);
  EXPECT_EQ(guard.count(), 0u);
}

TEST(CueingEngine, SwitchingAlgorithmsWhileActiveIsBumplessAndRetiresTheOldOneAfterTheBlend) {
  cueing::CueingContext c;
  cueing::CueingEngine dut(c, {}, classical(c));
  VehicleSample in = braking();
  in.specific_force.y() = 2.0;
  in.angular_velocity.z() = 0.2;
  for (int k = 0; k < 600; ++k) dut.step(&in, true);
  ASSERT_EQ(dut.mode(), CueingMode::kActive);
  // WHEN switching to an algorithm that starts from a very different internal state
  auto other = std::make_unique<cueing::ClassicalWashout>();
  std::map<std::string, ParameterValue> o;
  o["tilt_scale"].numbers = {0.2, 0.2};
  o["translation_scale"].numbers = {0.1, 0.1, 0.1};
  other->configure(c, ParameterValues::resolve(cueing::ClassicalWashout::specs(), o));
  EXPECT_EQ(dut.switch_algorithm(std::move(other), 1.0), nullptr);
  EXPECT_TRUE(dut.blending());
  PlatformState previous = dut.output().command;
  bool retired = false;
  for (int k = 0; k < 300; ++k) {
    const auto& out = dut.step(&in, true);
    // THEN position and velocity never step: |Δv| ≤ a_max·dt, and the command stays in its limits.
    for (int i = 0; i < 6; ++i)
      ASSERT_LE(std::abs(out.command.velocity(i) - previous.velocity(i)),
                c.limits.dof[static_cast<std::size_t>(i)].acceleration * 0.01 + 1e-12);
    ASSERT_FALSE(platform::check(out.command, c.limits).has_value());
    previous = out.command;
    if (dut.take_retired()) retired = true;
  }
  EXPECT_TRUE(retired);
  EXPECT_FALSE(dut.blending());
}

TEST(CueingEngine, ASwitchDuringABlendIsRefusedAndHandedBackSoSwitchStormsCannotPileUp) {
  cueing::CueingContext c;
  cueing::CueingEngine dut(c, {}, classical(c));
  VehicleSample in = braking();
  in.specific_force.y() = 2.0;
  for (int k = 0; k < 600; ++k) dut.step(&in, true);
  ASSERT_EQ(dut.mode(), CueingMode::kActive);
  // GIVEN a switch in progress
  ASSERT_EQ(dut.switch_algorithm(classical(c), 1.0), nullptr);
  const auto* blending_in = &dut.algorithm();
  // WHEN another switch arrives every tick of the blend (a 100 Hz storm)
  int refused = 0;
  for (int k = 0; k < 99; ++k) {
    auto handed_back = dut.switch_algorithm(classical(c), 1.0);
    // THEN each is refused and returned to the caller; the blend goes on with the first one
    if (handed_back) ++refused;
    dut.step(&in, true);
    ASSERT_EQ(&dut.algorithm(), blending_in);
  }
  EXPECT_EQ(refused, 99);
  for (int k = 0; k < 5; ++k) dut.step(&in, true);
  EXPECT_FALSE(dut.blending());
  // AND once the blend is over, the next switch is taken.
  EXPECT_EQ(dut.switch_algorithm(classical(c), 1.0), nullptr);
}

// An algorithm whose update throws (nothing should; the loop's last line of defence is tested here).
class ThrowingAlgorithm final : public cueing::MotionCueingAlgorithm {
 public:
  std::string_view name() const override { return "throwing"; }
  const std::vector<ParameterSpec>& parameter_specs() const override { return specs_; }
  void configure(const cueing::CueingContext&, const ParameterValues&) override {}
  void activate(const PlatformState& s, const cueing::CueInput&) override { state_ = s; }
  cueing::StepResult update(const cueing::CueInput& in, double dt, PlatformState& out) override {
    if (++steps_ > 300) throw std::runtime_error("boom");
    // Until then: a steady sway drift.
    state_.velocity(1) = 0.05 * in.specific_force.y() / 2.0;
    state_.pose(1) += state_.velocity(1) * dt;
    out = state_;
    return cueing::StepResult::kOk;
  }

 private:
  int steps_ = 0;
  PlatformState state_;
  std::vector<ParameterSpec> specs_;
};

TEST(CueingEngine, AStepThatThrowsIsCaughtByTheLoopAndTheFailSafeParksWithoutAJump) {
  cueing::CueingContext c;
  cueing::CueingEngine dut(c, {}, std::make_unique<ThrowingAlgorithm>());
  VehicleSample in = braking();
  in.specific_force.y() = 2.0;
  // GIVEN the platform off neutral, driven by an algorithm that starts throwing
  int caught = 0;
  PlatformState previous = dut.output().command;
  for (int k = 0; k < 3000; ++k) {
    const cueing::EngineOutput* out = nullptr;
    try {
      out = &dut.step(&in, true);
    } catch (...) {  // WHEN the loop catches it as the server's loop does
      ++caught;
      out = &dut.fail_safe("the control step threw an exception");
    }
    // THEN the command never jumps and stays inside its limits,
    for (int i = 0; i < 6; ++i)
      ASSERT_LE(std::abs(out->command.velocity(i) - previous.velocity(i)),
                c.limits.dof[static_cast<std::size_t>(i)].acceleration * c.sample_time_s + 1e-12);
    ASSERT_FALSE(platform::check(out->command, c.limits).has_value());
    previous = out->command;
  }
  // AND the engine faulted once (no algorithm is called in FAULT) and is back at neutral.
  EXPECT_EQ(caught, 1);
  EXPECT_EQ(dut.mode(), CueingMode::kFault);
  EXPECT_TRUE(platform::is_neutral(dut.output().command));
}

namespace {
// A test double that oscillates at full authority: per tick it integrates (exactly, as the limiter
// does) a square-wave acceleration of `fraction`·a_max on `dof`, reversing every `half_period`
// ticks, so its request is consistent and the limiter passes it on.
class OscillatingAlgorithm final : public cueing::MotionCueingAlgorithm {
 public:
  OscillatingAlgorithm(Dof dof, double acceleration, int half_period)
      : dof_(static_cast<Eigen::Index>(dof)), acceleration_(acceleration), half_period_(half_period) {}
  std::string_view name() const override { return "oscillating"; }
  const std::vector<ParameterSpec>& parameter_specs() const override { return specs_; }
  void configure(const cueing::CueingContext&, const ParameterValues&) override {}
  void activate(const PlatformState& s, const cueing::CueInput&) override {
    state_ = s;
    tick_ = half_period_ / 2;  // start mid-swing so the motion stays centred
  }
  cueing::StepResult update(const cueing::CueInput&, double dt, PlatformState& out) override {
    const double a = (tick_++ / half_period_) % 2 == 0 ? acceleration_ : -acceleration_;
    state_.pose(dof_) += state_.velocity(dof_) * dt + 0.5 * a * dt * dt;
    state_.velocity(dof_) += a * dt;
    state_.acceleration(dof_) = a;
    out = state_;
    return cueing::StepResult::kOk;
  }

 private:
  Eigen::Index dof_;
  double acceleration_;
  int half_period_, tick_ = 0;
  PlatformState state_;
  std::vector<ParameterSpec> specs_;
};

// The adaptive washout's translational step exactly as it ran before configure() checked d·dt < 2:
// ẍ = p f − d ẋ − e x by the constant-acceleration step, d = 25 1/s, e = 12 1/s² at 10 Hz. Its
// own state never sees the limiter, so the request grows without bound (until it overflows after
// minutes), and the limiter turns it into a ±a_max bang-bang at 5 Hz.
class UnstableAdaptiveSurge final : public cueing::MotionCueingAlgorithm {
 public:
  std::string_view name() const override { return "unstable-adaptive"; }
  const std::vector<ParameterSpec>& parameter_specs() const override { return specs_; }
  void configure(const cueing::CueingContext&, const ParameterValues&) override {}
  void activate(const PlatformState& s, const cueing::CueInput&) override {
    x_ = s.pose(0);
    v_ = s.velocity(0);
  }
  cueing::StepResult update(const cueing::CueInput& in, double dt, PlatformState& out) override {
    const double f = std::clamp(0.6 * in.specific_force.x(), -5.0, 5.0);
    const double a = 0.25 * f - 25.0 * v_ - 12.0 * x_;
    x_ += v_ * dt + 0.5 * a * dt * dt;
    v_ += a * dt;
    out = PlatformState{};
    out.pose(0) = x_;
    out.velocity(0) = v_;
    out.acceleration(0) = a;
    return out.all_finite() ? cueing::StepResult::kOk : cueing::StepResult::kError;
  }

 private:
  double x_ = 0.0, v_ = 0.0;
  std::vector<ParameterSpec> specs_;
};

// Steps until FAULT (or `ticks`); returns the ticks taken.
int run_until_fault(cueing::CueingEngine& dut, const VehicleSample& in, int ticks) {
  int k = 0;
  for (; k < ticks && dut.mode() != CueingMode::kFault; ++k) dut.step(&in, true);
  return k;
}
}  // namespace

TEST(OscillationWatchdog, FaultsOnAFullAuthorityAccelerationBangBangAndParks) {
  cueing::CueingContext c;
  cueing::EngineSettings s;
  s.engage_time_s = 0.0;
  const double a = 0.95 * c.limits[Dof::kSway].acceleration;
  cueing::CueingEngine dut(c, s, std::make_unique<OscillatingAlgorithm>(Dof::kSway, a, 10));  // 5 Hz
  const VehicleSample in = braking();
  const int ticks = run_until_fault(dut, in, 1000);
  ASSERT_EQ(dut.mode(), CueingMode::kFault);
  EXPECT_LE(ticks, 100);  // six reversals of a 5 Hz square wave: well inside a second
  EXPECT_NE(std::string(dut.fault_reason()).find("acceleration reversals on y"), std::string::npos)
      << dut.fault_reason();
  // AND it parks from there: back to neutral, staying in FAULT until an operator engages.
  for (int k = 0; k < 6000 && !platform::is_neutral(dut.output().command); ++k) {
    EXPECT_EQ(dut.step(&in, true).mode, CueingMode::kFault);
    ASSERT_FALSE(platform::check(dut.output().command, c.limits).has_value());
  }
  EXPECT_TRUE(platform::is_neutral(dut.output().command));
}

TEST(OscillationWatchdog, FaultsOnAFullSpeedVelocityOscillation) {
  // A 1.7 Hz surge oscillation at ~0.9 v_max: accelerations under 0.8 a_max, velocity high.
  cueing::CueingContext c;
  cueing::EngineSettings s;
  s.engage_time_s = 0.0;
  const double v_max = c.limits[Dof::kSurge].velocity;
  const double a = 2.0 * 0.9 * v_max / 0.3;  // a square wave of 0.3 s halves reaches ±0.9 v_max
  ASSERT_LT(a, 0.8 * c.limits[Dof::kSurge].acceleration);
  cueing::CueingEngine dut(c, s, std::make_unique<OscillatingAlgorithm>(Dof::kSurge, a, 30));
  const VehicleSample in = braking();
  run_until_fault(dut, in, 2000);
  ASSERT_EQ(dut.mode(), CueingMode::kFault);
  EXPECT_NE(std::string(dut.fault_reason()).find("velocity reversals on x"), std::string::npos) << dut.fault_reason();
}

TEST(OscillationWatchdog, CatchesTheUnstableAdaptiveStepAtTenHertzInSeconds) {
  cueing::CueingContext c;
  c.sample_time_s = 0.1;
  cueing::EngineSettings s;
  c.limiter.tracking_frequency_rad_s = 5.0;  // the bound the YAML applies at 10 Hz
  cueing::CueingEngine dut(c, s, std::make_unique<UnstableAdaptiveSurge>());
  const VehicleSample in = braking();
  const int ticks = run_until_fault(dut, in, 1400);  // the report: 140 s before anything faulted
  ASSERT_EQ(dut.mode(), CueingMode::kFault);
  EXPECT_LE(ticks * c.sample_time_s, 5.0);
  EXPECT_NE(std::string(dut.fault_reason()).find("oscillation watchdog"), std::string::npos) << dut.fault_reason();
}

TEST(OscillationWatchdog, ASlowFullAuthorityManoeuvreIsNotAnOscillation) {
  // One second at +0.95 a_max and one at −0.95 a_max, repeated: 1 reversal a second (< 6 in 2 s).
  cueing::CueingContext c;
  c.limits[Dof::kSway].velocity = 10.0;  // let the double run without the limiter
  c.limits[Dof::kSway].position_min = -10.0;
  c.limits[Dof::kSway].position_max = 10.0;
  cueing::EngineSettings s;
  s.engage_time_s = 0.0;
  const double a = 0.95 * c.limits[Dof::kSway].acceleration;
  cueing::CueingEngine dut(c, s, std::make_unique<OscillatingAlgorithm>(Dof::kSway, a, 100));
  const VehicleSample in = braking();
  EXPECT_EQ(run_until_fault(dut, in, 3000), 3000) << dut.fault_reason();
}

TEST(OscillationWatchdog, TrippingDoesNotAllocate) {
  cueing::CueingContext c;
  cueing::EngineSettings s;
  s.engage_time_s = 0.0;
  cueing::CueingEngine dut(
      c, s, std::make_unique<OscillatingAlgorithm>(Dof::kHeave, 0.95 * c.limits[Dof::kHeave].acceleration, 10));
  const VehicleSample in = braking();
  dut.step(&in, true);
  otolith::testing::AllocationGuard guard;
  for (int k = 0; k < 500; ++k) dut.step(&in, true);
  EXPECT_EQ(guard.count(), 0u);
  EXPECT_EQ(dut.mode(), CueingMode::kFault);
}

namespace {
// Holds still and keeps the preview it was last shown (at the head, faded as the engine hands it).
class PreviewRecorder final : public cueing::MotionCueingAlgorithm {
 public:
  std::string_view name() const override { return "preview-recorder"; }
  const std::vector<ParameterSpec>& parameter_specs() const override { return specs_; }
  void configure(const cueing::CueingContext&, const ParameterValues&) override {}
  void activate(const PlatformState& s, const cueing::CueInput&) override { state_ = s; }
  void observe_future(const prediction::FutureView& future) override {
    seen = future.preview != nullptr;
    if (seen) preview = *future.preview;
  }
  cueing::StepResult update(const cueing::CueInput&, double, PlatformState& out) override {
    out = state_;
    return cueing::StepResult::kOk;
  }
  bool seen = false;
  prediction::VehiclePreview preview;

 private:
  PlatformState state_;
  std::vector<ParameterSpec> specs_;
};
}  // namespace

TEST(CueingEngine, WhileEngagingEachPreviewSampleIsFadedAsTheInputWillBeAtItsTime) {
  // GIVEN a 2 s engage fade and a car braking at 4 m/s² now and in its preview 0.5, 1 and 3 s ahead
  // (head offset 0: the head transfer changes nothing)
  cueing::CueingContext c;
  cueing::EngineSettings s;
  s.engage_time_s = 2.0;
  auto recorder = std::make_unique<PreviewRecorder>();
  PreviewRecorder* seen = recorder.get();
  cueing::CueingEngine dut(c, s, std::move(recorder));
  VehicleSample now;
  now.specific_force = Vec3(-4.0, 0.0, -kGravity);
  prediction::VehiclePreview preview;
  preview.count = 3;
  const double ahead[3] = {0.5, 1.0, 3.0};
  for (std::size_t i = 0; i < 3; ++i) {
    preview.samples[i].dt_s = ahead[i];
    preview.samples[i].specific_force = now.specific_force;
  }
  prediction::FutureView future;
  future.preview = &preview;
  // WHEN the engine engages and has run 0.5 s of its fade (tick 1 at fade 0.005, tick 50 at 0.25)
  for (int k = 0; k < 50; ++k) {
    future.state_sequence = static_cast<std::uint64_t>(k + 1);
    dut.step(&now, true, &future);
  }
  ASSERT_EQ(dut.output().mode, CueingMode::kEngaging);
  ASSERT_TRUE(seen->seen);
  // THEN a sample τ ahead carries the smoothstep weight of the fade at its own time, (0.5 s + τ)/2 s
  // (by hand: w(x) = x²(3 − 2x); w(0.5) = 0.5, w(0.75) = 0.84375, w(1) = 1), as the input will
  // when it gets there; not the present's w(0.25) = 0.15625 for all of them
  const double expected[3] = {0.5, 0.84375, 1.0};
  for (std::size_t i = 0; i < 3; ++i)
    EXPECT_NEAR(seen->preview.samples[i].specific_force.x(), -4.0 * expected[i], 1e-9) << "τ = " << ahead[i];
  EXPECT_NEAR(dut.output().algorithm_input.specific_force.x(), -4.0 * 0.15625, 1e-9);
}

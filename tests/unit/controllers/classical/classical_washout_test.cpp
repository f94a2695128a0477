// The classical washout on a step and on every built-in scenario (docs/design/classical.md).
#include <gtest/gtest.h>

#include <cmath>

#include "controllers/classical/classical_washout.hpp"
#include "controllers/supervisor/cueing_engine.hpp"
#include "controllers/vehicle/scenarios.hpp"
#include "tests/unit/support/allocation_counter.hpp"
#include "tests/unit/support/scenarios.hpp"
#include "tests/unit/support/washout.hpp"

using namespace otolith;
using cueing::ClassicalWashout;
using cueing::CueInput;
using otolith::testing::surge_force;

namespace {
constexpr double kDeg = M_PI / 180.0;

std::unique_ptr<ClassicalWashout> configured(const cueing::CueingContext& context,
                                             const std::map<std::string, ParameterValue>& o = {}) {
  return otolith::testing::configured<ClassicalWashout>(context, o);
}
}  // namespace

TEST(ClassicalWashout, SustainedForwardForceIsTiltedInBelowTheThresholdAndWashedOut) {
  // GIVEN a sustained 3 m/s² forward specific force (accelerating at ~0.3 g)
  cueing::CueingContext context;
  auto dut = configured(context);
  dut->activate(PlatformState{}, surge_force(0.0));
  PlatformState cmd;
  double peak_pitch_rate = 0.0, peak_x = 0.0;
  const auto& limits = context.limits;
  for (int k = 0; k < 3000; ++k) {  // 30 s
    ASSERT_EQ(dut->update(surge_force(3.0), 0.01, cmd), cueing::StepResult::kOk);
    peak_pitch_rate = std::max(peak_pitch_rate, std::abs(cmd.velocity(4) - 0.0));
    peak_x = std::max(peak_x, std::abs(cmd.pose(0)));
    ASSERT_FALSE(platform::check(cmd, limits).has_value()) << "k = " << k;
  }
  // THEN the cockpit pitches nose-up to asin(k_tilt·f/g) …
  const double expected_tilt = std::asin(0.6 * 3.0 / kGravity);  // tilt_scale 0.6
  EXPECT_NEAR(cmd.pose(4), expected_tilt, 0.2 * kDeg);
  // … never faster than the 3.6°/s pitch threshold (the rotational channel sees no rotation here) …
  EXPECT_LE(peak_pitch_rate, 3.6 * kDeg * (1 + 1e-9));
  // … the onset was given by surge, which has returned to neutral.
  EXPECT_GT(peak_x, 0.01);
  EXPECT_LT(std::abs(cmd.pose(0)), 1e-3);
  EXPECT_LT(std::abs(cmd.velocity(0)), 1e-3);
}

TEST(ClassicalWashout, BrakingPitchesNoseDown) {
  cueing::CueingContext context;
  auto dut = configured(context);
  PlatformState cmd;
  for (int k = 0; k < 300; ++k) dut->update(surge_force(-6.0), 0.01, cmd);
  EXPECT_LT(cmd.pose(4), -5 * kDeg);
}

TEST(ClassicalWashout, ReturnsToNeutralAfterTheCueEnds) {
  cueing::CueingContext context;
  auto dut = configured(context);
  PlatformState cmd;
  CueInput turn;
  turn.specific_force = Vec3(0.0, 4.0, -kGravity);
  turn.angular_velocity = Vec3(0.0, 0.0, 0.3);
  for (int k = 0; k < 500; ++k) dut->update(turn, 0.01, cmd);
  EXPECT_GT(std::abs(cmd.pose(3)), 5 * kDeg);  // rolled for the lateral force
  for (int k = 0; k < 6000; ++k) dut->update(CueInput{}, 0.01, cmd);
  EXPECT_LT(cmd.pose.cwiseAbs().maxCoeff(), 1e-3);
  EXPECT_LT(cmd.velocity.cwiseAbs().maxCoeff(), 1e-3);
}

TEST(ClassicalWashout, ActivatesFromTheCurrentStateWithoutAJump) {
  cueing::CueingContext context;
  auto dut = configured(context);
  PlatformState current;
  current.pose << 0.05, -0.02, 0.01, 0.05, -0.08, 0.1;
  current.velocity << 0.02, 0.01, 0.0, 0.01, -0.02, 0.03;
  dut->activate(current, CueInput{});
  PlatformState cmd;
  dut->update(CueInput{}, 0.01, cmd);
  for (int i = 0; i < 6; ++i) {
    const double predicted = current.pose(i) + current.velocity(i) * 0.01;
    EXPECT_NEAR(cmd.pose(i), predicted, 2e-4) << "dof " << i;
    EXPECT_NEAR(cmd.velocity(i), current.velocity(i), 0.06) << "dof " << i;  // ≤ a few m/s²·dt
  }
}

TEST(ClassicalWashout, UpdateDoesNotAllocate) {
  cueing::CueingContext context;
  auto dut = configured(context);
  PlatformState cmd;
  CueInput in = surge_force(2.0);
  in.angular_velocity = Vec3(0.1, 0.05, 0.2);
  otolith::testing::AllocationGuard guard;
  for (int k = 0; k < 1000; ++k) dut->update(in, 0.01, cmd);
  EXPECT_EQ(guard.count(), 0u);
}

TEST(ClassicalWashout, RejectsAWrongStepOrAnUnconfiguredCall) {
  ClassicalWashout unconfigured;
  PlatformState cmd;
  EXPECT_EQ(unconfigured.update(CueInput{}, 0.01, cmd), cueing::StepResult::kError);
  cueing::CueingContext context;
  auto dut = configured(context);
  EXPECT_EQ(dut->update(CueInput{}, 0.02, cmd), cueing::StepResult::kError);
}

// Every built-in scenario through the same engine the server runs: the defaults keep the platform
// inside the workspace with the safety limiter never acting.
class ClassicalOnScenario : public ::testing::TestWithParam<std::string> {};

TEST_P(ClassicalOnScenario, StaysInsideTheWorkspaceWithoutTheSafetyLimiter) {
  cueing::CueingContext context;
  cueing::EngineSettings settings;
  settings.vehicle_head_offset_m = Vec3(0.0, -0.37, -0.65);
  cueing::CueingEngine engine(context, settings, configured(context));
  const auto motion = vehicle::generate_scenario(GetParam(), 100.0);
  platform::Usage peak;
  int limiter_ticks = 0;
  for (const auto& sample : motion) {
    const auto& out = engine.step(&sample, true);
    ASSERT_NE(out.mode, cueing::CueingMode::kFault);
    ASSERT_FALSE(platform::check(out.command, context.limits).has_value());
    limiter_ticks += out.limiter_active ? 1 : 0;
    const auto u = platform::usage(out.command, context.limits);
    for (std::size_t i = 0; i < 6; ++i) {
      peak.position[i] = std::max(peak.position[i], u.position[i]);
      peak.velocity[i] = std::max(peak.velocity[i], u.velocity[i]);
      peak.acceleration[i] = std::max(peak.acceleration[i], u.acceleration[i]);
    }
  }
  EXPECT_EQ(limiter_ticks, 0);
  std::string report;
  for (std::size_t i = 0; i < 6; ++i) {
    char line[128];
    std::snprintf(line, sizeof line, "%s p%.2f v%.2f a%.2f  ", kDofNames[i], peak.position[i], peak.velocity[i],
                  peak.acceleration[i]);
    report += line;
    EXPECT_LT(peak.position[i], 0.95) << kDofNames[i];
    EXPECT_LT(peak.velocity[i], 0.95) << kDofNames[i];
    EXPECT_LT(peak.acceleration[i], 0.95) << kDofNames[i];
  }
  RecordProperty("usage", report);
  std::printf("[ usage    ] %s: %s\n", GetParam().c_str(), report.c_str());
}

INSTANTIATE_TEST_SUITE_P(AllScenarios, ClassicalOnScenario,
                         ::testing::ValuesIn(otolith::testing::builtin_scenario_names()),
                         otolith::testing::ParamName());

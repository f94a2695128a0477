// The optimal washout (algorithms.md §5.3): a stable LQ filter that tilts a sustained force in
// below the canal threshold, and keeps every scenario inside the workspace.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "allocation_counter.hpp"
#include "controllers/evaluation/evaluation.hpp"
#include "controllers/optimal/optimal_washout.hpp"
#include "controllers/vehicle/scenarios.hpp"

using namespace otolith;
using cueing::CueInput;
using cueing::OptimalWashout;

namespace {
constexpr double kDeg = M_PI / 180.0;

std::unique_ptr<OptimalWashout> configured(const cueing::CueingContext& context,
                                           const std::map<std::string, ParameterValue>& o = {}) {
  auto dut = std::make_unique<OptimalWashout>();
  dut->configure(context, ParameterValues::resolve(OptimalWashout::specs(), o));
  return dut;
}

CueInput surge_force(double f_x) {
  CueInput in;
  in.specific_force = Vec3(f_x, 0.0, -kGravity);
  return in;
}

std::vector<std::string> scenario_names() {
  std::vector<std::string> names;
  for (const auto& s : vehicle::builtin_scenarios()) names.push_back(s.name);
  return names;
}
}  // namespace

TEST(OptimalWashout, ClosedLoopIsStableAndRiccatiResidualsAreSmall) {
  cueing::CueingContext context;
  auto dut = configured(context);
  for (std::size_t c = 0; c < 4; ++c) {
    EXPECT_LT(dut->closed_loop_eigenvalues()[c].cwiseAbs().maxCoeff(), 1.0) << "channel " << c;
    EXPECT_LT(dut->riccati_residuals()[c], 1e-9) << "channel " << c;
  }
}

TEST(OptimalWashout, SustainedForwardForceIsTiltedInBelowTheThresholdAndWashedOut) {
  cueing::CueingContext context;
  auto dut = configured(context);
  PlatformState cmd;
  double peak_rate = 0.0, peak_x = 0.0;
  for (int k = 0; k < 4000; ++k) {
    ASSERT_EQ(dut->update(surge_force(3.0), 0.01, cmd), cueing::StepResult::kOk);
    peak_rate = std::max(peak_rate, std::abs(cmd.velocity(4)));
    peak_x = std::max(peak_x, std::abs(cmd.pose(0)));
    ASSERT_FALSE(platform::check(cmd, context.limits).has_value()) << "k = " << k;
  }
  // THEN the cockpit pitches nose-up (the LQ trades the felt error against the tilt: about half
  // of asin(0.6·3/g) with the defaults), never faster than 2.9°/s, …
  EXPECT_GT(cmd.pose(4), 0.4 * std::asin(0.6 * 3.0 / kGravity));
  EXPECT_LE(cmd.pose(4), 13.0 * kDeg + 1e-9);
  EXPECT_LE(peak_rate, 2.9 * kDeg * (1 + 1e-9));
  // … and the surge onset cue has been washed out.
  EXPECT_GT(peak_x, 1e-3);
  EXPECT_LT(std::abs(cmd.pose(0)), 0.2 * peak_x);
  EXPECT_LT(std::abs(cmd.velocity(0)), 1e-3);
}

TEST(OptimalWashout, ReturnsToNeutralAfterTheCueEnds) {
  cueing::CueingContext context;
  auto dut = configured(context);
  PlatformState cmd;
  CueInput turn;
  turn.specific_force = Vec3(1.0, 4.0, -kGravity);
  turn.angular_velocity = Vec3(0.02, 0.0, 0.3);
  for (int k = 0; k < 500; ++k) dut->update(turn, 0.01, cmd);
  EXPECT_GT(std::abs(cmd.pose(3)), 3 * kDeg);
  for (int k = 0; k < 9000; ++k) dut->update(CueInput{}, 0.01, cmd);
  EXPECT_LT(cmd.pose.cwiseAbs().maxCoeff(), 2e-3);
  EXPECT_LT(cmd.velocity.cwiseAbs().maxCoeff(), 1e-3);
}

TEST(OptimalWashout, ActivatesFromTheCurrentStateWithoutAJump) {
  cueing::CueingContext context;
  auto dut = configured(context);
  PlatformState current;
  current.pose << 0.05, -0.02, 0.01, 0.05, -0.08, 0.1;
  current.velocity << 0.02, 0.01, 0.0, 0.01, -0.02, 0.03;
  dut->activate(current, CueInput{});
  PlatformState cmd;
  dut->update(CueInput{}, 0.01, cmd);
  for (int i = 0; i < 6; ++i) {
    EXPECT_NEAR(cmd.pose(i), current.pose(i) + current.velocity(i) * 0.01, 5e-4) << "dof " << i;
    EXPECT_NEAR(cmd.velocity(i), current.velocity(i), 0.06) << "dof " << i;
  }
}

TEST(OptimalWashout, UpdateDoesNotAllocate) {
  cueing::CueingContext context;
  auto dut = configured(context);
  PlatformState cmd;
  CueInput in = surge_force(2.0);
  in.angular_velocity = Vec3(0.1, 0.05, 0.2);
  otolith::testing::AllocationGuard guard;
  for (int k = 0; k < 1000; ++k) dut->update(in, 0.01, cmd);
  EXPECT_EQ(guard.count(), 0u);
}

TEST(OptimalWashout, UndetectablePlatformWeightsFailConfigureWithAClearError) {
  // No weight on ∫x, x, ẋ: the platform's position is invisible to the cost (not detectable).
  ParameterValue zero;
  zero.numbers = {0.0, 0.0, 0.0};
  cueing::CueingContext context;
  OptimalWashout dut;
  try {
    dut.configure(context, ParameterValues::resolve(OptimalWashout::specs(),
                                                    {{"displacement_integral_weight", zero},
                                                     {"displacement_weight", zero},
                                                     {"velocity_weight", zero}}));
    FAIL() << "configure accepted an undetectable design";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("Riccati"), std::string::npos) << e.what();
  }
  PlatformState cmd;
  EXPECT_EQ(dut.update(CueInput{}, 0.01, cmd), cueing::StepResult::kError);
}

TEST(OptimalWashout, RandomInputsGiveFiniteCommandsInsideTheLimits) {
  cueing::CueingContext context;
  auto dut = configured(context);
  std::mt19937 rng(3);
  std::normal_distribution<double> n;
  PlatformState cmd;
  CueInput in;
  Vec3 f = Vec3::Zero(), w = Vec3::Zero();
  for (int k = 0; k < 20000; ++k) {  // low-passed random driving, up to ~0.6 g
    f = 0.995 * f + 0.1 * Vec3(n(rng), n(rng), 0.5 * n(rng));
    w = 0.99 * w + 0.005 * Vec3(n(rng), n(rng), 2 * n(rng));
    in.specific_force = f.cwiseMax(-6.0).cwiseMin(6.0) + Vec3(0, 0, -kGravity);
    in.angular_velocity = w;
    ASSERT_EQ(dut->update(in, 0.01, cmd), cueing::StepResult::kOk);
    ASSERT_TRUE(cmd.all_finite());
    ASSERT_FALSE(platform::check(cmd, context.limits).has_value()) << "k = " << k;
  }
}

class OptimalOnScenario : public ::testing::TestWithParam<std::string> {};

TEST_P(OptimalOnScenario, StaysInsideTheWorkspaceWithoutTheSafetyLimiter) {
  evaluation::EvaluationSettings settings;
  settings.engine.vehicle_head_offset_m = Vec3(0.0, -0.37, -0.65);
  const auto r = evaluation::evaluate(vehicle::generate_scenario(GetParam(), 100.0),
                                      configured(settings.context), settings);
  EXPECT_EQ(r.violations, 0);
  EXPECT_EQ(r.limiter_active_samples, 0);
  for (const auto& s : r.samples) ASSERT_TRUE(s.command.all_finite());
  for (std::size_t i = 0; i < 6; ++i) {
    EXPECT_LT(r.workspace.position[i], 0.9) << kDofNames[i];
    EXPECT_LT(r.workspace.velocity[i], 0.9) << kDofNames[i];
    EXPECT_LT(r.workspace.acceleration[i], 0.9) << kDofNames[i];
  }
}

INSTANTIATE_TEST_SUITE_P(AllScenarios, OptimalOnScenario, ::testing::ValuesIn(scenario_names()),
                         [](const auto& test_param) {
                           std::string n = test_param.param;
                           for (auto& c : n) if (c == '-') c = '_';
                           return n;
                         });

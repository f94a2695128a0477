// The coordinated adaptive washout (algorithms.md §5.2): gains adapt toward a lower cost and stay
// in bounds, the tilt stays below the canal threshold, every scenario stays inside the workspace.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "allocation_counter.hpp"
#include "controllers/evaluation/evaluation.hpp"
#include "controllers/adaptive/adaptive_washout.hpp"
#include "controllers/vehicle/scenarios.hpp"

using namespace otolith;
using cueing::CueInput;
using cueing::AdaptiveWashout;

namespace {
constexpr double kDeg = M_PI / 180.0;

std::unique_ptr<AdaptiveWashout> configured(const cueing::CueingContext& context,
                                           const std::map<std::string, ParameterValue>& o = {}) {
  auto dut = std::make_unique<AdaptiveWashout>();
  dut->configure(context, ParameterValues::resolve(AdaptiveWashout::specs(), o));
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

TEST(AdaptiveWashout, GainsMoveToReduceTheCostOnASustainedForceAndStayInBounds) {
  // GIVEN a sustained 3 m/s² forward force, once with adaptation and once with the gains frozen
  cueing::CueingContext context;
  ParameterValue frozen3, frozen2;
  frozen3.numbers = {0.0, 0.0, 0.0};
  frozen2.numbers = {0.0, 0.0};
  auto dut = configured(context);
  auto fixed = configured(context, {{"translation_adaptation_rate", frozen3},
                                    {"rotation_adaptation_rate", frozen3},
                                    {"tilt_adaptation_rate", frozen2}});
  PlatformState cmd, cmd_fixed;
  double cost = 0.0, cost_fixed = 0.0, peak_rate = 0.0;
  for (int k = 0; k < 2000; ++k) {
    ASSERT_EQ(dut->update(surge_force(3.0), 0.01, cmd), cueing::StepResult::kOk);
    fixed->update(surge_force(3.0), 0.01, cmd_fixed);
    cost += dut->cost();
    cost_fixed += fixed->cost();
    peak_rate = std::max(peak_rate, std::abs(cmd.velocity(4)));
    const auto& g = dut->gains();
    for (int i = 0; i < 3; ++i) {
      ASSERT_GE(g.translation(i), dut->gain_min().translation(i));
      ASSERT_LE(g.translation(i), dut->gain_max().translation(i));
      ASSERT_GE(g.rotation(i), dut->gain_min().rotation(i));
      ASSERT_LE(g.rotation(i), dut->gain_max().rotation(i));
    }
    for (int i = 0; i < 2; ++i) {
      ASSERT_GE(g.tilt(i), dut->gain_min().tilt(i));
      ASSERT_LE(g.tilt(i), dut->gain_max().tilt(i));
    }
  }
  // THEN the surge gain has dropped (the sustained displacement costs more than it helps), the
  // tilt gain has risen (tilt renders the sustained force), and the accumulated cost is lower.
  EXPECT_LT(dut->gains().translation(0), dut->nominal_gains().translation(0));
  EXPECT_GT(dut->gains().tilt(0), dut->nominal_gains().tilt(0));
  EXPECT_LT(cost, cost_fixed);
  // The tilt came in below the 2.5°/s default limit, nose up.
  EXPECT_LE(peak_rate, 2.5 * kDeg * (1 + 1e-9));
  EXPECT_GT(cmd.pose(4), 5 * kDeg);
}

TEST(AdaptiveWashout, ReturnsToNeutralAfterTheCueEnds) {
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

TEST(AdaptiveWashout, ActivatesFromTheCurrentStateWithoutAJump) {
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

TEST(AdaptiveWashout, UpdateDoesNotAllocate) {
  cueing::CueingContext context;
  auto dut = configured(context);
  PlatformState cmd;
  CueInput in = surge_force(2.0);
  in.angular_velocity = Vec3(0.1, 0.05, 0.2);
  otolith::testing::AllocationGuard guard;
  for (int k = 0; k < 1000; ++k) dut->update(in, 0.01, cmd);
  EXPECT_EQ(guard.count(), 0u);
}

TEST(AdaptiveWashout, RandomInputsGiveFiniteCommandsInsideTheLimits) {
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

class AdaptiveOnScenario : public ::testing::TestWithParam<std::string> {};

TEST_P(AdaptiveOnScenario, StaysInsideTheWorkspaceWithoutTheSafetyLimiter) {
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

INSTANTIATE_TEST_SUITE_P(AllScenarios, AdaptiveOnScenario, ::testing::ValuesIn(scenario_names()),
                         [](const auto& test_param) {
                           std::string n = test_param.param;
                           for (auto& c : n) if (c == '-') c = '_';
                           return n;
                         });

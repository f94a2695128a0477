// What every LQ-family and adaptive washout must do, checked once for each of them (adaptive,
// optimal, nonlinear) on its default configuration: return to neutral, start without a jump,
// never allocate in update(), stay finite and inside the limits on random driving, and keep every
// built-in scenario inside the workspace without the safety limiter.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "controllers/algorithm/motion_cueing_algorithm.hpp"
#include "controllers/evaluation/evaluation.hpp"
#include "controllers/registry/algorithm_registry.hpp"
#include "controllers/vehicle/scenarios.hpp"
#include "tests/unit/support/allocation_counter.hpp"
#include "tests/unit/support/scenarios.hpp"

using namespace otolith;
using cueing::CueInput;

namespace {
constexpr double kDeg = M_PI / 180.0;
const std::vector<std::string> kWashouts = {"adaptive", "optimal", "nonlinear"};

std::unique_ptr<cueing::MotionCueingAlgorithm> configured(const std::string& name,
                                                          const cueing::CueingContext& context) {
  auto dut = cueing::make_algorithm(name);
  dut->configure(context, ParameterValues::resolve(dut->parameter_specs(), {}));
  return dut;
}

}  // namespace

class WashoutContract : public ::testing::TestWithParam<std::string> {};

TEST_P(WashoutContract, ReturnsToNeutralAfterTheCueEnds) {
  cueing::CueingContext context;
  auto dut = configured(GetParam(), context);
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

TEST_P(WashoutContract, ActivatesFromTheCurrentStateWithoutAJump) {
  cueing::CueingContext context;
  auto dut = configured(GetParam(), context);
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

TEST_P(WashoutContract, UpdateDoesNotAllocate) {
  cueing::CueingContext context;
  auto dut = configured(GetParam(), context);
  PlatformState cmd;
  CueInput in;
  in.specific_force = Vec3(2.0, 0.0, -kGravity);
  in.angular_velocity = Vec3(0.1, 0.05, 0.2);
  otolith::testing::AllocationGuard guard;
  for (int k = 0; k < 1000; ++k) dut->update(in, 0.01, cmd);
  EXPECT_EQ(guard.count(), 0u);
}

TEST_P(WashoutContract, RandomInputsGiveFiniteCommandsInsideTheLimits) {
  cueing::CueingContext context;
  auto dut = configured(GetParam(), context);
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

INSTANTIATE_TEST_SUITE_P(Washouts, WashoutContract, ::testing::ValuesIn(kWashouts), otolith::testing::ParamName());

// Every washout × every built-in scenario.
class WashoutOnScenario : public ::testing::TestWithParam<std::tuple<std::string, std::string>> {};

TEST_P(WashoutOnScenario, StaysInsideTheWorkspaceWithoutTheSafetyLimiter) {
  const auto& [algorithm, scenario] = GetParam();
  evaluation::EvaluationSettings settings;
  settings.engine.vehicle_head_offset_m = Vec3(0.0, -0.37, -0.65);
  const auto r = evaluation::evaluate(vehicle::generate_scenario(scenario, 100.0),
                                      configured(algorithm, settings.context), settings);
  EXPECT_EQ(r.violations, 0);
  EXPECT_EQ(r.limiter_active_samples, 0);
  for (const auto& s : r.samples) ASSERT_TRUE(s.command.all_finite());
  // Nothing faults (the engine's limiter-output check and oscillation watchdog included).
  for (const auto& s : r.samples) ASSERT_NE(s.mode, cueing::CueingMode::kFault) << s.t;
  for (std::size_t i = 0; i < 6; ++i) {
    EXPECT_LT(r.workspace.position[i], 0.9) << kDofNames[i];
    EXPECT_LT(r.workspace.velocity[i], 0.9) << kDofNames[i];
    EXPECT_LT(r.workspace.acceleration[i], 0.9) << kDofNames[i];
  }
}

INSTANTIATE_TEST_SUITE_P(AllScenarios, WashoutOnScenario,
                         ::testing::Combine(::testing::ValuesIn(kWashouts),
                                            ::testing::ValuesIn(otolith::testing::builtin_scenario_names())),
                         otolith::testing::ParamName());

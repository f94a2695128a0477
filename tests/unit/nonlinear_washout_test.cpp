// The nonlinear optimal washout (algorithms.md §5.4): against `optimal`, small cues are sustained
// longer and large cues washed out harder [T §3.1.2.4]; on-line re-solution stays real-time safe.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "allocation_counter.hpp"
#include "controllers/evaluation/evaluation.hpp"
#include "controllers/nonlinear/nonlinear_washout.hpp"
#include "controllers/vehicle/scenarios.hpp"

using namespace otolith;
using cueing::CueInput;
using cueing::NonlinearWashout;
using cueing::OptimalWashout;

namespace {
constexpr double kDeg = M_PI / 180.0;

template <class T = NonlinearWashout>
std::unique_ptr<T> configured(const cueing::CueingContext& context,
                                           const std::map<std::string, ParameterValue>& o = {}) {
  auto dut = std::make_unique<T>();
  dut->configure(context, ParameterValues::resolve(T::specs(), o));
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

// Peak surge displacement and ∫|x| dt for a 3 s forward-force pulse of amplitude a [m/s²].
template <class T>
std::pair<double, double> surge_excursion(double a) {
  cueing::CueingContext context;
  auto dut = configured<T>(context);
  PlatformState cmd;
  double peak = 0.0, integral = 0.0;
  for (int k = 0; k < 2000; ++k) {
    dut->update(surge_force(k < 300 ? a : 0.0), 0.01, cmd);
    EXPECT_FALSE(platform::check(cmd, context.limits).has_value());
    peak = std::max(peak, std::abs(cmd.pose(0)));
    integral += std::abs(cmd.pose(0)) * 0.01;
  }
  return {peak, integral};
}

TEST(NonlinearWashout, SmallCuesAreSustainedLongerAndLargeCuesWashedOutHarderThanOptimal) {
  // GIVEN the same small (0.5 m/s²) and large (8 m/s²) forward-force pulses through both filters
  const auto small_optimal = surge_excursion<OptimalWashout>(0.5);
  const auto small_nonlinear = surge_excursion<NonlinearWashout>(0.5);
  const auto large_optimal = surge_excursion<OptimalWashout>(8.0);
  const auto large_nonlinear = surge_excursion<NonlinearWashout>(8.0);
  // THEN the small cue gets more (and longer) platform motion: the light weight R_d0 holds it …
  EXPECT_GT(small_nonlinear.second, 1.3 * small_optimal.second);
  EXPECT_GT(small_nonlinear.first, small_optimal.first);
  // … and the large one less: α raised the platform weight and washed it out harder.
  EXPECT_LT(large_nonlinear.first, 0.9 * large_optimal.first);
}

TEST(NonlinearWashout, AlphaIsBoundedAndTheOnlineRiccatiSolutionsStayAccurate) {
  cueing::CueingContext context;
  auto dut = configured(context);
  PlatformState cmd;
  double alpha_peak = 0.0;
  for (int k = 0; k < 1500; ++k) {
    CueInput in = surge_force(k < 400 ? 8.0 : -8.0);
    in.specific_force.y() = k < 700 ? 6.0 : 0.0;
    ASSERT_EQ(dut->update(in, 0.01, cmd), cueing::StepResult::kOk);
    for (std::size_t c = 0; c < 4; ++c) {
      ASSERT_GE(dut->alpha()[c], 0.0);
      ASSERT_LE(dut->alpha()[c], 8.0);  // alpha_max
      ASSERT_LT(dut->online_residuals()[c], 1e-5) << "channel " << c << " k " << k;
    }
    alpha_peak = std::max(alpha_peak, dut->alpha()[0]);
  }
  EXPECT_GT(alpha_peak, 0.5);          // the schedule did act …
  EXPECT_GT(dut->newton_steps(), 10);  // … and the Riccati equation was re-solved on line
}

TEST(NonlinearWashout, ReturnsToNeutralAfterTheCueEnds) {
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

TEST(NonlinearWashout, ActivatesFromTheCurrentStateWithoutAJump) {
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

TEST(NonlinearWashout, UpdateDoesNotAllocate) {
  cueing::CueingContext context;
  auto dut = configured(context);
  PlatformState cmd;
  CueInput in = surge_force(2.0);
  in.angular_velocity = Vec3(0.1, 0.05, 0.2);
  otolith::testing::AllocationGuard guard;
  for (int k = 0; k < 1000; ++k) dut->update(in, 0.01, cmd);
  EXPECT_EQ(guard.count(), 0u);
}

TEST(NonlinearWashout, RandomInputsGiveFiniteCommandsInsideTheLimits) {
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

class NonlinearOnScenario : public ::testing::TestWithParam<std::string> {};

TEST_P(NonlinearOnScenario, StaysInsideTheWorkspaceWithoutTheSafetyLimiter) {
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

INSTANTIATE_TEST_SUITE_P(AllScenarios, NonlinearOnScenario, ::testing::ValuesIn(scenario_names()),
                         [](const auto& test_param) {
                           std::string n = test_param.param;
                           for (auto& c : n) if (c == '-') c = '_';
                           return n;
                         });

// The nonlinear optimal washout (docs/design/nonlinear.md): against `optimal`, small cues are
// sustained longer and large cues washed out harder [T §3.1.2.4]; on-line re-solution stays
// real-time safe.
#include <gtest/gtest.h>

#include <cmath>

#include "controllers/nonlinear/nonlinear_washout.hpp"
#include "tests/unit/support/washout.hpp"

using namespace otolith;
using cueing::CueInput;
using cueing::NonlinearWashout;
using cueing::OptimalWashout;
using otolith::testing::surge_force;

namespace {
constexpr double kDeg = M_PI / 180.0;

template <class T = NonlinearWashout>
std::unique_ptr<T> configured(const cueing::CueingContext& context,
                              const std::map<std::string, ParameterValue>& o = {}) {
  return otolith::testing::configured<T>(context, o);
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

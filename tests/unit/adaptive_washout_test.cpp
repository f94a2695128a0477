// The coordinated adaptive washout (algorithms.md §5.2): gains adapt toward a lower cost and stay
// in bounds, the tilt stays below the canal threshold, every scenario stays inside the workspace.
#include <gtest/gtest.h>

#include <cmath>

#include "controllers/adaptive/adaptive_washout.hpp"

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


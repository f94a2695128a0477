// The optimal washout (docs/design/optimal.md): a stable LQ filter that tilts a sustained force in
// below the canal threshold, and keeps every scenario inside the workspace.
#include <gtest/gtest.h>

#include <cmath>

#include "controllers/optimal/optimal_washout.hpp"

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
  // of asin(0.6·3/g) with the defaults), never faster than its default limit, the 3.6°/s pitch
  // canal threshold (the canal guard keeps the felt rate under 80 % of it), …
  EXPECT_GT(cmd.pose(4), 0.4 * std::asin(0.6 * 3.0 / kGravity));
  EXPECT_LE(cmd.pose(4), 13.0 * kDeg + 1e-9);
  EXPECT_LE(peak_rate, 3.6 * kDeg * (1 + 1e-9));
  // … and the surge onset cue has been washed out.
  EXPECT_GT(peak_x, 1e-3);
  EXPECT_LT(std::abs(cmd.pose(0)), 0.2 * peak_x);
  EXPECT_LT(std::abs(cmd.velocity(0)), 1e-3);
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


// The coordinated adaptive washout (docs/design/adaptive.md): gains adapt toward a lower cost and
// stay in bounds, the tilt stays below the canal threshold, every scenario stays inside the
// workspace.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>

#include "controllers/adaptive/adaptive_washout.hpp"
#include "controllers/vehicle/scenarios.hpp"
#include "tests/unit/support/washout.hpp"

using namespace otolith;
using cueing::AdaptiveWashout;
using cueing::CueInput;
using otolith::testing::surge_force;

namespace {
constexpr double kDeg = M_PI / 180.0;

std::unique_ptr<AdaptiveWashout> configured(const cueing::CueingContext& context,
                                            const std::map<std::string, ParameterValue>& o = {}) {
  return otolith::testing::configured<AdaptiveWashout>(context, o);
}
}  // namespace

TEST(AdaptiveWashout, GainsMoveToReduceTheCostOnASustainedForceAndStayInBounds) {
  // GIVEN a sustained 3 m/s² forward force, once with adaptation and once with the gains frozen
  cueing::CueingContext context;
  ParameterValue frozen3, frozen2;
  frozen3.numbers = {0.0, 0.0, 0.0};
  frozen2.numbers = {0.0, 0.0};
  ParameterValue tilt_on;
  tilt_on.numbers = {0.001, 0.001};  // the tilt gain adapts only when asked (default 0, see the YAML)
  auto dut = configured(context, {{"tilt_adaptation_rate", tilt_on}});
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
  // The tilt came in within the default limit, the 3.6°/s pitch canal threshold, nose up.
  EXPECT_LE(peak_rate, 3.6 * kDeg * (1 + 1e-9));
  EXPECT_GT(cmd.pose(4), 5 * kDeg);
}

namespace {
// J of docs/design/adaptive.md (without the W_p term) summed over a run, computed from the recorded
// inputs and commands only: the scaled and limited inputs as the filter's parameters define them,
// the platform's felt force f_s = ẍ_s ± g·tilt, its tilt rate θ̇_s (the rate-limited one the
// platform gets), velocity and displacement.
struct RunCost {
  double j = 0.0;
  int tilt_rate_limited = 0, ticks = 0;
};

RunCost run_cost(const std::vector<VehicleSample>& drive, const std::map<std::string, ParameterValue>& o) {
  cueing::CueingContext context;
  auto dut = configured(context, o);
  const ParameterValues p = ParameterValues::resolve(AdaptiveWashout::specs(), o);
  const auto& fs = p.vector("specific_force_scale");
  const auto& fl = p.vector("specific_force_limit_m_s2");
  const auto& ws = p.vector("angular_velocity_scale");
  const auto& wl = p.vector("angular_velocity_limit_deg_s");
  const auto& w_tilt = p.vector("tilt_rate_error_weight");  // roll, pitch
  const auto& b = p.vector("velocity_weight");
  const auto& c = p.vector("displacement_weight");
  const auto& rate_limit = p.vector("tilt_rate_limit_deg_s");  // roll, pitch
  const double w_yaw = p.number("yaw_angle_weight");
  RunCost cost;
  PlatformState cmd;
  dut->activate(PlatformState{}, drive.front());
  for (const VehicleSample& s : drive) {
    EXPECT_EQ(dut->update(s, context.sample_time_s, cmd), cueing::StepResult::kOk);
    double f[3], w[3];
    for (int i = 0; i < 3; ++i) {
      const double dev = s.specific_force(i) + (i == 2 ? kGravity : 0.0);
      f[i] = std::clamp(fs[static_cast<std::size_t>(i)] * dev, -fl[static_cast<std::size_t>(i)],
                        fl[static_cast<std::size_t>(i)]);
      const double lim = wl[static_cast<std::size_t>(i)] * kDeg;
      w[i] = std::clamp(ws[static_cast<std::size_t>(i)] * s.angular_velocity(i), -lim, lim);
    }
    const double fs_x = cmd.acceleration(0) + kGravity * cmd.pose(4);
    const double fs_y = cmd.acceleration(1) - kGravity * cmd.pose(3);
    const double fs_z = cmd.acceleration(2);
    double j =
        0.5 * (f[0] - fs_x) * (f[0] - fs_x) + 0.5 * w_tilt[1] * (w[1] - cmd.velocity(4)) * (w[1] - cmd.velocity(4));
    j += 0.5 * (f[1] - fs_y) * (f[1] - fs_y) + 0.5 * w_tilt[0] * (w[0] - cmd.velocity(3)) * (w[0] - cmd.velocity(3));
    j += 0.5 * (f[2] - fs_z) * (f[2] - fs_z);
    for (int i = 0; i < 3; ++i) {
      const auto k = static_cast<std::size_t>(i);
      j += 0.5 * b[k] * cmd.velocity(i) * cmd.velocity(i) + 0.5 * c[k] * cmd.pose(i) * cmd.pose(i);
    }
    j += 0.5 * (w[2] - cmd.velocity(5)) * (w[2] - cmd.velocity(5)) + 0.5 * w_yaw * cmd.pose(5) * cmd.pose(5);
    cost.j += j * context.sample_time_s;
    ++cost.ticks;
    const bool limited = std::abs(cmd.velocity(4)) >= rate_limit[1] * kDeg * (1.0 - 1e-9) ||
                         std::abs(cmd.velocity(3)) >= rate_limit[0] * kDeg * (1.0 - 1e-9);
    cost.tilt_rate_limited += limited ? 1 : 0;
  }
  return cost;
}
}  // namespace

TEST(AdaptiveWashout, AdaptingThroughTheTiltRateLimiterDoesNotRaiseTheRunsCost) {
  // GIVEN the built-in drives on which the tilt-rate limiter acts in more than 10 % of the ticks
  // (before the fix adaptation raised J on six of them, by up to 16 %: its gradient ignored the
  // limiter and kept adapting while the limiter held the tilt)
  ParameterValue frozen3, frozen2;
  frozen3.numbers = {0.0, 0.0, 0.0};
  frozen2.numbers = {0.0, 0.0};
  const std::map<std::string, ParameterValue> fixed_gains = {{"translation_adaptation_rate", frozen3},
                                                             {"rotation_adaptation_rate", frozen3},
                                                             {"tilt_adaptation_rate", frozen2}};
  int checked = 0;
  for (const auto& info : vehicle::builtin_scenarios()) {
    const auto drive = vehicle::generate_scenario(info.name, 100.0);
    // WHEN run with adaptation and with the gains fixed at their nominal values
    const RunCost adaptive = run_cost(drive, {});
    const RunCost fixed = run_cost(drive, fixed_gains);
    const double share = static_cast<double>(adaptive.tilt_rate_limited) / adaptive.ticks;
    std::printf("%-36s limiter %4.1f %%  J adaptive %.5g  fixed %.5g  (%+.2f %%)\n", info.name.c_str(), 100.0 * share,
                adaptive.j, fixed.j, 100.0 * (adaptive.j / fixed.j - 1.0));
    if (share < 0.10) continue;
    ++checked;
    // THEN adaptation does not make its own cost worse than the fixed gains (within 0.03 %: on the
    // thesis lane change it changes J by +0.015 % with the tilt-rate limit at the canal threshold,
    // +0.004 % with the old 68 % limit; before the fix by +1.4 %, elsewhere up to +16 %)
    EXPECT_LE(adaptive.j, fixed.j * (1.0 + 3e-4))
        << info.name << ": limiter active in " << 100.0 * share << " % of the ticks";
  }
  EXPECT_GE(checked, 3) << "the tilt-rate limiter should act on several built-in drives";
}

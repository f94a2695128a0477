// Issue 27: every (roll, pitch) pair is (roll, pitch). The washouts' tilt pairs were (pitch, roll)
// until 2026-12-24; their code keeps its channels in the order of the forces that drive them (pitch
// from f_x, roll from f_y), so each reads its pairs through washout::tilt_channels. These tests
// check that the element named roll acts on roll in every washout, by behaviour: the roll element
// set to "no tilt" leaves the roll at zero under a sustained sideways force while the pitch tilts
// under the forward one, and the other way round.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <string>

#include "controllers/registry/algorithm_registry.hpp"
#include "controllers/washout/tilt_block.hpp"

using namespace otolith;

namespace {

constexpr double kDeg = M_PI / 180.0;

ParameterValue pair(double roll, double pitch) {
  ParameterValue v;
  v.numbers = {roll, pitch};
  return v;
}

// The parameter that turns one axis' tilt coordination off, per washout: `roll_off` true sets the
// roll element to its "off" value and the pitch element to its default-like "on" value.
std::map<std::string, ParameterValue> one_axis_off(const std::string& algorithm, bool roll_off) {
  auto either = [&](double off, double on) { return roll_off ? pair(off, on) : pair(on, off); };
  if (algorithm == "classical") return {{"tilt_scale", either(0.0, 0.6)}};
  if (algorithm == "adaptive") return {{"tilt_gain", either(0.0, 0.05)}, {"tilt_gain_min", pair(0.0, 0.0)}};
  return {{"tilt_weight", either(1e8, 0.1)}};  // optimal, nonlinear: the tilt made too dear to use
}

struct Peaks {
  double roll = 0.0, pitch = 0.0;  // [rad] largest |angle| over the run
};

// 8 s of a sustained 2 m/s² forward and sideways specific force (after a 1 s ramp), no rotation.
Peaks run(const std::string& algorithm, const std::map<std::string, ParameterValue>& overrides) {
  cueing::CueingContext context;
  auto dut = cueing::make_algorithm(algorithm);
  dut->configure(context, ParameterValues::resolve(dut->parameter_specs(), overrides));
  cueing::CueInput in;
  in.specific_force = Vec3(0.0, 0.0, -kGravity);
  dut->activate(PlatformState{}, in);
  Peaks p;
  PlatformState cmd;
  const int ticks = static_cast<int>(std::lround(8.0 / context.sample_time_s));
  for (int k = 0; k < ticks; ++k) {
    const double ramp = std::min(1.0, k * context.sample_time_s);
    in.specific_force = Vec3(2.0 * ramp, 2.0 * ramp, -kGravity);
    EXPECT_EQ(dut->update(in, context.sample_time_s, cmd), cueing::StepResult::kOk) << algorithm;
    p.roll = std::max(p.roll, std::abs(cmd.pose(3)));
    p.pitch = std::max(p.pitch, std::abs(cmd.pose(4)));
  }
  return p;
}

}  // namespace

TEST(TiltOrder, TheRollElementActsOnRollInEveryWashout) {
  for (const std::string algorithm : {"classical", "adaptive", "optimal", "nonlinear"}) {
    const Peaks roll_off = run(algorithm, one_axis_off(algorithm, true));
    EXPECT_LT(roll_off.roll, 0.2 * kDeg) << algorithm << ": roll element off, roll " << roll_off.roll / kDeg << "°";
    EXPECT_GT(roll_off.pitch, 1.0 * kDeg) << algorithm << ": pitch element on, pitch " << roll_off.pitch / kDeg << "°";
    const Peaks pitch_off = run(algorithm, one_axis_off(algorithm, false));
    EXPECT_LT(pitch_off.pitch, 0.2 * kDeg)
        << algorithm << ": pitch element off, pitch " << pitch_off.pitch / kDeg << "°";
    EXPECT_GT(pitch_off.roll, 1.0 * kDeg) << algorithm << ": roll element on, roll " << pitch_off.roll / kDeg << "°";
  }
}

// The shared tilt limits too: a roll rate limit of zero holds the roll at zero in every washout.
TEST(TiltOrder, TheRollRateLimitHoldsRollInEveryWashout) {
  for (const std::string algorithm : {"classical", "adaptive", "optimal", "nonlinear"}) {
    const Peaks p = run(algorithm, {{"tilt_rate_limit_deg_s", pair(0.0, 3.6)}});
    EXPECT_LT(p.roll, 0.2 * kDeg) << algorithm << ": roll " << p.roll / kDeg << "°";
    EXPECT_GT(p.pitch, 1.0 * kDeg) << algorithm << ": pitch " << p.pitch / kDeg << "°";
  }
}

// The channel order the washouts' code reads the pairs in: [0] pitch (from f_x), [1] roll (f_y).
TEST(TiltOrder, TiltChannelsArePitchThenRoll) {
  const auto values =
      ParameterValues::resolve(washout::tilt_block_specs(), {{"tilt_rate_limit_deg_s", pair(2.0, 3.0)}});
  const auto c = washout::tilt_channels(values, "tilt_rate_limit_deg_s");
  EXPECT_EQ(c[0], 3.0);
  EXPECT_EQ(c[1], 2.0);
}

// No (pitch, roll) pair is left in any algorithm, and each of the washouts' former (pitch, roll)
// pairs says so (a list of unequal values for it is refused where a person writes one).
TEST(TiltOrder, EveryRollPitchPairIsRollThenPitchAndTheWashoutsSayTheirsChanged) {
  int changed = 0;
  for (const auto& name : cueing::algorithm_names()) {
    for (const auto& s : cueing::make_algorithm(name)->parameter_specs()) {
      EXPECT_NE(s.elements, (std::vector<std::string>{"pitch", "roll"})) << name << "." << s.name;
      if (s.elements == std::vector<std::string>{"roll", "pitch"} && name != "mpc") {
        EXPECT_FALSE(s.old_order.empty()) << name << "." << s.name;
        ++changed;
      }
    }
  }
  // classical 3 + the tilt block's 3, adaptive 6 + 3, optimal 2 + 3, nonlinear 2 + 3
  EXPECT_EQ(changed, 25);
}

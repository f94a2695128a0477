// The washouts' tilt block (controllers/washout/tilt_block.hpp): declared once, the same in every
// washout, converted to SI and held within the platform's limits.
#include <gtest/gtest.h>

#include <cmath>

#include "controllers/registry/algorithm_registry.hpp"
#include "controllers/washout/tilt_block.hpp"

using namespace otolith;

TEST(TiltBlock, EveryWashoutDeclaresTheSameTiltBlock) {
  const auto& block = washout::tilt_block_specs();
  ASSERT_EQ(block.size(), 4u);
  for (const std::string name : {"classical", "adaptive", "optimal", "nonlinear"}) {
    const auto& specs = cueing::make_algorithm(name)->parameter_specs();
    for (const auto& b : block) {
      int found = 0;
      for (const auto& s : specs) {
        if (s.name != b.name) continue;
        ++found;
        EXPECT_EQ(s.default_value, b.default_value) << name << "." << s.name;
        EXPECT_EQ(s.description, b.description) << name << "." << s.name;
        EXPECT_EQ(s.elements, b.elements) << name << "." << s.name;
        EXPECT_EQ(s.min, b.min) << name << "." << s.name;
        EXPECT_EQ(s.max, b.max) << name << "." << s.name;
      }
      EXPECT_EQ(found, 1) << name << "." << b.name;
    }
  }
}

TEST(TiltBlock, LimitsAreInRadiansAndWithinThePlatforms) {
  std::map<std::string, ParameterValue> set;
  set["tilt_rate_limit_deg_s"].numbers = {3.0, 3.6};  // (roll, pitch)
  set["tilt_angle_limit_deg"].numbers = {13.0, 20.0};
  set["tilt_acceleration_limit_deg_s2"].numbers = {400.0, 10.0};
  set["tilt_felt_rate_fraction"].numbers = {0.9};
  const auto values = ParameterValues::resolve(washout::tilt_block_specs(), set);
  platform::WorkspaceLimits limits = platform::chalmers_workspace();
  limits[Dof::kPitch] = {-0.2, 0.25, 1.0, 1.0};  // [rad], [rad/s], [rad/s²]
  limits[Dof::kRoll] = {-0.3, 0.3, 0.05, 2.0};
  const washout::TiltBlock b = washout::tilt_block(values, limits);
  const double deg = M_PI / 180.0;
  EXPECT_DOUBLE_EQ(b.pitch.rate, 3.6 * deg);           // 0.0628 rad/s, inside 1.0
  EXPECT_DOUBLE_EQ(b.roll.rate, 0.05);                 // 3.0°/s = 0.0524 rad/s, the platform's 0.05
  EXPECT_DOUBLE_EQ(b.pitch.acceleration, 10.0 * deg);  // 0.175 inside 1.0
  EXPECT_DOUBLE_EQ(b.roll.acceleration, 2.0);          // 400°/s² = 6.98 rad/s², the platform's 2.0
  EXPECT_DOUBLE_EQ(b.pitch.angle_max, 0.25);           // 20° = 0.349 rad, the platform's 0.25
  EXPECT_DOUBLE_EQ(b.pitch.angle_min, -0.2);           // −0.349, the platform's −0.2
  EXPECT_DOUBLE_EQ(b.roll.angle_max, 13.0 * deg);      // 0.227 inside 0.3
  EXPECT_DOUBLE_EQ(b.roll.angle_min, -13.0 * deg);
  EXPECT_DOUBLE_EQ(b.felt_rate_fraction, 0.9);
}

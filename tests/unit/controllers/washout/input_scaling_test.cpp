// The body-rate washouts' input scaling (controllers/washout/input_scaling.hpp), by hand.
#include <gtest/gtest.h>

#include <cmath>

#include "controllers/core/types.hpp"
#include "controllers/registry/algorithm_registry.hpp"
#include "controllers/washout/input_scaling.hpp"

using namespace otolith;

TEST(InputScaling, ScalesTheForcesDeviationFromGravityAndTheRatesThenSaturatesEachAxis) {
  std::map<std::string, ParameterValue> set;
  set["specific_force_scale"].numbers = {0.5, 0.5, 0.4};
  set["specific_force_limit_m_s2"].numbers = {2.0, 5.0, 3.0};
  set["angular_velocity_scale"].numbers = {0.5, 1.0, 0.25};
  set["angular_velocity_limit_deg_s"].numbers = {10.0, 20.0, 25.0};
  const auto s = washout::InputScaling::from(ParameterValues::resolve(washout::input_scaling_specs(), set));
  Eigen::Vector3d force, rate;
  const double deg = M_PI / 180.0;
  // f = (6, −3, −g + 1): deviation (6, −3, 1) → scaled (3, −1.5, 0.4) → x saturated at 2.
  // ω = (30°/s, −10°/s, 40°/s) → scaled (15, −10, 10) °/s → roll saturated at 10 °/s.
  s.apply({6.0, -3.0, -kGravity + 1.0}, {30.0 * deg, -10.0 * deg, 40.0 * deg}, force, rate);
  EXPECT_NEAR(force.x(), 2.0, 1e-12);
  EXPECT_NEAR(force.y(), -1.5, 1e-12);
  EXPECT_NEAR(force.z(), 0.4, 1e-12);
  EXPECT_NEAR(rate.x(), 10.0 * deg, 1e-12);
  EXPECT_NEAR(rate.y(), -10.0 * deg, 1e-12);
  EXPECT_NEAR(rate.z(), 10.0 * deg, 1e-12);
}

TEST(InputScaling, TheBodyRateWashoutsDeclareTheSameScaling) {
  for (const std::string name : {"adaptive", "optimal", "nonlinear"}) {
    const auto& specs = cueing::make_algorithm(name)->parameter_specs();
    for (const auto& b : washout::input_scaling_specs()) {
      int found = 0;
      for (const auto& s : specs)
        if (s.name == b.name) {
          ++found;
          EXPECT_EQ(s.default_value, b.default_value) << name << "." << s.name;
          EXPECT_EQ(s.description, b.description) << name << "." << s.name;
        }
      EXPECT_EQ(found, 1) << name << "." << b.name;
    }
  }
}

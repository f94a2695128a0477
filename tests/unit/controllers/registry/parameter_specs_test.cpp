// Every algorithm's vector parameters name their elements (ParameterSpec::elements), so the dashboard
// and the docs label each element from the declaration instead of guessing from the name.
#include <gtest/gtest.h>

#include "controllers/oracle/oracle_cueing.hpp"
#include "controllers/registry/algorithm_registry.hpp"

using namespace otolith;

namespace {
std::vector<std::pair<std::string, std::vector<ParameterSpec>>> every_algorithms_specs() {
  std::vector<std::pair<std::string, std::vector<ParameterSpec>>> all;
  for (const auto& name : cueing::algorithm_names())
    all.emplace_back(name, cueing::make_algorithm(name)->parameter_specs());
  all.emplace_back("oracle", oracle::OracleCueing::specs());
  return all;
}
}  // namespace

TEST(ParameterSpecs, EveryVectorNamesEachOfItsElements) {
  int vectors = 0;
  for (const auto& [algorithm, specs] : every_algorithms_specs()) {
    for (const auto& s : specs) {
      if (s.type != ParameterType::kVector) {
        EXPECT_TRUE(s.elements.empty()) << algorithm << "." << s.name;
        continue;
      }
      ++vectors;
      if (s.size == 0)
        EXPECT_EQ(s.elements.size(), 1u) << algorithm << "." << s.name << ": an any-count vector takes one name";
      else
        EXPECT_EQ(s.elements.size(), s.size) << algorithm << "." << s.name;
      for (const auto& e : s.elements) EXPECT_FALSE(e.empty()) << algorithm << "." << s.name;
    }
  }
  EXPECT_GT(vectors, 60);
}

// The names agree with what the descriptions and docs/design/classical.md#vector-order say: every
// algorithm's tilt rate limits are (roll, pitch) since 2026-12-24 (the washouts' were (pitch, roll)),
// the roll canal's threshold 3.0 deg/s first.
TEST(ParameterSpecs, TiltPairsAreRollThenPitchInEveryAlgorithm) {
  const std::vector<std::string> roll_pitch = {"roll", "pitch"};
  int seen = 0;
  for (const auto& [algorithm, specs] : every_algorithms_specs()) {
    for (const auto& s : specs) {
      if (s.name != "tilt_rate_limit_deg_s") continue;
      ++seen;
      EXPECT_EQ(s.elements, roll_pitch) << algorithm;
      EXPECT_EQ(s.default_value, (std::vector<double>{3.0, 3.6})) << algorithm << ": the roll threshold is 3.0 deg/s";
    }
  }
  EXPECT_EQ(seen, 5);  // the four washouts and the MPC
}

TEST(ParameterSpecs, AVectorsNamesMustMatchItsValues) {
  EXPECT_THROW(vector_parameter("v", {1.0, 2.0}, 0.0, 1.0, "-", "d", std::vector<std::string>{"x", "y", "z"}),
               std::logic_error);
  EXPECT_THROW(vector_parameter("v", {1.0}, 0.0, 1.0, "-", "d", 0, std::vector<std::string>{"a", "b"}),
               std::logic_error);
  const ParameterSpec s = vector_parameter("v", {1.0, 2.0}, 0.0, 9.0, "-", "d", std::vector<std::string>{"x", "y"});
  EXPECT_EQ(s.size, 2u);
  EXPECT_EQ(s.elements, (std::vector<std::string>{"x", "y"}));
}

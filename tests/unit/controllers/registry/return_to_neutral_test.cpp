// Issue 10's target "after the vehicle stops, every algorithm is within 5 % of neutral in every DOF
// within 10 s", checked for all five causal algorithms with the shipped configuration
// (config/otolith.yaml: its weights, gains and the evaluator's head offsets) on every built-in
// scenario that ends at a standstill, followed by 12 s of standing still. Before the MPC's
// standstill reference and washout, the MPC failed on all four (sway 27 % of its travel after
// thesis-lane-change-brake, yaw 51 % after mixed-drive, pitch 12 % after step-brake); the four
// washouts passed as they are.
#include <gtest/gtest.h>

#include <cmath>

#include "controllers/evaluation/evaluation.hpp"
#include "controllers/vehicle/scenarios.hpp"
#include "server/config/server_config.hpp"
#include "server/eval/eval_inputs.hpp"
#include "tests/common/stopping_drive.hpp"
#include "tests/unit/support/scenarios.hpp"

using namespace otolith;

namespace {
const server::ServerConfig& shipped() {
  static const server::ServerConfig c = server::load_config(OTOLITH_SOURCE_DIR "/config/otolith.yaml");
  return c;
}

using otolith::testing::stop_index;
using otolith::testing::with_rest;

// The built-in scenarios that end standing still. Listed, not computed: the list is the test
// parameter, made at every start of the test binary (ctest starts it once per test, 360 times),
// and simulating every scenario there cost 0.3 s of each start, 3 s under ASan.
// TheStoppingScenariosAreTheBuiltInOnesThatEndStanding checks the list against the scenarios.
const std::vector<std::string>& stopping_scenarios() {
  static const std::vector<std::string> names = {"thesis-lane-change-brake", "thesis-accelerate-lane-change-brake",
                                                 "step-brake", "mixed-drive"};
  return names;
}

}  // namespace

TEST(ReturnToNeutral, TheStoppingScenariosAreTheBuiltInOnesThatEndStanding) {
  std::vector<std::string> ending_standing;
  for (const auto& s : vehicle::builtin_scenarios()) {
    const auto motion = vehicle::generate_scenario(s.name, 100.0);
    if (stop_index(motion) < motion.size()) ending_standing.push_back(s.name);
  }
  EXPECT_EQ(ending_standing, stopping_scenarios());
}

class ReturnsToNeutral : public ::testing::TestWithParam<std::tuple<std::string, std::string>> {};

TEST_P(ReturnsToNeutral, WithinFivePercentInEveryDofTenSecondsAfterTheStop) {
  // GIVEN the shipped configuration's algorithm on a drive that ends standing still for 12 s
  const auto& [algorithm, scenario] = GetParam();
  const auto& config = shipped();
  const evaluation::EvaluationSettings settings = server::evaluation_settings(config);
  double stop = 0.0;
  const auto motion = with_rest(scenario, 12.0, &stop);
  const auto r = evaluation::evaluate(motion, server::make_configured_algorithm(config, algorithm), settings);
  ASSERT_EQ(r.violations, 0);
  // THEN from 10 s after the stop every DOF is within 5 % of its range of neutral
  const auto& l = settings.context.limits;
  std::array<double, 6> worst{};
  int checked = 0;
  for (const auto& sample : r.samples) {
    if (sample.t < stop + 10.0) continue;
    for (std::size_t i = 0; i < 6; ++i) {
      const double range = std::max(std::abs(l.dof[i].position_min), std::abs(l.dof[i].position_max));
      worst[i] = std::max(worst[i], std::abs(sample.command.pose(static_cast<Eigen::Index>(i))) / range);
    }
    ++checked;
  }
  EXPECT_GT(checked, 100);
  for (std::size_t i = 0; i < 6; ++i)
    EXPECT_LE(worst[i], 0.05) << algorithm << " on " << scenario << " (stop at " << stop << " s): " << kDofNames[i]
                              << " at " << 100.0 * worst[i] << " % of its range 10 s after the stop";
}

INSTANTIATE_TEST_SUITE_P(StoppingScenarios, ReturnsToNeutral,
                         ::testing::Combine(::testing::Values("mpc", "classical", "adaptive", "optimal", "nonlinear"),
                                            ::testing::ValuesIn(stopping_scenarios())),
                         otolith::testing::ParamName());

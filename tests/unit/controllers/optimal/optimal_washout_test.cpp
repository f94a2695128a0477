// The optimal washout (docs/design/optimal.md): a stable LQ filter that tilts a sustained force in
// below the canal threshold, and keeps every scenario inside the workspace.
#include <gtest/gtest.h>

#include <cmath>

#include "controllers/evaluation/evaluation.hpp"
#include "controllers/optimal/optimal_washout.hpp"
#include "controllers/registry/algorithm_registry.hpp"
#include "controllers/vehicle/scenarios.hpp"
#include "controllers/vestibular/vestibular_model.hpp"
#include "server/config/server_config.hpp"
#include "server/eval/eval_inputs.hpp"
#include "tests/unit/support/washout.hpp"

using namespace otolith;
using cueing::CueInput;
using cueing::OptimalWashout;
using otolith::testing::surge_force;

namespace {
constexpr double kDeg = M_PI / 180.0;

std::unique_ptr<OptimalWashout> configured(const cueing::CueingContext& context,
                                           const std::map<std::string, ParameterValue>& o = {}) {
  return otolith::testing::configured<OptimalWashout>(context, o);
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
    dut.configure(context, ParameterValues::resolve(OptimalWashout::specs(), {{"displacement_integral_weight", zero},
                                                                              {"displacement_weight", zero},
                                                                              {"velocity_weight", zero}}));
    FAIL() << "configure accepted an undetectable design";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("Riccati"), std::string::npos) << e.what();
  }
  PlatformState cmd;
  EXPECT_EQ(dut.update(CueInput{}, 0.01, cmd), cueing::StepResult::kError);
}

// No wrong-way onset (issue 24): a step of the car's specific force, held for 20 s, does not move
// the platform against it at the onset (its first 2 s: none at all, against 6 mm in surge and 10 mm
// in sway before), on surge, sway and heave, both ways, for the optimal and the nonlinear washout;
// the washout's return may overshoot neutral a little (measured: sway 0.53 mm optimal, 0.97 mm
// nonlinear, after 6 s; bound 1.5 mm). The premise, from the filter's own design: its LQ gain (the
// pure linear loop, no clamp, no limit) moves the platform the wrong way at the onset (surge,
// 3 m/s²: 5 mm).
namespace {
struct WrongWay {
  double onset = 0.0, anywhere = 0.0;  // [m] the largest displacement against the force
};
WrongWay wrong_way(cueing::MotionCueingAlgorithm& dut, int axis, double force) {
  PlatformState cmd;
  WrongWay w;
  for (int k = 0; k < 2000; ++k) {
    CueInput in;
    in.specific_force = Vec3(0.0, 0.0, -kGravity);
    in.specific_force(axis) += force;
    EXPECT_EQ(dut.update(in, 0.01, cmd), cueing::StepResult::kOk);
    const double against = -cmd.pose(axis) * (force > 0 ? 1.0 : -1.0);
    if (k < 200) w.onset = std::max(w.onset, against);
    w.anywhere = std::max(w.anywhere, against);
  }
  return w;
}
}  // namespace

TEST(OptimalWashout, TheLqGainAloneMovesTheWrongWayAtTheOnset) {
  const auto p = vestibular::reid_nahon_parameters();
  // The defaults of the surge/pitch channel (OptimalWashout::specs, config/otolith.yaml).
  const cueing::lq::ChannelWeights w{{1.0, 10.0}, {1.0, 30.0, 10.0, 0.1}, {0.02, 1.0}, {1.0, 2.0}};
  const auto design = cueing::lq::design_channel(cueing::lq::ChannelKind::kSurgePitch, w, p, 0.01);
  const Eigen::MatrixXd k = cueing::lq::solve_channel(design, 0.0, 1e-9).k;
  EXPECT_GT(k(0, 9), 0.0);  // ẍ = −K·(…, f): the feed-forward from the force has the wrong sign
  Eigen::VectorXd z = Eigen::VectorXd::Zero(9);
  const Eigen::Vector2d vehicle(0.6 * 3.0, 0.0);  // the 3 m/s² step, scaled
  double worst = 0.0;
  for (int i = 0; i < 300; ++i) {
    const Eigen::Vector2d u = -(k.leftCols(9) * z + k.rightCols(2) * vehicle);
    z = design.phi * z + design.gamma_input * u + design.gamma_vehicle * vehicle;
    worst = std::max(worst, -z(6));  // x (x_e 5, then ∫x, x)
  }
  EXPECT_GT(worst, 3e-3);
}

TEST(OptimalWashout, AStepOfForceNeverMovesThePlatformAgainstIt) {
  cueing::CueingContext context;
  for (const char* name : {"optimal", "nonlinear"})
    for (int axis = 0; axis < 3; ++axis)
      for (double force : {3.0, -3.0, 1.0, -1.0}) {
        auto dut = cueing::make_algorithm(name);
        dut->configure(context, ParameterValues::resolve(dut->parameter_specs(), {}));
        const WrongWay w = wrong_way(*dut, axis, force);
        EXPECT_LE(w.onset, 0.0) << name << " axis " << axis << " force " << force;
        EXPECT_LE(w.anywhere, 1.5e-3) << name << " axis " << axis << " force " << force;
      }
}

// Issue 24 item 4: the optimal and nonlinear washouts' wrong-way onset, bounded. Measured
// (2026-12-24, shipped configuration; docs/results/washout-defaults.md#wrong-way-onset): from 0.5 s
// before to 1.5 s after the car's felt force first passes its threshold, the cab moves the wrong way
// by at most 1.4 mm (steady-corner's sway, for 1.3 s) and is felt the wrong way by at most
// 0.054 m/s², a third of the 0.17 m/s² threshold: not perceived. (The issue measured 3–5 mm and
// 7–10 mm with the washouts' settings of its day.)
class WrongWayOnsetOnScenario : public ::testing::TestWithParam<std::string> {};

TEST_P(WrongWayOnsetOnScenario, UnderTwoMillimetresAndNotFelt) {
  static const server::ServerConfig config = server::load_config(OTOLITH_SOURCE_DIR "/config/otolith.yaml");
  struct Case {
    const char* scenario;
    int axis;  // 0 surge, 1 sway
  };
  for (const Case& c :
       {Case{"full-throttle", 0}, Case{"step-brake", 0}, Case{"steady-corner", 1}, Case{"double-lane-change", 1}}) {
    const auto r = evaluation::evaluate(vehicle::generate_scenario(c.scenario, 100.0),
                                        server::make_configured_algorithm(config, GetParam()),
                                        server::evaluation_settings(config));
    const double threshold = config.context.vestibular.otolith[static_cast<std::size_t>(c.axis)].threshold_m_s2;
    std::size_t onset = 0;
    while (onset < r.samples.size() && std::abs(r.samples[onset].felt_vehicle.specific_force(c.axis)) <= threshold)
      ++onset;
    ASSERT_LT(onset, r.samples.size()) << c.scenario;
    const double sign = r.samples[onset].felt_vehicle.specific_force(c.axis) > 0.0 ? 1.0 : -1.0;
    double position = 0.0, felt = 0.0;
    for (std::size_t k = onset > 50 ? onset - 50 : 0; k < std::min(onset + 150, r.samples.size()); ++k) {
      position = std::min(position, sign * r.samples[k].command.pose(c.axis));
      felt = std::min(felt, sign * r.samples[k].felt_platform.specific_force(c.axis));
    }
    EXPECT_GE(position, -0.002) << c.scenario << " " << GetParam();
    EXPECT_GE(felt, -0.5 * threshold) << c.scenario << " " << GetParam();
  }
}

INSTANTIATE_TEST_SUITE_P(OptimalWashouts, WrongWayOnsetOnScenario, ::testing::Values("optimal", "nonlinear"));

// Model predictive cueing: the plant against the vestibular models, and the controller's behaviour.
#include <gtest/gtest.h>

#include <cmath>

#include "allocation_counter.hpp"
#include "controllers/evaluation/evaluation.hpp"
#include "controllers/mpc/cueing_plant.hpp"
#include "controllers/mpc/mpc_cueing.hpp"
#include "controllers/vehicle/scenarios.hpp"

using namespace otolith;
namespace m = otolith::mpc;

namespace {
constexpr double kDeg = M_PI / 180.0;

std::unique_ptr<m::MpcCueing> configured(const cueing::CueingContext& c,
                                         std::map<std::string, ParameterValue> overrides = {}) {
  auto dut = std::make_unique<m::MpcCueing>();
  dut->configure(c, ParameterValues::resolve(m::MpcCueing::specs(), overrides));
  return dut;
}

cueing::CueInput braking(double f_x) {
  cueing::CueInput in;
  in.specific_force = Vec3(f_x, 0.0, -kGravity);
  return in;
}
}  // namespace

TEST(CueingPlant, FeltForceOfAHeldAccelerationIsTheOtolithsStepResponse) {
  // GIVEN the plant discretized at 0.01 s and the stand-alone otolith model
  const auto p = vestibular::reid_nahon_parameters();
  const auto d = lti::discretize_zoh(m::cueing_plant(p), 0.01);
  vestibular::Otolith otolith(p.otolith[0], 0.01, false);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(m::kStates), u = Eigen::VectorXd::Zero(m::kInputs);
  u(m::u::kAx) = 1.0;
  for (int k = 0; k < 500; ++k) {
    // THEN the felt f_x equals the otolith's response, and the position is ½at².
    const double felt = (d.c.row(m::y::kFeltForceX) * x)(0);
    ASSERT_NEAR(felt, otolith.step(1.0), 1e-12) << k;
    ASSERT_NEAR(x(m::x::kPx), 0.5 * (k * 0.01) * (k * 0.01), 1e-9);
    x = d.a * x + d.b * u;
  }
}

TEST(CueingPlant, TiltDrivesTheOtolithButNotTheCanal) {
  const auto p = vestibular::reid_nahon_parameters();
  const auto d = lti::discretize_zoh(m::cueing_plant(p), 0.01);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(m::kStates), u = Eigen::VectorXd::Zero(m::kInputs);
  u(m::u::kPitchTiltRate) = 2.0 * kDeg;
  for (int k = 0; k < 300; ++k) x = d.a * x + d.b * u;
  const Eigen::VectorXd y = d.c * x;
  EXPECT_NEAR(y(m::y::kPitch), 6.0 * kDeg, 1e-9);                 // 2°/s for 3 s
  EXPECT_EQ(y(1), 0.0);                                            // ω̂_y: tilt rate not felt
  EXPECT_GT(y(m::y::kFeltForceX), 0.0);                            // nose up: pushed into the seat
  // Roll tilt (φ > 0, right side down) is felt as a negative f_y.
  Eigen::VectorXd x2 = Eigen::VectorXd::Zero(m::kStates), u2 = Eigen::VectorXd::Zero(m::kInputs);
  u2(m::u::kRollTiltRate) = 2.0 * kDeg;
  for (int k = 0; k < 300; ++k) x2 = d.a * x2 + d.b * u2;
  EXPECT_LT((d.c * x2)(m::y::kFeltForceX + 1), 0.0);
}

TEST(MpcCueing, SustainedBrakingIsTiltedNoseDownWithinTheThresholdAndTheWorkspace) {
  cueing::CueingContext c;
  auto dut = configured(c);
  dut->activate(PlatformState{}, braking(0.0));
  PlatformState cmd, previous;
  double peak_tilt_rate = 0.0, peak_x = 0.0;
  for (int k = 0; k < 1500; ++k) {
    ASSERT_EQ(dut->update(braking(-4.0), 0.01, cmd), cueing::StepResult::kOk) << k;
    ASSERT_FALSE(platform::check(cmd, c.limits).has_value()) << k;
    peak_tilt_rate = std::max(peak_tilt_rate, std::abs(cmd.velocity(4)));
    peak_x = std::max(peak_x, std::abs(cmd.pose(0)));
    // Smooth at the loop rate: no velocity step larger than the acceleration limit allows.
    ASSERT_LE((cmd.velocity - previous.velocity).cwiseAbs().maxCoeff(), 0.6 * kGravity * 0.01 + 1e-9) << k;
    previous = cmd;
  }
  EXPECT_LT(cmd.pose(4), -3.0 * kDeg);    // tilted nose down for the sustained deceleration
  EXPECT_GT(peak_x, 0.02);                 // and used surge for the onset
  EXPECT_LT(std::abs(cmd.velocity(0)), 0.01);  // … and has come to rest inside the workspace
  // Tilt plus rotation stays below the pitch threshold with margin (θ̇_r is penalized heavily).
  EXPECT_LT(peak_tilt_rate, 3.6 * kDeg);
  EXPECT_EQ(dut->statistics().fallback_steps, 0);
}

TEST(MpcCueing, UpdateDoesNotAllocate) {
  cueing::CueingContext c;
  auto dut = configured(c);
  PlatformState cmd;
  for (int k = 0; k < 50; ++k) dut->update(braking(-2.0), 0.01, cmd);
  otolith::testing::AllocationGuard guard;
  for (int k = 0; k < 500; ++k) dut->update(braking(k < 250 ? -3.0 : 1.0), 0.01, cmd);
  EXPECT_EQ(guard.count(), 0u);
}

TEST(MpcCueing, ActivatesFromTheCurrentStateWithoutAJump) {
  cueing::CueingContext c;
  auto dut = configured(c);
  PlatformState current;
  current.pose << 0.05, -0.03, 0.01, 0.05, -0.06, 0.02;
  current.velocity << 0.02, 0.01, 0.0, 0.01, -0.02, 0.0;
  dut->activate(current, braking(0.0));
  PlatformState cmd;
  dut->update(braking(0.0), 0.01, cmd);
  for (int i = 0; i < 6; ++i) {
    EXPECT_NEAR(cmd.pose(i), current.pose(i) + current.velocity(i) * 0.01, 3e-4) << i;
    EXPECT_NEAR(cmd.velocity(i), current.velocity(i), 0.06) << i;
  }
}

TEST(MpcCueing, ValidatesHorizons) {
  cueing::CueingContext c;
  auto custom = [](std::map<std::string, ParameterValue> o) {
    o["profile"].choice = "custom";
    return o;
  };
  std::map<std::string, ParameterValue> bad_hc;
  bad_hc["prediction_horizon"].numbers = {10};
  bad_hc["constraint_horizon"].numbers = {12};
  EXPECT_THROW(configured(c, custom(bad_hc)), ParameterError);
  std::map<std::string, ParameterValue> bad_ts;
  bad_ts["sample_time_s"].numbers = {0.025};  // not a multiple of 0.01
  EXPECT_THROW(configured(c, custom(bad_ts)), ParameterError);
  std::map<std::string, ParameterValue> bad_blocks;
  bad_blocks["prediction_horizon"].numbers = {10};
  bad_blocks["constraint_horizon"].numbers = {6};
  bad_blocks["move_blocks"].numbers = {4, 4, 4};  // the third move starts at step 8 < 10: fine
  EXPECT_NO_THROW(configured(c, custom(bad_blocks)));
  bad_blocks["move_blocks"].numbers = {5, 5, 5};  // the third starts at step 10: beyond Hp
  EXPECT_THROW(configured(c, custom(bad_blocks)), ParameterError);
  // Too short a constraint horizon to stop the tilt (2.9°/s at 0.5°/s per step: 6 steps).
  std::map<std::string, ParameterValue> short_hc;
  short_hc["constraint_horizon"].numbers = {3};
  try {
    configured(c, custom(short_hc));
    ADD_FAILURE() << "accepted";
  } catch (const ParameterError& e) {
    EXPECT_EQ(e.name(), "constraint_horizon");
    EXPECT_NE(std::string(e.what()).find("recursive feasibility"), std::string::npos) << e.what();
  }
}

TEST(MpcCueing, UnsolvedQpsFallBackToThePlanThenReportAnError) {
  // GIVEN an iteration cap no QP can be solved in
  cueing::CueingContext c;
  std::map<std::string, ParameterValue> o;
  o["max_iterations"].numbers = {1};
  o["max_consecutive_failures"].numbers = {5};
  auto dut = configured(c, o);
  PlatformState cmd;
  int ok_steps = 0;
  cueing::StepResult r = cueing::StepResult::kOk;
  for (int k = 0; k < 200 && r == cueing::StepResult::kOk; ++k) {
    r = dut->update(braking(-5.0), 0.01, cmd);
    if (r == cueing::StepResult::kOk) {
      ++ok_steps;
      ASSERT_FALSE(platform::check(cmd, c.limits).has_value());
    }
  }
  // THEN it kept commanding (braking inputs) for the allowed failures, then gave up.
  EXPECT_EQ(r, cueing::StepResult::kError);
  EXPECT_GE(dut->statistics().fallback_steps, 5);
  EXPECT_GT(ok_steps, 0);
}

class MpcOnScenario : public ::testing::TestWithParam<std::string> {};

TEST_P(MpcOnScenario, NoViolationNoNonFiniteOutputAndRarelyTheLimiter) {
  evaluation::EvaluationSettings s;
  s.engine.vehicle_head_offset_m = Vec3(0.0, -0.37, -0.65);
  const auto motion = vehicle::generate_scenario(GetParam(), 100.0);
  const auto r = evaluation::evaluate(motion, configured(s.context), s);
  EXPECT_EQ(r.violations, 0);
  for (const auto& sample : r.samples) ASSERT_TRUE(sample.command.all_finite());
  for (const auto& sample : r.samples) ASSERT_NE(sample.mode, cueing::CueingMode::kFault);
  EXPECT_EQ(r.limiter_active_samples, 0) << GetParam();
}

INSTANTIATE_TEST_SUITE_P(AllScenarios, MpcOnScenario, ::testing::ValuesIn([] {
                           std::vector<std::string> names;
                           for (const auto& s : vehicle::builtin_scenarios()) names.push_back(s.name);
                           return names;
                         }()),
                         [](const auto& info) {
                           std::string n = info.param;
                           for (auto& ch : n) if (ch == '-') ch = '_';
                           return n;
                         });

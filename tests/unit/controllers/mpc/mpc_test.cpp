// Model predictive cueing: the plant against the vestibular models, and the controller's behaviour.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <iterator>
#include <memory>
#include <tuple>

#include "controllers/evaluation/evaluation.hpp"
#include "controllers/evaluation/perception.hpp"
#include "controllers/mpc/cueing_plant.hpp"
#include "controllers/mpc/mpc_cueing.hpp"
#include "controllers/supervisor/cueing_engine.hpp"
#include "controllers/vehicle/scenarios.hpp"
#include "server/config/server_config.hpp"
#include "server/eval/eval_inputs.hpp"
#include "tests/common/configured_mpc.hpp"
#include "tests/common/stopping_drive.hpp"
#include "tests/unit/support/allocation_counter.hpp"
#include "tests/unit/support/scenarios.hpp"

using namespace otolith;
namespace m = otolith::mpc;

namespace {
constexpr double kDeg = M_PI / 180.0;

using otolith::testing::configured_mpc;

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

TEST(CueingPlant, TiltDrivesTheOtolithAndTheCanalAsTheCanalModelDoes) {
  // GIVEN the plant at 0.01 s and the stand-alone canal models, run independently
  const auto p = vestibular::reid_nahon_parameters();
  const auto d = lti::discretize_zoh(m::cueing_plant(p), 0.01);
  vestibular::SemicircularCanal roll(p.canal[0], 0.01, false), pitch(p.canal[1], 0.01, false);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(m::kStates), u = Eigen::VectorXd::Zero(m::kInputs);
  double peak = 0.0;
  for (int k = 0; k < 600; ++k) {
    // a pure tilt-rate profile on both axes: 2°/s for 3 s, then −1.5°/s (pitch), a ramp on roll
    const double q = k < 300 ? 2.0 * kDeg : -1.5 * kDeg, r = 0.01 * kDeg * (k % 200);
    u(m::u::kPitchTiltRate) = q;
    u(m::u::kRollTiltRate) = r;
    const Eigen::VectorXd y = d.c * x;
    // THEN the felt rotation is the canal's response to the tilt rate (the driver feels it)
    ASSERT_NEAR(y(1), pitch.step(q), 1e-12) << k;
    ASSERT_NEAR(y(0), roll.step(r), 1e-12) << k;
    peak = std::max(peak, std::abs(y(1)));
    x = d.a * x + d.b * u;
  }
  EXPECT_GT(peak, 1.5 * kDeg);
  const Eigen::VectorXd y = d.c * x;
  EXPECT_GT(y(m::y::kFeltForceX), 0.0);      // net nose up after 3 s up, 3 s down: pushed into the seat
  EXPECT_LT(y(m::y::kFeltForceX + 1), 0.0);  // roll tilt (right side down) felt as a negative f_y
}

TEST(CueingPlant, TiltOctagonExtremesAreUnderTheVerticalThreshold) {
  // Hand computation for the default vertical_tilt_fraction 0.9: g(1 − cos r) = 0.9 · 0.28 m/s²,
  // cos r = 1 − 0.252/9.80665 = 0.974303, r = acos(0.974303) = 0.22719 rad (13.02°). The octagon's
  // vertices are on the circle at 0°, 45°, …; on the axes g(1 − cos r) = 0.252; on the diagonals
  // φ = θ = r/√2 = 0.160648, g(1 − cos² 0.160648) = g sin² 0.160648 = 9.80665 · 0.025587 = 0.2509 m/s².
  // (On a circle of radius r, 1 − cos φ cos θ is largest on the axes; the octagon is inside it.)
  const double r = std::acos(1.0 - 0.252 / kGravity);
  EXPECT_NEAR(r, 0.22719, 1e-5);
  for (int v = 0; v < 8; ++v) {
    const double phi = r * std::cos(v * M_PI / 4), theta = r * std::sin(v * M_PI / 4);
    EXPECT_LE(kGravity * (1.0 - std::cos(phi) * std::cos(theta)), 0.28) << v;
  }
  EXPECT_NEAR(kGravity * (1.0 - std::cos(r / std::sqrt(2.0)) * std::cos(r / std::sqrt(2.0))), 0.2509, 1e-4);
  // The thesis' counter-example, 13° of roll with 13° of pitch, is outside (0.50 m/s²).
  EXPECT_NEAR(kGravity * (1.0 - std::cos(13 * kDeg) * std::cos(13 * kDeg)), 0.50, 0.005);
}

TEST(MpcCueing, CombinedBrakingAndCorneringTiltIsNotFeltVertically) {
  // GIVEN a sustained deceleration and lateral force that each want more than 13° of tilt
  cueing::CueingContext c;
  auto dut = configured_mpc(c);
  dut->activate(PlatformState{}, braking(0.0));
  cueing::CueInput in = braking(-4.0);
  in.specific_force.y() = 4.0;
  PlatformState cmd;
  double peak_roll = 0.0, peak_pitch = 0.0;
  for (int k = 0; k < 1500; ++k) {
    ASSERT_EQ(dut->update(in, 0.01, cmd), cueing::StepResult::kOk) << k;
    // THEN the z otolith's g(1 − cos φ cos θ) stays under its 0.28 m/s² threshold throughout
    ASSERT_LE(kGravity * (1.0 - std::cos(cmd.pose(3)) * std::cos(cmd.pose(4))), 0.28) << k;
    peak_roll = std::max(peak_roll, std::abs(cmd.pose(3)));
    peak_pitch = std::max(peak_pitch, std::abs(cmd.pose(4)));
  }
  EXPECT_GT(peak_roll, 2.0 * kDeg);  // both tilts are used
  EXPECT_GT(peak_pitch, 2.0 * kDeg);
}

TEST(MpcCueing, LoopPoseAtSampleInstantsIsThePlantsPredictionAndAccelerationsHaveNoSteps) {
  // GIVEN the thesis profile (Ts 0.05 s, five loop ticks per MPC step) on a braking-then-cornering input
  cueing::CueingContext c;
  auto dut = configured_mpc(c);
  Eigen::Matrix<double, m::kConstrainedOutputs, 1> predicted;
  bool have = false;
  dut->set_qp_observer([&](const m::QpRecord& q) {
    // the QP's own prediction of the workspace outputs at t + Ts: lba = y_min − Ψ ξ for step 1
    const Eigen::VectorXd& x = *q.solution;
    const Eigen::VectorXd psi_xi = -q.constraint_lower->head(m::kConstrainedOutputs);  // + y_min below
    predicted = psi_xi + q.constraint_matrix->topRows(m::kConstrainedOutputs) * x;
    have = true;
  });
  // y_min of the default configuration: 0.95 × the Chalmers limits (φ θ ψ px vx py vy pz vz)
  const auto& l = c.limits;
  Eigen::Matrix<double, m::kConstrainedOutputs, 1> y_min;
  y_min << 0.95 * l[Dof::kRoll].position_min, 0.95 * l[Dof::kPitch].position_min, 0.95 * l[Dof::kYaw].position_min,
      0.95 * l[Dof::kSurge].position_min, -0.95 * l[Dof::kSurge].velocity, 0.95 * l[Dof::kSway].position_min,
      -0.95 * l[Dof::kSway].velocity, 0.95 * l[Dof::kHeave].position_min, -0.95 * l[Dof::kHeave].velocity;
  dut->activate(PlatformState{}, braking(0.0));
  PlatformState cmd, previous;
  int compared = 0;
  double peak_rate_change = 0.0;
  for (int k = 0; k < 800; ++k) {
    cueing::CueInput in = braking(k < 300 ? -4.0 : 0.5);
    if (k >= 300) in.specific_force.y() = 3.0 * std::sin(0.02 * (k - 300));
    if (k >= 300) in.angular_velocity = Vec3(0.05, 0.0, 0.1);
    Eigen::Matrix<double, m::kConstrainedOutputs, 1> expected;
    const bool check = k % 5 == 4 && have;  // the 5th tick after a solve ends at t + Ts
    if (check) expected = predicted + y_min;
    ASSERT_EQ(dut->update(in, 0.01, cmd), cueing::StepResult::kOk) << k;
    if (check) {
      // THEN the loop's pose and velocity at the sample instant are the plant's prediction
      const double got[m::kConstrainedOutputs] = {cmd.pose(3),     cmd.pose(4),     cmd.pose(5),
                                                  cmd.pose(0),     cmd.velocity(0), cmd.pose(1),
                                                  cmd.velocity(1), cmd.pose(2),     cmd.velocity(2)};
      for (int i = 0; i < m::kConstrainedOutputs; ++i) ASSERT_NEAR(got[i], expected(i), 1e-9) << k << " output " << i;
      ++compared;
    }
    if (k > 0) {
      // … and a move's acceleration change (≤ jerk limit · Ts = 2 m/s²) is spread over the 3 ramp
      // ticks: no staircase; the velocities change by at most what the accelerations allow (no step)
      for (int i = 0; i < 3; ++i) {
        ASSERT_LE(std::abs(cmd.acceleration(i) - previous.acceleration(i)), 40.0 * 0.05 / 3.0 + 1e-9) << k;
        ASSERT_LE(std::abs(cmd.velocity(i) - previous.velocity(i)),
                  0.01 * std::max(std::abs(cmd.acceleration(i)), std::abs(previous.acceleration(i))) + 1e-12)
            << k;
        ASSERT_LE(std::abs(cmd.velocity(3 + i) - previous.velocity(3 + i)),
                  0.01 * std::max(std::abs(cmd.acceleration(3 + i)), std::abs(previous.acceleration(3 + i))) + 1e-12)
            << k;
      }
      peak_rate_change = std::max(peak_rate_change, std::abs(cmd.acceleration(0) - previous.acceleration(0)));
    }
    previous = cmd;
  }
  EXPECT_GT(compared, 100);
  EXPECT_GT(peak_rate_change, 0.01);  // the accelerations do move
}

TEST(MpcCueing, BlockedMovesWeighTheInputsByTheirBlockLength) {
  // GIVEN two blocked moves (2 and 4 steps), no output weights and no terminal cost
  cueing::CueingContext c;
  std::map<std::string, ParameterValue> o;
  o["profile"].choice = "custom";
  o["prediction_horizon"].numbers = {6};
  o["constraint_horizon"].numbers = {6};
  o["move_blocks"].numbers = {2, 4};
  o["weights_preset"].choice = "custom";
  o["q_weights"].numbers = std::vector<double>(15, 0.0);
  o["s_weights"].numbers = {1, 2, 3, 4, 5, 6, 7, 8};
  o["r_weights"].numbers = {0.5, 0.25, 1, 2, 0.1, 0.2, 3, 4};
  o["terminal_weight"].numbers = {0.0};
  auto dut = configured_mpc(c, o);
  Eigen::MatrixXd h;
  dut->set_qp_observer([&](const m::QpRecord& q) { h = *q.hessian; });
  PlatformState cmd;
  dut->update(braking(0.0), 0.01, cmd);
  ASSERT_EQ(h.rows(), 16);
  // THEN H = Λᵀ diag(2S, 4S) Λ + diag(R, R) with Λ = [[I, 0], [I, I]] (u_0 = Δu_0, u_1 = Δu_0 + Δu_1):
  //   [[2S + 4S + R, 4S], [4S, 4S + R]]
  Eigen::MatrixXd expected = Eigen::MatrixXd::Zero(16, 16);
  for (int k = 0; k < 8; ++k) {
    const double sk = k + 1.0, rk = o["r_weights"].numbers[static_cast<std::size_t>(k)];
    expected(k, k) = 6.0 * sk + rk;
    expected(k, 8 + k) = expected(8 + k, k) = 4.0 * sk;
    expected(8 + k, 8 + k) = 4.0 * sk + rk;
  }
  EXPECT_LT((h - expected).cwiseAbs().maxCoeff(), 1e-12) << h;
}

TEST(MpcCueing, OnceTheCarStandsStillTheReferenceIsThePlatformDriversOwnAfterEffect) {
  // GIVEN a car braking at 4 m/s² for 4 s, then standing still for 2 s; the platform felt at its
  // origin (where the plant's otoliths are)
  cueing::CueingContext c;
  struct Felt {
    double reference, car, platform;  // platform: its felt f_x had it stood still from the stop on
  };
  auto run = [&](std::map<std::string, ParameterValue> overrides) {
    auto dut = configured_mpc(c, overrides);
    dut->activate(PlatformState{}, braking(0.0));
    const auto p = vestibular::reid_nahon_parameters();
    vestibular::VestibularSystem car(p, 0.01, false), platform(p, 0.01, false);
    PlatformState cmd;
    Felt felt{0.0, 0.0, 0.0};
    std::unique_ptr<vestibular::VestibularSystem> at_stop;
    for (int k = 0; k < 600; ++k) {
      if (k == 400) at_stop = std::make_unique<vestibular::VestibularSystem>(platform);
      cueing::CueInput in = braking(k < 400 ? -4.0 : 0.0);
      in.velocity.x() = k < 400 ? 16.0 - 0.04 * k : 0.0;
      EXPECT_EQ(dut->update(in, 0.01, cmd), cueing::StepResult::kOk) << k;
      felt.car = car.step(in.specific_force, in.angular_velocity).specific_force.x();
      const auto head = evaluation::platform_head_motion(cmd, Vec3::Zero());
      platform.step(head.specific_force, head.angular_velocity);
    }
    for (int k = 400; k < 600; ++k)
      felt.platform = at_stop->step(Vec3(0.0, 0.0, -kGravity), Vec3::Zero()).specific_force.x();
    // the last MPC step's (tick 595) reference one step ahead: t_600, the state the last command reaches
    felt.reference = dut->reference()(3);
    return felt;
  };
  const Felt now = run({});
  std::map<std::string, ParameterValue> thesis;
  thesis["standstill_speed_m_s"].numbers = {0.0};
  const Felt before = run(thesis);
  // THEN the reference is the platform driver's own after-effect (the platform's felt f_x had it
  // stood still from the stop on; computed here by a stand-alone model from the commands), not the
  // car driver's after-effect, which swings positive once the braking ends
  const double gap = std::abs(now.car - now.platform);
  EXPECT_GT(gap, 0.5) << "car " << now.car << " platform " << now.platform;
  EXPECT_NEAR(now.reference, now.platform, 0.1 * gap) << "car " << now.car << " platform " << now.platform;
  // … where without the standstill reference it is the car's (the thesis' reference)
  EXPECT_NEAR(before.reference, before.car, 0.1 * std::abs(before.car - before.platform))
      << "car " << before.car << " platform " << before.platform;
}

TEST(MpcCueing, PreviewReferenceIsTheVehiclesFeltFuture) {
  // GIVEN the step-brake drive known in advance and the preview reference
  cueing::CueingContext c;
  std::map<std::string, ParameterValue> o;
  o["reference_method"].choice = "preview";
  o["standstill_speed_m_s"].numbers = {0.0};  // the car's felt future to the end (no standstill reference)
  auto dut = configured_mpc(c, o);
  const auto motion = vehicle::generate_scenario("step-brake", 100.0);
  auto drive = std::make_shared<std::vector<cueing::CueInput>>();
  for (const auto& s : motion) drive->push_back(cueing::vehicle_at_head(s, Vec3(0.0, -0.37, -0.65)));
  dut->set_known_drive(drive);
  // The felt vehicle signal computed independently: the linear stand-alone models over the drive.
  const auto p = vestibular::reid_nahon_parameters();
  vestibular::VestibularSystem felt(p, 0.01, false);
  std::vector<vestibular::Sensation> expected;
  for (const auto& in : *drive) expected.push_back(felt.step(in.specific_force, in.angular_velocity));
  dut->activate(PlatformState{}, (*drive)[0]);
  ASSERT_LT(((*drive)[0].specific_force - Vec3(0, 0, -kGravity)).norm(), 1e-9);  // starts at rest: zero state
  PlatformState cmd;
  int checked = 0;
  for (std::size_t k = 0; k + 5 * 18 < drive->size(); ++k) {
    ASSERT_EQ(dut->update((*drive)[k], 0.01, cmd), cueing::StepResult::kOk) << k;
    if (k % 5 != 0) continue;
    // THEN reference step i (i = 1..Hp) is the felt vehicle signal at t + i·Ts, i.e. tick k + 5i
    const Eigen::VectorXd& ref = dut->reference();
    for (int i = 1; i <= 18; ++i) {
      const auto& e = expected[k + 5 * static_cast<std::size_t>(i)];
      for (int a = 0; a < 3; ++a) {
        ASSERT_NEAR(ref(6 * (i - 1) + a), e.angular_velocity(a), 1e-9) << k << " " << i;
        ASSERT_NEAR(ref(6 * (i - 1) + 3 + a), e.specific_force(a), 1e-9) << k << " " << i;
      }
    }
    ++checked;
  }
  EXPECT_GT(checked, 100);
  EXPECT_FALSE(dut->statistics().preview_unavailable);
  // Without a known drive (as in serve) it falls back to method 1, visibly.
  auto serve = configured_mpc(c, o);
  serve->activate(PlatformState{}, braking(0.0));
  EXPECT_TRUE(serve->statistics().preview_unavailable);
}

TEST(MpcCueing, SustainedBrakingIsTiltedNoseDownWithinTheThresholdAndTheWorkspace) {
  cueing::CueingContext c;
  auto dut = configured_mpc(c);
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
  EXPECT_LT(cmd.pose(4), -3.0 * kDeg);         // tilted nose down for the sustained deceleration
  EXPECT_GT(peak_x, 0.02);                     // and used surge for the onset
  EXPECT_LT(std::abs(cmd.velocity(0)), 0.01);  // … and has come to rest inside the workspace
  // Tilt plus rotation stays below the pitch threshold with margin (θ̇_r is penalized heavily).
  EXPECT_LT(peak_tilt_rate, 3.6 * kDeg);
  EXPECT_EQ(dut->statistics().fallback_steps, 0);
}

TEST(MpcCueing, UpdateDoesNotAllocate) {
  cueing::CueingContext c;
  auto dut = configured_mpc(c);
  PlatformState cmd;
  for (int k = 0; k < 50; ++k) dut->update(braking(-2.0), 0.01, cmd);
  otolith::testing::AllocationGuard guard;
  for (int k = 0; k < 500; ++k) dut->update(braking(k < 250 ? -3.0 : 1.0), 0.01, cmd);
  EXPECT_EQ(guard.count(), 0u);
}

TEST(MpcCueing, ActivatesFromTheCurrentStateWithoutAJump) {
  cueing::CueingContext c;
  auto dut = configured_mpc(c);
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
  EXPECT_THROW(configured_mpc(c, custom(bad_hc)), ParameterError);
  std::map<std::string, ParameterValue> bad_ts;
  bad_ts["sample_time_s"].numbers = {0.025};  // not a multiple of 0.01
  EXPECT_THROW(configured_mpc(c, custom(bad_ts)), ParameterError);
  std::map<std::string, ParameterValue> bad_blocks;
  bad_blocks["prediction_horizon"].numbers = {10};
  bad_blocks["constraint_horizon"].numbers = {6};
  bad_blocks["move_blocks"].numbers = {4, 4, 4};  // the third move starts at step 8 < 10: fine
  EXPECT_NO_THROW(configured_mpc(c, custom(bad_blocks)));
  bad_blocks["move_blocks"].numbers = {5, 5, 5};  // the third starts at step 10: beyond Hp
  EXPECT_THROW(configured_mpc(c, custom(bad_blocks)), ParameterError);
  // Too short a constraint horizon to stop the tilt (2.9°/s at 0.5°/s per step: 6 steps).
  std::map<std::string, ParameterValue> short_hc;
  short_hc["constraint_horizon"].numbers = {3};
  try {
    configured_mpc(c, custom(short_hc));
    ADD_FAILURE() << "accepted";
  } catch (const ParameterError& e) {
    EXPECT_EQ(e.name(), "constraint_horizon");
    EXPECT_NE(std::string(e.what()).find("recursive feasibility"), std::string::npos) << e.what();
  }
}

TEST(MpcCueing, RefusesMoveBoundsWhoseRampOutrunsThePlatformsAngularAcceleration) {
  // GIVEN Ts 0.02 s at the 100 Hz loop: each move ramps in over one tick (0.6 × 2 ticks, rounded),
  // so a yaw move bounded by limit·Ts changes the yaw rate at limit·0.02/0.01 = twice the limit
  cueing::CueingContext c;
  const double yaw_platform_deg_s2 = c.limits[Dof::kYaw].acceleration / kDeg;
  auto at = [&](double limit_deg_s2) {
    std::map<std::string, ParameterValue> o;
    o["profile"].choice = "custom";
    o["sample_time_s"].numbers = {0.02};
    o["prediction_horizon"].numbers = {50};
    o["move_blocks"].numbers = {1, 2, 4, 8};
    o["constraint_horizon"].numbers = {20};
    o["rotation_acceleration_limit_deg_s2"].numbers = {limit_deg_s2};
    // the tilt's own bound small enough that roll and pitch stay within theirs
    o["tilt_acceleration_limit_deg_s2"].numbers = {15.0};
    return o;
  };
  // THEN just under half the platform's yaw acceleration is accepted, just over it refused, naming
  // the field and the axis
  EXPECT_NO_THROW(configured_mpc(c, at(0.49 * yaw_platform_deg_s2)));
  try {
    configured_mpc(c, at(0.51 * yaw_platform_deg_s2));
    ADD_FAILURE() << "accepted";
  } catch (const ParameterError& e) {
    EXPECT_EQ(e.name(), "rotation_acceleration_limit_deg_s2");
    EXPECT_NE(std::string(e.what()).find("yaw"), std::string::npos) << e.what();
  }
}

TEST(MpcCueing, UnsolvedQpsFallBackToThePlanThenReportAnError) {
  // GIVEN an iteration cap no QP with an active constraint can be solved in
  cueing::CueingContext c;
  std::map<std::string, ParameterValue> o;
  o["max_iterations"].numbers = {1};
  o["max_consecutive_failures"].numbers = {2};
  auto dut = configured_mpc(c, o);
  PlatformState cmd;
  int ok_steps = 0;
  cueing::StepResult r = cueing::StepResult::kOk;
  for (int k = 0; k < 3000 && r == cueing::StepResult::kOk; ++k) {
    r = dut->update(braking((k / 100) % 2 == 0 ? -9.0 : 9.0), 0.01, cmd);  // surge bounds become active
    if (r == cueing::StepResult::kOk) {
      ++ok_steps;
      ASSERT_FALSE(platform::check(cmd, c.limits).has_value());
    }
  }
  // THEN it kept commanding (braking inputs) for the allowed failures, then gave up.
  EXPECT_EQ(r, cueing::StepResult::kError);
  EXPECT_GE(dut->statistics().fallback_steps, 3);
  EXPECT_GT(ok_steps, 0);
}

using otolith::testing::with_rest;  // the scenario, then a rest (tests/common/stopping_drive.hpp)

class MpcReturnsToNeutral : public ::testing::TestWithParam<std::string> {};

// With the thesis' weights (the code's defaults; the shipped weights: return_to_neutral_test.cpp).
// Failed before the standstill reference (surge 44 mm of 180 mm 10 s after the step-brake stop,
// 23 mm after thesis-lane-change-brake): after a stop the car driver's linear otolith response
// overshoots (K(τ_A s + 1)/(τ_L s + 1) with τ_A = 13.2 s > τ_L = 5.33 s) and decays with τ_L, and the
// MPC kept moving the standing cab to reproduce that after-effect.
TEST_P(MpcReturnsToNeutral, WithinFivePercentInEveryDofTenSecondsAfterTheStop) {
  evaluation::EvaluationSettings s;
  s.engine.vehicle_head_offset_m = Vec3(0.0, -0.37, -0.65);
  double stop = 0.0;
  const auto motion = with_rest(GetParam(), 12.0, &stop);
  const auto r = evaluation::evaluate(motion, configured_mpc(s.context), s);
  ASSERT_EQ(r.violations, 0);
  const auto& l = s.context.limits;
  int checked = 0;
  for (const auto& sample : r.samples) {
    if (sample.t < stop + 10.0) continue;
    for (std::size_t i = 0; i < 6; ++i) {
      const double range = std::max(std::abs(l.dof[i].position_min), std::abs(l.dof[i].position_max));
      ASSERT_LE(std::abs(sample.command.pose(static_cast<Eigen::Index>(i))), 0.05 * range)
          << GetParam() << " t " << sample.t << " (stop " << stop << ") dof " << kDofNames[i];
    }
    ++checked;
  }
  EXPECT_GT(checked, 100);
}

INSTANTIATE_TEST_SUITE_P(Stops, MpcReturnsToNeutral, ::testing::Values("step-brake", "thesis-lane-change-brake"),
                         otolith::testing::ParamName());

// The "no wrong-sign onset cue". History: 0.450 m/s² with the 2026-12-15 shipped weights,
// 0.201 with them and the felt-sign bounds, 0.171 (against the 0.17 threshold, so it was disabled)
// after those; 0.083 with the shipped weights of 2026-12-18 and the MPC's canal guard (most likely
// because the guard caps the dive's rotation cue, whose pitch acceleration moved the head, 1 m above
// the platform origin, forward by ω̇ × r, a term the MPC's plant does not have). The step brake starts at 1.08 s, inside
// the 2 s engage fade (not the cause: engaged at 0.5 s instead it was worse, 0.55 against 0.45). Fixed earlier: the cab
// no longer accelerates forward (it did, up to +1.35 m/s², to cancel the tilt its rotation cue of the dive predicts
// over the horizon); the felt-sign bounds hold a_x ≤ 0.085 m/s².
TEST(MpcCueing, NoWrongSignSurgeCueAtTheOnsetOfAHardBrake) {
  // GIVEN the step brake; the onset: from the first sample the vehicle's felt f_x is beyond the
  // threshold (braking) for 2 s
  evaluation::EvaluationSettings s;
  s.engine.vehicle_head_offset_m = Vec3(0.0, -0.37, -0.65);
  const auto r = evaluation::evaluate(vehicle::generate_scenario("step-brake", 100.0), configured_mpc(s.context), s);
  const double threshold = s.context.vestibular.otolith[0].threshold_m_s2;
  double onset = -1.0, worst = -1e9;
  for (const auto& sample : r.samples) {
    if (sample.mode != cueing::CueingMode::kActive && sample.mode != cueing::CueingMode::kEngaging) continue;
    if (onset < 0.0 && sample.felt_vehicle.specific_force.x() < -threshold) onset = sample.t;
    if (onset < 0.0 || sample.t > onset + 2.0) continue;
    // THEN the platform's felt f_x never points forward beyond the threshold while the car brakes
    worst = std::max(worst, sample.felt_platform.specific_force.x());
  }
  ASSERT_GE(onset, 0.0);
  EXPECT_LE(worst, threshold) << "felt +" << worst << " m/s² during the onset at " << onset << " s";
}

TEST(MpcCueing, TheCabDoesNotAccelerateAgainstTheCarsFeltForceAtTheOnsetOfAHardBrake) {
  // GIVEN the step brake, with and without the felt-sign bounds
  auto peak = [](double fraction) {
    evaluation::EvaluationSettings s;
    s.engine.vehicle_head_offset_m = Vec3(0.0, -0.37, -0.65);
    std::map<std::string, ParameterValue> o;
    o["felt_sign_fraction"].numbers = {fraction};
    // The MPC on its own model (the bounds' premise): with the drive's pedals (use_pedals, the
    // default since DriverInput) the plan starts from the brake pedal and the cab's acceleration
    // at the onset is the prediction's, 0.61 m/s² forward with the bounds; the felt force stays
    // inside the rule there (NoWrongSignSurgeCueAtTheOnsetOfAHardBrake runs with them).
    o["use_pedals"].numbers = {0.0};
    const auto r =
        evaluation::evaluate(vehicle::generate_scenario("step-brake", 100.0), configured_mpc(s.context, o), s);
    const double threshold = s.context.vestibular.otolith[0].threshold_m_s2;
    double onset = -1.0, worst = -1e9;
    for (const auto& sample : r.samples) {
      if (onset < 0.0 && sample.felt_vehicle.specific_force.x() < -threshold) onset = sample.t;
      if (onset < 0.0 || sample.t > onset + 2.0) continue;
      worst = std::max(worst, sample.command.acceleration(0));
    }
    return worst;
  };
  // THEN from the first sample the car's felt braking is beyond the threshold, for 2 s, the cab's
  // forward acceleration stays near the bound, half the threshold (0.085 m/s²; above it only while
  // the move planned at 1.05 s, before the car's felt f̂x passed the threshold, ramps in), where
  // without the bounds the cab accelerates forward at more than twice that
  const double bounded = peak(0.5), unbounded = peak(0.0);
  EXPECT_LE(bounded, 0.2) << "unbounded " << unbounded;
  EXPECT_GT(unbounded, 2.0 * bounded);
}

class MpcOnScenario : public ::testing::TestWithParam<std::string> {};

TEST_P(MpcOnScenario, NoViolationNoNonFiniteOutputAndRarelyTheLimiter) {
  evaluation::EvaluationSettings s;
  s.engine.vehicle_head_offset_m = Vec3(0.0, -0.37, -0.65);
  const auto motion = vehicle::generate_scenario(GetParam(), 100.0);
  const auto r = evaluation::evaluate(motion, configured_mpc(s.context), s);
  EXPECT_EQ(r.violations, 0);
  for (const auto& sample : r.samples) ASSERT_TRUE(sample.command.all_finite());
  for (const auto& sample : r.samples) ASSERT_NE(sample.mode, cueing::CueingMode::kFault);
  EXPECT_EQ(r.limiter_active_samples, 0) << GetParam();
}

INSTANTIATE_TEST_SUITE_P(AllScenarios, MpcOnScenario, ::testing::ValuesIn(otolith::testing::builtin_scenario_names()),
                         otolith::testing::ParamName());

// --- reference methods 2 and 3 (the simplified vehicle model over the horizon) ---
namespace {
// A car at speed v with the wheel at delta in the bicycle model's own steady corner (found by a
// long 1 ms integration with the speed held, the longitudinal forces balancing the front tire's
// drag component), as the MPC sees it: specific force = the model's accelerations (so the bias the
// method carries is zero), yaw rate, body velocity.
// What the MPC sees of the bicycle model's car in state x with inputs in: specific force = its
// accelerations, yaw rate, body velocity, steering and tire forces.
cueing::CueInput sample_of(const vehicle::BicycleParameters& car, const vehicle::BicycleState& x,
                           const vehicle::BicycleInputs& in) {
  const vehicle::BicycleMotion m = vehicle::bicycle_motion(car, x, in);
  cueing::CueInput c;
  c.specific_force = Vec3(m.ax, m.ay, -kGravity);
  c.angular_velocity = Vec3(0.0, 0.0, x.yaw_rate);
  c.velocity = Vec3(x.vx, x.vy, 0.0);
  c.steering_angle = in.steering_rad;
  c.longitudinal_force_front = in.force_front_n;
  c.longitudinal_force_rear = in.force_rear_n;
  return c;
}

cueing::CueInput steady_corner(double v, double delta) {
  const vehicle::BicycleParameters bp;
  vehicle::BicycleState x{v, 0.0, 0.0};
  vehicle::BicycleInputs in{delta, 0.0, 0.0};
  for (int i = 0; i < 20000; ++i) {
    x = vehicle::bicycle_step(bp, x, in, 1e-3, 1);
    x.vx = v;
  }
  // The rear force that holds the speed: v̇x = a_x + r·v_y = 0.
  in.force_rear_n = -bp.mass_kg * (vehicle::bicycle_motion(bp, x, in).ax + x.yaw_rate * x.vy);
  return sample_of(bp, x, in);
}

std::map<std::string, ParameterValue> method(const std::string& m, const std::string& profile = "thesis") {
  std::map<std::string, ParameterValue> o;
  o["reference_method"].choice = m;
  o["profile"].choice = profile;
  return o;
}

// The MPC's reference after one step from `activated` with `now` as the present sample.
Eigen::VectorXd reference_after(const std::map<std::string, ParameterValue>& o, const cueing::CueInput& activated,
                                const cueing::CueInput& now) {
  cueing::CueingContext c;
  auto dut = otolith::testing::configured_mpc(c, o);
  dut->activate(PlatformState{}, activated);
  PlatformState cmd;
  EXPECT_EQ(dut->update(now, 0.01, cmd), cueing::StepResult::kOk);
  return dut->reference();
}

// `car` at 20 m/s the moment its wheel is turned to 0.02 rad, then 4 s of its response integrated
// in 1 ms steps, one sample per 10 ms loop tick; and the sample just before the step (straight, at
// rest laterally).
struct SteeringStep {
  std::shared_ptr<std::vector<cueing::CueInput>> drive = std::make_shared<std::vector<cueing::CueInput>>();
  cueing::CueInput before;
};
SteeringStep steering_step(const vehicle::BicycleParameters& car) {
  SteeringStep out;
  vehicle::BicycleState x{20.0, 0.0, 0.0};
  const vehicle::BicycleInputs in{0.02, 0.0, 0.0};
  for (int k = 0; k < 400; ++k) {
    out.drive->push_back(sample_of(car, x, in));
    for (int i = 0; i < 10; ++i) x = vehicle::bicycle_step(car, x, in, 1e-3, 1);
  }
  out.before = out.drive->front();
  out.before.steering_angle = 0.0;
  out.before.specific_force = Vec3(0.0, 0.0, -kGravity);
  return out;
}

// The preview reference of the step's known future: the car's felt future over the horizon.
Eigen::VectorXd felt_future(const SteeringStep& step, const std::string& profile) {
  cueing::CueingContext c;
  auto preview = otolith::testing::configured_mpc(c, method("preview", profile));
  preview->set_known_drive(step.drive);
  preview->activate(PlatformState{}, step.before);
  PlatformState cmd;
  EXPECT_EQ(preview->update(step.drive->front(), 0.01, cmd), cueing::StepResult::kOk);
  return preview->reference();
}

// The felt f̂y's peak over the first `steps` reference steps, and a reference's worst error on it.
double peak_fy(const Eigen::VectorXd& truth, int steps) {
  double peak = 0.0;
  for (int i = 0; i < steps; ++i) peak = std::max(peak, std::abs(truth(6 * i + 4)));
  return peak;
}
double worst_fy_error(const Eigen::VectorXd& reference, const Eigen::VectorXd& truth, int steps) {
  double worst = 0.0;
  for (int i = 0; i < steps; ++i) worst = std::max(worst, std::abs(reference(6 * i + 4) - truth(6 * i + 4)));
  return worst;
}
}  // namespace

// In the model's own steady corner the model predicts no change: the reference of method 2 (and
// of 3, the inputs not moving) is method 1's, the signals held.
TEST(MpcReference, InTheModelsSteadyCornerTheModelPredictsTheSignalsHeld) {
  const cueing::CueInput corner = steady_corner(20.0, 0.02);
  ASSERT_GT(corner.specific_force.y(), 2.0);  // a real corner: over 0.2 g
  const Eigen::VectorXd held = reference_after(method("1"), corner, corner);
  for (const std::string m : {"2", "3"}) {
    const Eigen::VectorXd model = reference_after(method(m), corner, corner);
    ASSERT_EQ(model.size(), held.size());
    // (the equilibrium is found to about 1e-6; a model that moved would differ by 1e-3 and more)
    EXPECT_LT((model - held).cwiseAbs().maxCoeff(), 1e-5 * held.cwiseAbs().maxCoeff()) << "method " << m;
  }
}

// A steering step at 20 m/s: the car's lateral force rises towards the new corner's, which method
// 1 cannot know and method 2 predicts. Checked against the preview reference of the same car's
// future, integrated independently in 1 ms steps (the preview path is checked against the
// stand-alone vestibular models above): with the platform-rate profile (the model stepped every
// fifth MPC step, the accelerations interpolated between) within 1 % of the felt f̂y's peak over
// the horizon (measured 0.17 %; the accelerations held over each group of five instead: 1.6 %),
// with the thesis profile (the model's accelerations held over each 0.05 s step) within 4 %
// (measured 1.6 %); the held reference misses 46 % of it (0.52 of 1.14 m/s²).
TEST(MpcReference, AfterASteeringStepTheModelPredictsTheCarsFeltFuture) {
  const SteeringStep step = steering_step(vehicle::BicycleParameters{});
  for (const auto& [profile, steps, tolerance] :
       {std::tuple<std::string, int, double>{"platform-rate", 90, 0.01}, {"thesis", 18, 0.04}}) {
    const Eigen::VectorXd held = reference_after(method("1", profile), step.before, step.drive->front());
    const Eigen::VectorXd model = reference_after(method("2", profile), step.before, step.drive->front());
    const Eigen::VectorXd truth = felt_future(step, profile);
    const double peak = peak_fy(truth, steps);
    EXPECT_GT(peak, 0.3) << profile;  // the car's felt lateral force 0.9 s after the step
    EXPECT_LT(worst_fy_error(model, truth, steps), tolerance * peak) << profile;
    EXPECT_GT(worst_fy_error(held, truth, steps), 0.3 * peak) << profile;
  }
}

// vehicle_model is the car the model predicts: for a lighter car with softer tires the default
// model (the XC90) mispredicts the steering step's response, the configured one does not.
TEST(MpcReference, TheModelIsTheConfiguredCar) {
  vehicle::BicycleParameters car;
  car.mass_kg = 1300.0;
  car.yaw_inertia_kg_m2 = 1800.0;
  car.cog_to_front_m = 1.1;
  car.cog_to_rear_m = 1.4;
  car.cornering_stiffness_front_n_rad = 40000.0;
  car.cornering_stiffness_rear_n_rad = 60000.0;
  const SteeringStep step = steering_step(car);
  const Eigen::VectorXd truth = felt_future(step, "thesis");
  auto configured = method("2");
  configured["vehicle_model"].numbers = {car.mass_kg,
                                         car.yaw_inertia_kg_m2,
                                         car.cog_to_front_m,
                                         car.cog_to_rear_m,
                                         car.cornering_stiffness_front_n_rad,
                                         car.cornering_stiffness_rear_n_rad};
  const Eigen::VectorXd right = reference_after(configured, step.before, step.drive->front());
  const Eigen::VectorXd xc90 = reference_after(method("2"), step.before, step.drive->front());
  const double peak = peak_fy(truth, 18), right_error = worst_fy_error(right, truth, 18);
  EXPECT_GT(peak, 0.3);
  EXPECT_LT(right_error, 0.04 * peak);
  EXPECT_GT(worst_fy_error(xc90, truth, 18), 3.0 * right_error);
  // A wheelbase or mass no car has is refused by name.
  auto bad = method("2");
  bad["vehicle_model"].numbers = {1300.0, 1800.0, 0.1, 0.1, 40000.0, 60000.0};
  EXPECT_THROW(otolith::testing::configured_mpc(cueing::CueingContext{}, bad), ParameterError);
}

// The model's path allocates nothing at the loop rate either, with every input moving.
TEST(MpcReference, ModelMethodsDoNotAllocate) {
  for (const std::string profile : {"thesis", "platform-rate"}) {
    for (const std::string m : {"2", "3"}) {
      cueing::CueingContext c;
      auto dut = otolith::testing::configured_mpc(c, method(m, profile));
      cueing::CueInput in = steady_corner(20.0, 0.0);
      dut->activate(PlatformState{}, in);
      PlatformState cmd;
      for (int k = 0; k < 20; ++k) dut->update(in, 0.01, cmd);
      otolith::testing::AllocationGuard guard;
      for (int k = 0; k < 200; ++k) {
        in.steering_angle = 0.02 * std::sin(0.05 * k);
        in.longitudinal_force_rear = 2000.0 * std::cos(0.03 * k);
        in.specific_force.y() = 1.5 * std::sin(0.05 * k - 0.5);
        dut->update(in, 0.01, cmd);
      }
      EXPECT_EQ(guard.count(), 0u) << profile << ", method " << m;
    }
  }
}

// reference_vibration_time_s: the prediction of f̂x, f̂z and the roll and pitch rates holds their
// running mean (reference_mean_time_s, one update per MPC step) plus the present deviation from it
// decayed with that time constant; f̂y and the yaw rate are held. Known answer: against the same
// MPC holding everything, the reference differs by the linear vestibular model's zero-state
// response (a stand-alone model at Ts) to δw_i = −Δ(1 − g)(1 − e^(−i·Ts/τ)) on those four signals,
// Δ the step of the present sample from a mean that had settled, g = 1 − e^(−Ts/T_mean).
TEST(MpcReference, ARoadsVibrationDecaysToItsRunningMeanOverTheHorizon) {
  const double tau = 0.1, mean_time = 1.0, ts = 0.05;
  const cueing::CueInput settled = steady_corner(20.0, 0.02);
  Eigen::Matrix<double, 6, 1> delta;
  delta << 0.5, 0.4, 0.3, 0.03, 0.05, 0.0;  // (f_x, f_y, f_z, ω_x, ω_y, ω_z); the yaw rate moves the model
  cueing::CueInput now = settled;
  now.specific_force += delta.head<3>();
  now.angular_velocity += delta.tail<3>();
  const double g = 1.0 - std::exp(-ts / mean_time);
  for (const std::string m : {"1", "2"}) {
    auto reference_of = [&](double vibration_time) {
      auto o = method(m);
      o["reference_vibration_time_s"].numbers = {vibration_time};
      o["reference_mean_time_s"].numbers = {mean_time};
      cueing::CueingContext c;
      auto dut = otolith::testing::configured_mpc(c, o);
      dut->activate(PlatformState{}, settled);
      PlatformState cmd;
      for (int k = 0; k < 50; ++k) EXPECT_EQ(dut->update(settled, 0.01, cmd), cueing::StepResult::kOk);
      EXPECT_EQ(dut->update(now, 0.01, cmd), cueing::StepResult::kOk);  // tick 50: an MPC step
      return Eigen::VectorXd(dut->reference());
    };
    const Eigen::VectorXd held = reference_of(0.0), decayed = reference_of(tau);
    ASSERT_EQ(held.size(), 6 * 18);
    // (the stand-alone model's output at call j is its state after the inputs of calls 0 … j−1:
    // reference step i, the felt signal after the horizon's inputs 0 … i, is its call i + 1)
    vestibular::VestibularSystem felt(vestibular::reid_nahon_parameters(), ts, false);
    auto felt_step = [&](int i) {
      Eigen::Matrix<double, 6, 1> dw = -delta * (1.0 - g) * (1.0 - std::exp(-i * ts / tau));
      dw(1) = dw(5) = 0.0;
      return felt.step(Vec3(dw(0), dw(1), dw(2) - kGravity), Vec3(dw(3), dw(4), dw(5)));
    };
    felt_step(0);
    double largest = 0.0;
    for (int i = 0; i < 18; ++i) {
      const vestibular::Sensation s = felt_step(i + 1);
      for (int a = 0; a < 3; ++a) {
        EXPECT_NEAR(decayed(6 * i + a) - held(6 * i + a), s.angular_velocity(a), 1e-9)
            << "method " << m << " step " << i;
        EXPECT_NEAR(decayed(6 * i + 3 + a) - held(6 * i + 3 + a), s.specific_force(a), 1e-9)
            << "method " << m << " step " << i;
      }
      largest = std::max({largest, std::abs(s.specific_force.x()), std::abs(s.angular_velocity.y())});
    }
    EXPECT_GT(largest, 0.01);  // (a difference a held reference would not show)
  }
}

// The MPC's workspace rows include the safety limiter's braking curve (braking_segments): a plan
// that runs into a bound fast is not braked by the limiter. The shipped configuration with the
// thesis' six one-step moves on the double lane change with a 1.2 s or a 1.65 s horizon (Hp 24, 33)
// takes sway to 95 % of its travel at 95 % of its speed; without the rows the limiter braked it (7
// and 2 samples; since the felt-sign bounds look past a move still under the threshold, issue 24, no
// run-up takes it there, and the premise is the 1.5 s horizon with those moves, shipped until
// 2026-12-24, on the slalom: braked on 2 ticks without the rows; the shipped 2 s horizon with its
// blocked moves is not braked there even without them). And the MPC keeps to the limiter's
// braking_fraction from the configuration: at 0.1 (a smaller share of a_max for stopping, so the
// limiter's curve is tighter) it is still never braked.
TEST(MpcBraking, APlanThatRunsIntoABoundFastIsNotBrakedByTheLimiter) {
  const std::string path = OTOLITH_SOURCE_DIR "/config/otolith.yaml";
  const server::ServerConfig shipped = server::load_config(path);
  const auto drive = vehicle::generate_scenario("double-lane-change", 100.0);
  const auto slalom = vehicle::generate_scenario("slalom", 100.0);
  auto limiter_samples = [&](const server::ServerConfig& config, const std::string& item,
                             const std::vector<VehicleSample>* on = nullptr) {
    const auto r = evaluation::evaluate(on != nullptr ? *on : drive,
                                        server::configured_choice("test", config, server::parse_choice("test", item)),
                                        server::evaluation_settings(config));
    EXPECT_EQ(r.violations, 0) << item;
    return r.limiter_active_samples;
  };
  // (and the steering wheel's rate held 0.3 s, shipped until 2026-12-24 too: at 0.2 s slalom's premise is gone)
  // (and at the 0.05 s sample time shipped until the evening of 2026-12-24, with what went with it: these
  // horizons are in its steps)
  const std::string one_step_moves =
      ":move_blocks=1/1/1/1/1/1:steering_wheel=16/0.3:steering_rate_filter_s=0:sample_time_s=0.05:constraint_horizon=6:"
      "input_ramp_fraction=0.6:"
      "rotation_cue_fraction=0.6:false_cue_axis_weights=1/1/10:leg_constraint_interval_s=0.05:"
      "braking_constraint_interval_s=0.05";
  EXPECT_GT(limiter_samples(shipped, "mpc:prediction_horizon=30:braking_segments=0" + one_step_moves, &slalom),
            0);  // (the premise)
  EXPECT_EQ(limiter_samples(shipped, "mpc:prediction_horizon=30" + one_step_moves, &slalom), 0);
  EXPECT_EQ(limiter_samples(shipped, "mpc", &slalom), 0);
  EXPECT_EQ(limiter_samples(shipped, "mpc:profile=custom:prediction_horizon=24:false_cue_weight=0" + one_step_moves),
            0);
  EXPECT_EQ(limiter_samples(shipped, "mpc:profile=custom:prediction_horizon=24" + one_step_moves), 0);
  EXPECT_EQ(limiter_samples(shipped, "mpc:profile=custom:prediction_horizon=33" + one_step_moves), 0);
  EXPECT_EQ(limiter_samples(shipped, "mpc"), 0);

  std::ifstream file(path);
  std::string text((std::istreambuf_iterator<char>(file)), std::istreambuf_iterator<char>());
  ASSERT_NE(text.find("    braking_fraction: 0.25"), std::string::npos) << "the shipped file's limiter";
  text.replace(text.find("    braking_fraction: 0.25"), std::string("    braking_fraction: 0.25").size(),
               "    braking_fraction: 0.1");
  const server::ServerConfig tight = server::load_config_from_string(text, path, OTOLITH_SOURCE_DIR "/config");
  ASSERT_DOUBLE_EQ(tight.context.limiter.braking_fraction, 0.1);
  EXPECT_GT(limiter_samples(tight, "mpc:braking_segments=0"), 0);  // (the premise: the shipped MPC is braked at 0.1)
  EXPECT_EQ(limiter_samples(tight, "mpc"), 0);
}

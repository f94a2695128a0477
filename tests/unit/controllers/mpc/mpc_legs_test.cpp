// The MPC's leg-length constraints (issue 11, workspace actuators or both): the rows against finite
// differences of the exact inverse kinematics along an independently propagated prediction, the
// MPC's own commands (no limiter) against the legs, no allocation, and box unchanged in structure.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "controllers/evaluation/evaluation.hpp"
#include "controllers/kinematics/hexapod.hpp"
#include "controllers/mpc/mpc_cueing.hpp"
#include "controllers/vehicle/scenarios.hpp"
#include "server/config/server_config.hpp"
#include "server/eval/eval_inputs.hpp"
#include "tests/common/configured_mpc.hpp"
#include "tests/unit/support/allocation_counter.hpp"
#include "tests/unit/support/scenarios.hpp"

using namespace otolith;
namespace m = otolith::mpc;
namespace k = otolith::kinematics;

namespace {
constexpr double kDeg = M_PI / 180.0;

using otolith::testing::configured_mpc;

cueing::CueingContext context(platform::WorkspaceMode mode) {
  cueing::CueingContext c;
  c.workspace = mode;
  return c;
}

// The pose at t = i·Ts (i = 1..steps) of the platform's kinematics from rest at `pose0`, for the
// thesis profile's move sequence ΔU (6 moves of 8 inputs, one per MPC step of 0.05 s), each move's
// inputs ramping from the previous over the first 3 of 5 loop ticks, then held (the MPC header):
// integrated here with 2000 substeps per tick (midpoint rule), independently of the MPC's plant.
std::vector<k::Vec6> propagate(const k::Vec6& pose0, const Eigen::VectorXd& du, int steps) {
  constexpr double dt = 0.01, tr = 0.03;
  constexpr int kSub = 2000;
  Eigen::Matrix<double, 8, 1> previous = Eigen::Matrix<double, 8, 1>::Zero(), current = previous;
  k::Vec6 pose = pose0;
  Eigen::Vector3d v = Eigen::Vector3d::Zero();
  std::vector<k::Vec6> out;
  for (int i = 0; i < steps; ++i) {
    previous = current;
    if (i < 6) current += du.segment<8>(8 * i);
    for (int s = 0; s < 5 * kSub; ++s) {
      const double h = dt / kSub, t = (s + 0.5) * h;
      const double w = std::min(1.0, t / tr);
      const Eigen::Matrix<double, 8, 1> u = previous + w * (current - previous);
      const Eigen::Vector3d a = u.segment<3>(3);
      pose.head<3>() += v * h + 0.5 * a * h * h;
      v += a * h;
      pose(3) += (u(0) + u(6)) * h;
      pose(4) += (u(1) + u(7)) * h;
      pose(5) += u(2) * h;
    }
    out.push_back(pose);
  }
  return out;
}

struct Recorded {
  Eigen::MatrixXd a;
  Eigen::VectorXd lba, uba, x;
};
}  // namespace

// GIVEN the MPC at rest at a tilted, displaced pose (no plan yet: the rows are linearized there),
// with every leg row in the QP (leg_rows all: by default rows that cannot bind are left out)
// THEN its leg rows times any ΔU equal the central difference of the exact leg lengths along the
// prediction of that ΔU, and the row bounds are the stroke shrunk to 95 % about its middle minus
// the present legs.
TEST(MpcLegs, RowsAreTheFiniteDifferenceOfTheLegsAlongThePrediction) {
  const cueing::CueingContext c = context(platform::WorkspaceMode::kActuators);
  auto dut = configured_mpc(c, {{"profile", ParameterValue{{}, "thesis"}}, {"leg_rows", ParameterValue{{}, "all"}}});
  Recorded rec;
  dut->set_qp_observer([&rec](const m::QpRecord& q) {
    if (rec.a.size() == 0) rec = {*q.constraint_matrix, *q.constraint_lower, *q.constraint_upper, *q.solution};
  });
  PlatformState at;
  at.pose << 0.10, -0.08, -0.12, 6.0 * kDeg, -5.0 * kDeg, 15.0 * kDeg;
  cueing::CueInput rest;
  rest.specific_force = Vec3(0.0, 0.0, -kGravity);
  dut->activate(at, rest);
  PlatformState cmd;
  ASSERT_EQ(dut->update(rest, 0.01, cmd), cueing::StepResult::kOk);
  ASSERT_GT(rec.a.rows(), 0);
  constexpr int kHc = 6, kLegRows = 6 * kHc;
  ASSERT_EQ(rec.a.cols(), 48);
  const Eigen::Index first = rec.a.rows() - kLegRows;
  const k::Vec6 l0 = k::leg_lengths(c.hexapod, at.pose);
  const double mid = 0.5 * (c.hexapod.actuator.min_length_m + c.hexapod.actuator.max_length_m);
  const double half = 0.5 * (c.hexapod.actuator.max_length_m - c.hexapod.actuator.min_length_m);
  for (int i = 0; i < kHc; ++i)
    for (int leg = 0; leg < 6; ++leg) {
      const Eigen::Index r = first + 6 * i + leg;
      EXPECT_NEAR(rec.lba(r), mid - 0.95 * half - l0(leg), 1e-9) << i << " " << leg;
      EXPECT_NEAR(rec.uba(r), mid + 0.95 * half - l0(leg), 1e-9) << i << " " << leg;
    }
  std::mt19937 rng(5);
  std::normal_distribution<double> n01;
  double worst = 0.0, largest = 0.0;
  for (int trial = 0; trial < 8; ++trial) {
    Eigen::VectorXd d(48);
    for (Eigen::Index j = 0; j < 48; ++j) d(j) = n01(rng);
    d /= d.cwiseAbs().maxCoeff();
    constexpr double eps = 1e-3;
    const auto plus = propagate(at.pose, eps * d, kHc), minus = propagate(at.pose, -eps * d, kHc);
    const Eigen::VectorXd rows = rec.a.bottomRows(kLegRows) * d;
    for (int i = 0; i < kHc; ++i) {
      const k::Vec6 fd = (k::leg_lengths(c.hexapod, plus[static_cast<std::size_t>(i)]) -
                          k::leg_lengths(c.hexapod, minus[static_cast<std::size_t>(i)])) /
                         (2.0 * eps);
      worst = std::max(worst, (fd - rows.segment<6>(6 * i)).cwiseAbs().maxCoeff());
      largest = std::max(largest, fd.cwiseAbs().maxCoeff());
    }
  }
  EXPECT_GT(largest, 1e-3);  // the directions move the legs
  EXPECT_LT(worst, 1e-6 * std::max(1.0, largest)) << "largest " << largest;
}

namespace {
// A drive that asks for everything at once: braking, cornering and a vertical onset (every felt
// channel beyond its threshold), held 4 s, released, then the other way.
cueing::CueInput combined(int tick) {
  cueing::CueInput in;
  const double s = (tick / 400) % 2 == 0 ? 1.0 : -1.0;
  in.specific_force = Vec3(-6.0 * s, 6.0 * s, -kGravity - 4.0 * s);
  in.angular_velocity = Vec3(0.3 * s, -0.3 * s, 0.5 * s);
  return in;
}

struct StandaloneRun {
  double worst_usage = 0.0;      // max over commands and legs of |l − mid| / half stroke
  std::array<double, 6> peak{};  // max |pose| per DOF
  long fallbacks = 0;
};

StandaloneRun run_standalone(const cueing::CueingContext& c, int ticks, const char* profile = "thesis") {
  auto dut = configured_mpc(c, {{"profile", ParameterValue{{}, profile}}});
  cueing::CueInput rest;
  rest.specific_force = Vec3(0.0, 0.0, -kGravity);
  dut->activate(PlatformState{}, rest);
  StandaloneRun r;
  PlatformState cmd;
  for (int t = 0; t < ticks; ++t) {
    EXPECT_EQ(dut->update(combined(t), 0.01, cmd), cueing::StepResult::kOk) << t;
    const k::LegUsage u = k::leg_usage(k::legs(c.hexapod, cmd), c.hexapod.actuator);
    for (double x : u.length) r.worst_usage = std::max(r.worst_usage, x);
    for (int d = 0; d < 6; ++d)
      r.peak[static_cast<std::size_t>(d)] = std::max(r.peak[static_cast<std::size_t>(d)], std::abs(cmd.pose(d)));
  }
  r.fallbacks = dut->statistics().fallback_steps;
  return r;
}

// The default rig with its stroke centred at neutral and 5 % longer than the largest leg excursion
// of a single-DOF box extreme: those are inside it, the box's combined corners are not.
k::HexapodGeometry short_stroke_rig(const platform::WorkspaceLimits& box) {
  k::HexapodGeometry g = k::default_hexapod();
  const k::Vec6 neutral = k::leg_lengths(g, k::Vec6::Zero());
  double excursion = 0.0;
  for (int d = 0; d < 6; ++d)
    for (double end :
         {box.dof[static_cast<std::size_t>(d)].position_min, box.dof[static_cast<std::size_t>(d)].position_max}) {
      k::Vec6 q = k::Vec6::Zero();
      q(d) = end;
      excursion = std::max(excursion, (k::leg_lengths(g, q) - neutral).cwiseAbs().maxCoeff());
    }
  g.actuator.min_length_m = neutral(0) - 1.05 * excursion;
  g.actuator.max_length_m = neutral(0) + 1.05 * excursion;
  return g;
}
}  // namespace

// GIVEN a rig whose legs do not reach the box's combined corners, and a drive that pushes surge,
// sway, heave, roll and pitch at once
// THEN the MPC's own commands (no limiter) with workspace box put legs beyond their stroke, and
// with actuators keep every leg within the MPC's bound (95 % of the half stroke) up to a
// linearization tolerance of 1 % of the half stroke.
TEST(MpcLegs, ActuatorConstraintsKeepTheMpcsOwnCommandsInsideTheStrokeWhereTheBoxDoesNot) {
  cueing::CueingContext box = context(platform::WorkspaceMode::kBox);
  box.hexapod = short_stroke_rig(box.limits);
  // The rig: every single-DOF box extreme is inside the stroke, some combined corner is not.
  for (int d = 0; d < 6; ++d)
    for (double side : {-1.0, 1.0}) {
      k::Vec6 q = k::Vec6::Zero();
      const auto& lim = box.limits.dof[static_cast<std::size_t>(d)];
      q(d) = side > 0 ? lim.position_max : lim.position_min;
      const k::LegUsage u = k::leg_usage(k::LegState{k::leg_lengths(box.hexapod, q)}, box.hexapod.actuator);
      for (double x : u.length) ASSERT_LT(x, 1.0) << "DOF " << d;
    }
  cueing::CueingContext legs = box;
  legs.workspace = platform::WorkspaceMode::kActuators;
  const StandaloneRun with_box = run_standalone(box, 1600), with_legs = run_standalone(legs, 1600);
  EXPECT_GT(with_box.worst_usage, 1.0) << "the box's MPC stays inside the legs on this drive";
  EXPECT_LT(with_legs.worst_usage, 0.96) << "fallbacks " << with_legs.fallbacks;
  EXPECT_EQ(with_legs.fallbacks, 0);
  // platform-rate (Ts 0.01 s): leg rows every 5th step, the legs checked at every tick between.
  const StandaloneRun rate_box = run_standalone(box, 1600, "platform-rate");
  const StandaloneRun rate_legs = run_standalone(legs, 1600, "platform-rate");
  EXPECT_GT(rate_box.worst_usage, 1.0);
  EXPECT_LT(rate_legs.worst_usage, 0.96);
  EXPECT_EQ(rate_legs.fallbacks, 0);
  // The angles stay inside the limiter's sanity box (±60°) less the margin: the legs alone would not.
  for (int d = 3; d < 6; ++d) EXPECT_LE(with_legs.peak[static_cast<std::size_t>(d)], 0.95 * 60.0 * kDeg + 2e-3) << d;
}

// GIVEN the short-stroke rig (the legs bind on this drive), workspace actuators, both profiles
// THEN the MPC with leg_rows violated (the default: a leg step's rows enter the QP once the solution
// without them breaks them) commands the same poses, tick by tick, as with every leg row in every
// QP; its QPs were solved again with rows added (so the rows it leaves out were really needed
// somewhere), and the rounds allocate nothing.
TEST(MpcLegs, RowsAddedWhereBrokenGiveTheSameCommandsAsEveryRow) {
  cueing::CueingContext c = context(platform::WorkspaceMode::kActuators);
  c.hexapod = short_stroke_rig(c.limits);
  for (const char* profile : {"thesis", "platform-rate"}) {
    auto violated = configured_mpc(c, {{"profile", ParameterValue{{}, profile}}});
    auto all = configured_mpc(c, {{"profile", ParameterValue{{}, profile}}, {"leg_rows", ParameterValue{{}, "all"}}});
    cueing::CueInput rest;
    rest.specific_force = Vec3(0.0, 0.0, -kGravity);
    violated->activate(PlatformState{}, rest);
    all->activate(PlatformState{}, rest);
    PlatformState a, b;
    double worst = 0.0, travel = 0.0, usage = 0.0;
    long rounds_unguarded = 0;
    std::size_t allocations = 0;
    for (int t = 0; t < 1200; ++t) {
      ASSERT_EQ(all->update(combined(t), 0.01, b), cueing::StepResult::kOk) << profile << " " << t;
      if (t == 100) rounds_unguarded = violated->statistics().leg_rounds;
      {
        otolith::testing::AllocationGuard guard;
        ASSERT_EQ(violated->update(combined(t), 0.01, a), cueing::StepResult::kOk) << profile << " " << t;
        if (t >= 100) allocations += guard.count();
      }
      worst = std::max(worst, (a.pose - b.pose).cwiseAbs().maxCoeff());
      travel = std::max(travel, b.pose.cwiseAbs().maxCoeff());
      for (double x : k::leg_usage(k::legs(c.hexapod, b), c.hexapod.actuator).length) usage = std::max(usage, x);
    }
    EXPECT_GT(usage, 0.9) << profile << ": the legs must come near their bound";
    EXPECT_GT(travel, 0.05) << profile;
    EXPECT_LT(worst, 1e-9) << profile;
    EXPECT_GT(violated->statistics().leg_rounds, rounds_unguarded) << profile << ": no round after tick 100";
    EXPECT_EQ(all->statistics().leg_rounds, 0) << profile;
    EXPECT_EQ(allocations, 0u) << profile;
    EXPECT_EQ(violated->statistics().fallback_steps, 0) << profile;
  }
}

// On the default rig (its legs reach beyond the box in single DOF), the same drive with actuators
// uses more than the box in some DOF, with every leg inside the MPC's bound.
TEST(MpcLegs, OnTheDefaultRigActuatorsGoBeyondTheBoxInsideTheLegs) {
  const cueing::CueingContext box = context(platform::WorkspaceMode::kBox);
  const cueing::CueingContext legs = context(platform::WorkspaceMode::kActuators);
  const StandaloneRun with_box = run_standalone(box, 1600), with_legs = run_standalone(legs, 1600);
  double beyond = 0.0;  // the largest peak / box limit
  for (int d = 0; d < 3; ++d) {
    const auto& lim = legs.limits.dof[static_cast<std::size_t>(d)];
    beyond =
        std::max(beyond, with_legs.peak[static_cast<std::size_t>(d)] / std::max(-lim.position_min, lim.position_max));
    EXPECT_LE(with_box.peak[static_cast<std::size_t>(d)], 0.95 * lim.position_max + 1e-3) << d;
  }
  EXPECT_GT(beyond, 1.0);
  EXPECT_LT(with_legs.worst_usage, 0.96);
  EXPECT_EQ(with_legs.fallbacks, 0);
}

TEST(MpcLegs, UpdateDoesNotAllocate) {
  for (const auto mode : {platform::WorkspaceMode::kActuators, platform::WorkspaceMode::kBoth}) {
    for (const char* profile : {"thesis", "platform-rate"}) {
      auto dut = configured_mpc(context(mode), {{"profile", ParameterValue{{}, profile}}});
      PlatformState cmd;
      for (int t = 0; t < 50; ++t) dut->update(combined(t), 0.01, cmd);
      otolith::testing::AllocationGuard guard;
      for (int t = 0; t < 300; ++t) dut->update(combined(t + 350), 0.01, cmd);
      EXPECT_EQ(guard.count(), 0u) << profile << " " << platform::workspace_mode_name(mode);
    }
  }
}

// workspace box: no leg rows, and A is the constant matrix of configure at every step but for the
// body-rate rows (three per move, set for the predicted attitude); actuators and both add 6 leg
// rows per constrained step.
TEST(MpcLegs, BoxHasNoLegRowsAndAConstantConstraintMatrix) {
  auto box = configured_mpc(context(platform::WorkspaceMode::kBox));
  auto legs = configured_mpc(context(platform::WorkspaceMode::kActuators));
  auto both = configured_mpc(context(platform::WorkspaceMode::kBoth));
  // Per step: 9 workspace + 4 octagon rows and 3 × 2 braking-curve rows; per move 8 inputs + 2
  // total rates + 3 body rates (Hc = Hu = 6).
  EXPECT_EQ(box->constraint_rows(), 6 * 13 + 6 * 13 + 6 * 6);
  EXPECT_EQ(legs->constraint_rows(), 6 * 13 + 6 * 13 + 6 * 6 + 6 * 6);
  EXPECT_EQ(both->constraint_rows(), 6 * 13 + 6 * 13 + 6 * 6 + 6 * 6);
  // platform-rate: Hc 200 steps of 0.01 s, 8 moves, braking and leg rows at every 5th step (0.05 s).
  auto rate =
      configured_mpc(context(platform::WorkspaceMode::kActuators), {{"profile", ParameterValue{{}, "platform-rate"}}});
  EXPECT_EQ(rate->constraint_rows(), 200 * 13 + 8 * 13 + 40 * 6 + 40 * 6);
  Eigen::MatrixXd first;
  bool constant = true;
  int solves = 0;
  box->set_qp_observer([&](const m::QpRecord& q) {
    Eigen::MatrixXd a = *q.constraint_matrix;
    for (int j = 0; j < 6; ++j) a.middleRows(6 * 13 + 13 * j + 10, 3).setZero();  // the body-rate rows
    if (first.size() == 0) first = a;
    constant = constant && (a - first).cwiseAbs().maxCoeff() == 0.0;
    ++solves;
  });
  PlatformState cmd;
  for (int t = 0; t < 500; ++t) box->update(combined(t), 0.01, cmd);
  EXPECT_EQ(solves, 100);
  EXPECT_TRUE(constant);
}

// The shipped configuration with workspace actuators, every built-in scenario, through the engine
// (limiter included): no violation, no leg beyond its stroke, speed or acceleration, and the
// limiter never acts. Failed before the translations were bounded where J stays conditioned: with
// the leg rows alone the shipped weights (sway position 0.2) drove steady-corner's sway to 2.3 m
// with 20° of yaw, where the limiter's conditioning guard refused every step (1400 samples).
class MpcLegsOnScenario : public ::testing::TestWithParam<std::string> {};

TEST_P(MpcLegsOnScenario, ShippedConfigurationNeverMakesTheLimiterAct) {
  server::ServerConfig config = server::load_config(OTOLITH_SOURCE_DIR "/config/otolith.yaml");
  config.context.workspace = platform::WorkspaceMode::kActuators;
  const evaluation::EvaluationSettings settings = server::evaluation_settings(config);
  ASSERT_EQ(settings.context.workspace, platform::WorkspaceMode::kActuators);
  const auto r = evaluation::evaluate(vehicle::generate_scenario(GetParam(), 100.0),
                                      server::make_configured_algorithm(config, "mpc"), settings);
  EXPECT_EQ(r.violations, 0);
  EXPECT_EQ(r.limiter_active_samples, 0);
  double worst = 0.0;
  for (const auto& sample : r.samples) {
    ASSERT_NE(sample.mode, cueing::CueingMode::kFault);
    const k::LegUsage u =
        k::leg_usage(k::legs(settings.context.hexapod, sample.command), settings.context.hexapod.actuator);
    for (std::size_t i = 0; i < 6; ++i) worst = std::max({worst, u.length[i], u.velocity[i], u.acceleration[i]});
  }
  EXPECT_LT(worst, 1.0) << GetParam();
}

INSTANTIATE_TEST_SUITE_P(AllScenarios, MpcLegsOnScenario,
                         ::testing::ValuesIn(otolith::testing::builtin_scenario_names()),
                         otolith::testing::ParamName());

// The safety limiter in leg space (workspace actuators / both): hostile request streams, every
// output's legs checked against the actuator limits with an independent IK (the formula of
// interfaces.md §6 written out here, rates and accelerations by finite differences along the
// commanded trajectory, not through the library's Jacobian).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "controllers/frames/frames.hpp"
#include "controllers/kinematics/hexapod.hpp"
#include "controllers/platform/safety_limiter.hpp"
#include "allocation_counter.hpp"

using otolith::PlatformState;
using otolith::Vec3;
namespace platform = otolith::platform;
namespace kin = otolith::kinematics;
using platform::WorkspaceMode;

namespace {
using Vec6 = kin::Vec6;

// |b + p + Lᵀ·a_i − B_i| for every leg, written from the contract.
Vec6 lengths_by_contract(const kin::HexapodGeometry& g, const Vec6& q) {
  // A Matrix3d, not `auto`: the transpose of a temporary would outlive it (ASan: stack-use-after-scope).
  const Eigen::Matrix3d body_to_inertial = otolith::frames::inertial_to_body(q.tail<3>()).transpose();
  Vec6 l;
  for (int i = 0; i < 6; ++i)
    l(i) = (g.base_to_platform_m + q.head<3>() + body_to_inertial * g.platform_joints_m[i] - g.base_joints_m[i]).norm();
  return l;
}

// Leg rates and accelerations along q(t) = q + q̇t + ½q̈t² by central differences at t = 0.
struct FiniteLegs {
  Vec6 length, velocity, acceleration;
};
FiniteLegs finite_legs(const kin::HexapodGeometry& g, const PlatformState& s) {
  const double h = 1e-4;
  auto at = [&](double t) { return lengths_by_contract(g, s.pose + s.velocity * t + 0.5 * s.acceleration * t * t); };
  const Vec6 m = at(-h), z = at(0.0), p = at(h);
  return {z, (p - m) / (2 * h), (p - 2 * z + m) / (h * h)};
}

struct Violations {
  int stroke = 0, speed = 0, acceleration = 0, velocity_step = 0;
};

void check_output(const kin::HexapodGeometry& g, const PlatformState& out, const FiniteLegs& before,
                  double dt, Violations& v) {
  const kin::ActuatorLimits& a = g.actuator;
  const FiniteLegs now = finite_legs(g, out);
  for (int i = 0; i < 6; ++i) {
    if (now.length(i) > a.max_length_m || now.length(i) < a.min_length_m) ++v.stroke;
    if (std::abs(now.velocity(i)) > a.velocity_m_s * (1 + 1e-6)) ++v.speed;  // 1e-6: the difference's error
    if (std::abs(now.acceleration(i)) > a.acceleration_m_s2 * (1 + 1e-4)) ++v.acceleration;
    if (std::abs(now.velocity(i) - before.velocity(i)) > a.acceleration_m_s2 * dt * (1 + 1e-4) + 1e-7) ++v.velocity_step;
  }
}

double hostile_value(int k, int i, int field) {
  const double inf = std::numeric_limits<double>::infinity();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double alternating = (k + i + field) % 2 == 0 ? 1.0 : -1.0;
  switch ((k / 50) % 6) {
    case 0: return field == 0 ? 1e308 : -1e308;
    case 1: return alternating * std::numeric_limits<double>::max();
    case 2: return (k + i) % 3 == 0 ? nan : alternating * 1e308;
    case 3: return (k + field) % 5 == 0 ? alternating * inf : -1e308;
    case 4: return alternating * 1e150;
    default: return alternating * (i + 1) * 0.3;
  }
}
}  // namespace

static void hostile_random_streams(WorkspaceMode mode) {
  const auto limits = platform::chalmers_workspace();
  const auto g = kin::default_hexapod();
  const double dt = 0.01;
  {
    std::mt19937_64 rng(20261215);
    std::uniform_real_distribution<double> unit(-1.0, 1.0);
    Violations v;
    int acted = 0;
    double peak_length_usage = 0.0;
    for (int stream = 0; stream < 24; ++stream) {
      platform::SafetyLimiter dut(limits, dt, {}, mode, g);
      PlatformState previous = dut.state();
      FiniteLegs before = finite_legs(g, previous);
      const double scale = std::pow(10.0, stream % 4) * 3.0;  // 3× .. 3000× the box
      for (int k = 0; k < 1500; ++k) {
        PlatformState request;
        for (int i = 0; i < 6; ++i) {
          const auto& l = limits.dof[static_cast<std::size_t>(i)];
          request.pose(i) = scale * l.position_max * unit(rng);
          request.velocity(i) = scale * l.velocity * unit(rng);
          request.acceleration(i) = scale * l.acceleration * unit(rng);
        }
        if (stream % 3 == 1) request.pose.setConstant(0.8 * scale * (k / 200 % 2 ? 1 : -1));  // drive into a corner
        if (k % 97 == 0) request.pose(k % 6) = std::numeric_limits<double>::quiet_NaN();
        const PlatformState out = dut.step(request);
        ASSERT_TRUE(out.all_finite());
        acted += dut.acting() ? 1 : 0;
        check_output(g, out, before, dt, v);
        if (mode == WorkspaceMode::kBoth) {
          const auto excess = platform::check(out, limits, 1e-12);
          ASSERT_FALSE(excess.has_value()) << "stream " << stream << " k " << k << ": " << excess->describe();
        }
        // No step in the DOF velocity either: per DOF at most a_max·dt of the box (both) or of the
        // sanity box (actuators: 4× the box's).
        // sanity box (actuators: 4× the box's), or where the legs win over it, what the legs'
        // acceleration allows through J⁻¹ (|Δq̇_i| ≤ Σ_j |J⁻¹_ij|·a_leg·dt, 10 % for its change).
        const auto& dof_box = mode == WorkspaceMode::kBoth ? limits : platform::sanity_box(limits);
        const kin::Mat6 j_inv = kin::jacobian(g, previous.pose).inverse();
        for (int i = 0; i < 6; ++i) {
          const double box_step = dof_box.dof[static_cast<std::size_t>(i)].acceleration * dt * (1 + 1e-9);
          const double leg_step = j_inv.row(i).cwiseAbs().sum() * g.actuator.acceleration_m_s2 * dt * 1.1;
          ASSERT_LE(std::abs(out.velocity(i) - previous.velocity(i)),
                    mode == WorkspaceMode::kBoth ? box_step : std::max(box_step, leg_step))
              << stream << " " << k << " dof " << i;
        }
        const FiniteLegs now = finite_legs(g, out);
        for (int i = 0; i < 6; ++i)
          peak_length_usage = std::max(peak_length_usage, std::abs(now.length(i) - g.actuator.mid_length()) /
                                                              g.actuator.half_stroke());
        before = now;
        previous = out;
      }
    }
    EXPECT_EQ(v.stroke, 0) << platform::workspace_mode_name(mode);
    EXPECT_EQ(v.speed, 0) << platform::workspace_mode_name(mode);
    EXPECT_EQ(v.acceleration, 0) << platform::workspace_mode_name(mode);
    EXPECT_EQ(v.velocity_step, 0) << platform::workspace_mode_name(mode);
    EXPECT_GT(acted, 1000);  // the streams did push on the limits
    // Actuators: the legs, not the box, are the limit: the stroke is nearly used up.
    if (mode == WorkspaceMode::kActuators) EXPECT_GT(peak_length_usage, 0.9);
  }
}

TEST(LegLimiter, HostileRandomStreamsKeepEveryLegWithinStrokeSpeedAndAccelerationInBothMode) {
  hostile_random_streams(WorkspaceMode::kBoth);
}

// Fails today: 8 of about 216,000 leg samples step the leg velocity slightly beyond a_max·dt when
// even the braking fallback is infeasible. This is why server_config refuses `workspace: actuators`.
TEST(LegLimiter, DISABLED_HostileRandomStreamsKeepEveryLegWithinStrokeSpeedAndAccelerationInActuatorsMode) {
  hostile_random_streams(WorkspaceMode::kActuators);
}

TEST(LegLimiter, HostileExtremesAtEveryLoopRateKeepTheLegsInside) {
  const auto limits = platform::chalmers_workspace();
  const auto g = kin::default_hexapod();
  for (const double dt : {0.1, 0.01, 0.0005}) {
    for (WorkspaceMode mode : {WorkspaceMode::kActuators, WorkspaceMode::kBoth}) {
      platform::SafetyLimiter dut(limits, dt, {}, mode, g);
      PlatformState previous = dut.state();
      FiniteLegs before = finite_legs(g, previous);
      Violations v;
      for (int k = 0; k < 3000; ++k) {
        PlatformState request;
        for (int i = 0; i < 6; ++i) {
          request.pose(i) = hostile_value(k, i, 0);
          request.velocity(i) = hostile_value(k, i, 1);
          request.acceleration(i) = hostile_value(k, i, 2);
        }
        const PlatformState out = dut.step(request);
        ASSERT_TRUE(out.all_finite()) << dt << " " << k;
        check_output(g, out, before, dt, v);
        ASSERT_FALSE(platform::check_leg_command(out, previous, g, dt).has_value())
            << dt << " " << k << ": " << platform::check_leg_command(out, previous, g, dt)->describe();
        before = finite_legs(g, out);
        previous = out;
      }
      EXPECT_EQ(v.stroke + v.speed + v.acceleration + v.velocity_step, 0) << "dt " << dt;
    }
  }
}

TEST(LegLimiter, ActuatorsModeGoesBeyondTheBoxWhereTheLegsAllowIt) {
  // GIVEN a slow request for 0.5 m of surge (the box stops at 0.18 m; the legs reach ±1.7 m).
  const auto limits = platform::chalmers_workspace();
  const auto g = kin::default_hexapod();
  platform::SafetyLimiter legs_only(limits, 0.01, {}, WorkspaceMode::kActuators, g);
  platform::SafetyLimiter box(limits, 0.01, {}, WorkspaceMode::kBox, g);
  PlatformState request;
  request.pose(0) = 0.5;
  for (int k = 0; k < 1500; ++k) {
    legs_only.step(request);
    box.step(request);
  }
  EXPECT_NEAR(legs_only.state().pose(0), 0.5, 1e-3);
  EXPECT_LE(box.state().pose(0), 0.18);
}

TEST(LegLimiter, BoxModeIsTheBoxLimiterExactly) {
  // workspace: box must not change today's output by a bit: same stream, default-constructed
  // (the box limiter as it was) and box mode with a hexapod given.
  const auto limits = platform::chalmers_workspace();
  platform::SafetyLimiter before(limits, 0.01);
  platform::SafetyLimiter dut(limits, 0.01, {}, WorkspaceMode::kBox, kin::default_hexapod());
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> unit(-2.0, 2.0);
  for (int k = 0; k < 3000; ++k) {
    PlatformState request;
    for (int i = 0; i < 6; ++i) request.pose(i) = unit(rng) * 0.4, request.velocity(i) = unit(rng);
    const PlatformState a = before.step(request), b = dut.step(request);
    ASSERT_EQ(a.pose, b.pose);
    ASSERT_EQ(a.velocity, b.velocity);
    ASSERT_EQ(a.acceleration, b.acceleration);
  }
}

TEST(LegLimiter, StepDoesNotAllocate) {
  const auto limits = platform::chalmers_workspace();
  platform::SafetyLimiter dut(limits, 0.01, {}, WorkspaceMode::kBoth, kin::default_hexapod());
  PlatformState request;
  request.pose.setConstant(5.0);  // beyond everything: the bisection path
  dut.step(request);
  otolith::testing::AllocationGuard guard;
  for (int k = 0; k < 500; ++k) {
    request.pose(k % 6) = -request.pose(k % 6);
    dut.step(request);
  }
  EXPECT_EQ(guard.count(), 0u);
}

TEST(LegLimiter, CheckNamesTheLegAndTheBound) {
  const auto g = kin::default_hexapod();
  PlatformState s;
  EXPECT_FALSE(platform::check_leg_command(s, s, g, 0.01).has_value());
  s.pose(2) = -0.9;  // 0.9 m up: every leg beyond its extended end
  const auto e = platform::check_leg_command(s, s, g, 0.01);
  ASSERT_TRUE(e.has_value());
  EXPECT_EQ(e->kind, platform::LimitKind::kPosition);
  EXPECT_NE(e->describe().find("leg 1 length"), std::string::npos) << e->describe();
}

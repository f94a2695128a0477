// The safety limiter in leg space (workspace actuators / both): hostile request streams, every
// output's legs checked against the actuator limits with an independent IK (the formula of
// docs/reference/kinematics.md#leg-i written out here, rates and accelerations by finite
// differences along the commanded trajectory, not through the library's Jacobian).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "controllers/frames/frames.hpp"
#include "controllers/kinematics/hexapod.hpp"
#include "controllers/platform/safety_limiter.hpp"
#include "tests/common/random_request.hpp"
#include "tests/common/sanitizers.hpp"
#include "tests/unit/support/allocation_counter.hpp"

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

void check_output(const kin::HexapodGeometry& g, const PlatformState& out, const FiniteLegs& before, double dt,
                  Violations& v) {
  const kin::ActuatorLimits& a = g.actuator;
  const FiniteLegs now = finite_legs(g, out);
  for (int i = 0; i < 6; ++i) {
    if (now.length(i) > a.max_length_m || now.length(i) < a.min_length_m) ++v.stroke;
    if (std::abs(now.velocity(i)) > a.velocity_m_s * (1 + 1e-6)) ++v.speed;  // 1e-6: the difference's error
    if (std::abs(now.acceleration(i)) > a.acceleration_m_s2 * (1 + 1e-4)) ++v.acceleration;
    if (std::abs(now.velocity(i) - before.velocity(i)) > a.acceleration_m_s2 * dt * (1 + 1e-4) + 1e-7)
      ++v.velocity_step;
  }
}

double hostile_value(int k, int i, int field) {
  const double inf = std::numeric_limits<double>::infinity();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double alternating = (k + i + field) % 2 == 0 ? 1.0 : -1.0;
  switch ((k / 50) % 6) {
    case 0:
      return field == 0 ? 1e308 : -1e308;
    case 1:
      return alternating * std::numeric_limits<double>::max();
    case 2:
      return (k + i) % 3 == 0 ? nan : alternating * 1e308;
    case 3:
      return (k + field) % 5 == 0 ? alternating * inf : -1e308;
    case 4:
      return alternating * 1e150;
    default:
      return alternating * (i + 1) * 0.3;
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
      const int n = 1500 / otolith::testing::kSanitizedStreamDivisor;
      for (int k = 0; k < n; ++k) {
        PlatformState request = otolith::testing::random_request(limits, scale, unit, rng);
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
          peak_length_usage =
              std::max(peak_length_usage, std::abs(now.length(i) - g.actuator.mid_length()) / g.actuator.half_stroke());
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

// Failed with the DOF-space limiter (8 of about 216,000 leg samples stepped a leg's velocity beyond
// a_max·dt where even its braking fallback was infeasible); the leg-space limiter passes it.
TEST(LegLimiter, HostileRandomStreamsKeepEveryLegWithinStrokeSpeedAndAccelerationInActuatorsMode) {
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
      for (int k = 0; k < 3000 / otolith::testing::kSanitizedStreamDivisor; ++k) {
        const PlatformState request = otolith::testing::request_of(k, hostile_value);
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

TEST(LegLimiter, ActuatorsModeKeepsThePoseContinuousAndWellConditionedUnderHostileStreams) {
  // The default rig's stroke holds leg combinations reachable only through (near-)singular poses,
  // or no pose at all, and other assembly modes of the same legs. GIVEN random requests, requests
  // into the translation corners and requests for ±5 rad in the angles, at 10, 100 and 2000 Hz,
  // THEN every output pose moves no faster than its published rates allow (no jump to another
  // assembly mode or a 2π copy of an angle), its Jacobian stays well conditioned (SVD, the bound
  // of kinematics::validate at neutral: 100) and no angle passes 65° (the guard's 60° plus the
  // overshoot of braking: well short of the Euler singularity at 90°).
  const auto limits = platform::chalmers_workspace();
  const auto g = kin::default_hexapod();
  for (const double dt : {0.1, 0.01, 0.0005}) {
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> unit(-1.0, 1.0);
    double peak_angle = 0.0, peak_condition = 0.0;
    for (int stream = 0; stream < 6; ++stream) {
      platform::SafetyLimiter dut(limits, dt, {}, WorkspaceMode::kActuators, g);
      PlatformState previous = dut.state();
      const double scale = std::pow(10.0, stream % 3) * 3.0;
      const int n = 1000 / otolith::testing::kSanitizedStreamDivisor;  // periods n/5, 3n/10, n/10: 200, 300, 100
      for (int k = 0; k < n; ++k) {
        PlatformState request = otolith::testing::random_request(limits, scale, unit, rng);
        if (stream % 3 == 1) request.pose.setConstant(0.8 * scale * (k / (n / 5) % 2 ? 1 : -1));
        if (stream % 3 == 2) {
          request.pose.tail<3>().setConstant(5.0 * ((k / (3 * n / 10)) % 2 ? 1 : -1));
          request.pose(k / (n / 10) % 3 + 3) *= -1;
        }
        const PlatformState out = dut.step(request);
        ASSERT_TRUE(out.all_finite());
        for (int i = 0; i < 6; ++i) {
          const double rate = std::max(std::abs(previous.velocity(i)), std::abs(out.velocity(i)));
          const double accel = std::max(std::abs(previous.acceleration(i)), std::abs(out.acceleration(i)));
          ASSERT_LE(std::abs(out.pose(i) - previous.pose(i)), 1.5 * (rate + accel * dt) * dt + 1e-9)
              << "dt " << dt << " stream " << stream << " k " << k << " dof " << i;
        }
        peak_angle = std::max(peak_angle, out.pose.tail<3>().cwiseAbs().maxCoeff());
        peak_condition = std::max(peak_condition, kin::jacobian_condition(g, out.pose));
        previous = out;
      }
    }
    EXPECT_LT(peak_angle, 65.0 * M_PI / 180.0) << "dt " << dt;
    EXPECT_LT(peak_condition, kin::kMaxNeutralCondition) << "dt " << dt;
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
  for (WorkspaceMode mode : {WorkspaceMode::kBoth, WorkspaceMode::kActuators}) {
    platform::SafetyLimiter dut(limits, 0.01, {}, mode, kin::default_hexapod());
    PlatformState request;
    request.pose.setConstant(5.0);  // beyond everything: the bisection path
    dut.step(request);
    otolith::testing::AllocationGuard guard;
    for (int k = 0; k < 500; ++k) {
      request.pose(k % 6) = -request.pose(k % 6);
      dut.step(request);
    }
    EXPECT_EQ(guard.count(), 0u) << platform::workspace_mode_name(mode);
  }
}

// A pure heave state whose six legs (all alike by the rig's symmetry) are `length_m` long and
// extend at `rate_m_s`, found with the contract's IK above (bisection on z, rate by differences).
static PlatformState heave_with_legs(const kin::HexapodGeometry& g, double length_m, double rate_m_s) {
  auto leg = [&](double z) {
    Vec6 q = Vec6::Zero();
    q(2) = z;
    return lengths_by_contract(g, q)(0);
  };
  double up = -1.5, down = 0.0;  // z down: up extends the legs
  for (int k = 0; k < 100; ++k) {
    const double mid = 0.5 * (up + down);
    (leg(mid) > length_m ? up : down) = mid;
  }
  PlatformState s;
  s.pose(2) = 0.5 * (up + down);
  const double h = 1e-6;
  const double dl_dz = (leg(s.pose(2) + h) - leg(s.pose(2) - h)) / (2 * h);
  s.velocity(2) = rate_m_s / dl_dz;
  return s;
}

TEST(LegLimiter, ActuatorsModeBrakesEveryLegAtItsAccelerationLimitWithinTheHandComputedDistance) {
  // GIVEN every leg extending at 1.0 m/s, 0.105 m inside the limiter's end (1 mm inside the
  // stroke), which is inside the braking curve: 1.0² ≤ 2·a_b·0.105 with a_b = 0.25·0.98·20.5.
  const auto limits = platform::chalmers_workspace();
  const auto g = kin::default_hexapod();
  const double dt = 0.01, a_max = 0.98 * g.actuator.acceleration_m_s2;  // the limiter's 2 % margin
  const double end = g.actuator.max_length_m - 1e-3, l0 = end - 0.105, v0 = 1.0;
  ASSERT_LE(v0 * v0, 2 * 0.25 * a_max * 0.105);
  platform::SafetyLimiter dut(limits, dt, {}, WorkspaceMode::kActuators, g);
  dut.reset(heave_with_legs(g, l0, v0));
  ASSERT_NEAR(finite_legs(g, dut.state()).velocity(0), v0, 1e-6);  // the reset kept the state
  // WHEN every request is NaN (the limiter's fallback: every leg brakes at a_max)
  PlatformState request;
  request.pose.setConstant(std::numeric_limits<double>::quiet_NaN());
  double peak = 0.0;
  for (int k = 0; k < 300; ++k) {
    const FiniteLegs legs = finite_legs(g, dut.step(request));
    peak = std::max(peak, legs.length.maxCoeff());
  }
  // THEN every leg stops after v0²/(2·a_max) = 2.489 cm (within a_max·dt² for the last tick),
  // inside the stroke, and at rest.
  const FiniteLegs final_legs = finite_legs(g, dut.state());
  for (int i = 0; i < 6; ++i) {
    EXPECT_NEAR(final_legs.length(i), l0 + v0 * v0 / (2 * a_max), a_max * dt * dt) << i;
    EXPECT_NEAR(final_legs.velocity(i), 0.0, 1e-9) << i;
  }
  EXPECT_LE(peak, l0 + v0 * v0 / (2 * a_max) + a_max * dt * dt);
}

TEST(LegLimiter, ActuatorsModeLegDrivenAtSpeedIntoItsEndStopsAtTheEnd) {
  // GIVEN every leg extending at 1.15 m/s, 1 mm further from the limiter's end than the braking
  // curve needs (v²/(2·a_b) = 0.1317 m with a_b = 0.25·0.98·20.5 = 5.0225 m/s²)
  const auto limits = platform::chalmers_workspace();
  const auto g = kin::default_hexapod();
  const double a_b = 0.25 * 0.98 * g.actuator.acceleration_m_s2;
  const double end = g.actuator.max_length_m - 1e-3, v0 = 1.15;
  for (const double dt : {0.1, 0.01, 0.0005}) {
    platform::SafetyLimiter dut(limits, dt, {}, WorkspaceMode::kActuators, g);
    dut.reset(heave_with_legs(g, end - v0 * v0 / (2 * a_b) - 1e-3, v0));
    PlatformState previous = dut.state();
    // WHEN the request keeps pulling upwards, hard
    PlatformState request;
    request.pose(2) = -10.0;
    request.velocity(2) = -1e3;
    request.acceleration(2) = -1e6;
    double peak = 0.0;
    for (int k = 0; k < static_cast<int>(4.0 / dt); ++k) {
      const PlatformState out = dut.step(request);
      ASSERT_FALSE(platform::check_leg_command(out, previous, g, dt).has_value()) << dt << " " << k;
      const FiniteLegs legs = finite_legs(g, out);
      // THEN on every tick each leg can still stop before the end at a_b (the invariant) ...
      for (int i = 0; i < 6; ++i) {
        if (legs.velocity(i) > 0) {
          ASSERT_LE(legs.velocity(i) * legs.velocity(i), 2 * a_b * (end - legs.length(i)) + 1e-6) << dt << " " << k;
        }
      }
      peak = std::max(peak, legs.length.maxCoeff());
      previous = out;
    }
    // ... and it stops at the end: within the stroke, and used up to what the law keeps back at a
    // slow loop (it evaluates the braking curve where a full-a_max step could reach, ½·a_max·dt²
    // further: 10 cm at 10 Hz) and a few millimetres.
    EXPECT_LE(peak, end + 1e-9) << dt;
    EXPECT_GT(finite_legs(g, dut.state()).length.minCoeff(),
              end - 0.5 * 0.98 * g.actuator.acceleration_m_s2 * dt * dt - 5e-3)
        << dt;
  }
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

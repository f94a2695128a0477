// Workspace checks and the final safety limiter against hostile command streams.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "controllers/platform/safety_limiter.hpp"
#include "controllers/platform/workspace.hpp"
#include "tests/common/random_request.hpp"

using otolith::Dof;
using otolith::PlatformState;
namespace platform = otolith::platform;

TEST(Workspace, CheckNamesTheLimitAndTheExcess) {
  const auto limits = platform::chalmers_workspace();
  PlatformState s;
  EXPECT_FALSE(platform::check(s, limits).has_value());
  s.velocity(4) = 0.61;  // pitch rate beyond 30°/s = 0.5236 rad/s
  const auto excess = platform::check(s, limits);
  ASSERT_TRUE(excess.has_value());
  EXPECT_EQ(excess->dof, Dof::kPitch);
  EXPECT_EQ(excess->kind, platform::LimitKind::kVelocity);
  EXPECT_NEAR(excess->limit, 30 * M_PI / 180, 1e-12);
  EXPECT_NE(excess->describe().find("pitch velocity 0.61 rad/s exceeds"), std::string::npos) << excess->describe();
  // Pitch is asymmetric: +25° is allowed, −24° is not.
  PlatformState p;
  p.pose(4) = 24.9 * M_PI / 180;
  EXPECT_FALSE(platform::check(p, limits).has_value());
  p.pose(4) = -24.0 * M_PI / 180;
  EXPECT_TRUE(platform::check(p, limits).has_value());
}

TEST(Workspace, UsageIsAgainstTheBoundOnEachSide) {
  const auto limits = platform::chalmers_workspace();
  PlatformState s;
  s.pose(4) = -11.5 * M_PI / 180;  // half of −23°
  s.pose(0) = 0.09;                // half of 0.18 m
  const auto u = platform::usage(s, limits);
  EXPECT_NEAR(u.position[4], 0.5, 1e-12);
  EXPECT_NEAR(u.position[0], 0.5, 1e-12);
}

TEST(SafetyLimiter, FollowsAnInLimitTrajectoryWithoutActing) {
  // GIVEN a smooth sinusoidal trajectory at 60 % of every limit
  const double dt = 0.01, w = 1.3;
  const auto limits = platform::chalmers_workspace();
  auto trajectory = [&](double t) {
    PlatformState s;
    for (int i = 0; i < 6; ++i) {
      const auto& l = limits.dof[static_cast<std::size_t>(i)];
      const double amplitude = 0.6 * std::min({l.position_max, l.velocity / w, l.acceleration / (w * w)});
      s.pose(i) = amplitude * std::sin(w * t);
      s.velocity(i) = amplitude * w * std::cos(w * t);
      s.acceleration(i) = -amplitude * w * w * std::sin(w * t);
    }
    return s;
  };
  platform::SafetyLimiter dut(limits, dt);
  dut.reset(trajectory(0.0));
  for (int k = 1; k < 1000; ++k) {
    const PlatformState request = trajectory(k * dt);
    // WHEN it passes through THEN the limiter does not act and the output follows the request.
    const PlatformState& out = dut.step(request);
    ASSERT_FALSE(dut.acting()) << "k = " << k;
    ASSERT_LT((out.pose - request.pose).cwiseAbs().maxCoeff(), 1e-5) << "k = " << k;
    ASSERT_LT((out.velocity - request.velocity).cwiseAbs().maxCoeff(), 1e-4) << "k = " << k;
  }
}

TEST(SafetyLimiter, HostileRandomStreamsNeverLeaveTheLimitsOrStep) {
  const auto limits = platform::chalmers_workspace();
  const double dt = 0.01;
  std::mt19937_64 rng(20261213);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  for (int stream = 0; stream < 40; ++stream) {
    platform::SafetyLimiter dut(limits, dt);
    PlatformState previous = dut.state();
    const double scale = std::pow(10.0, stream % 5);  // up to 10^4 × the limits
    for (int k = 0; k < 2000; ++k) {
      PlatformState request = otolith::testing::random_request(limits, scale, unit, rng);
      if (k % 97 == 0) request.pose(k % 6) = nan;
      if (k % 131 == 0) request.acceleration(k % 6) = -inf;
      if (stream % 7 == 3 && k > 1000) request.pose.setConstant(limits.dof[0].position_max * 0.999 * scale);
      const PlatformState out = dut.step(request);
      ASSERT_TRUE(out.all_finite());
      const auto excess = platform::check(out, limits, 1e-12);
      ASSERT_FALSE(excess.has_value()) << "stream " << stream << " k " << k << ": " << excess->describe();
      for (int i = 0; i < 6; ++i) {
        const auto& l = limits.dof[static_cast<std::size_t>(i)];
        // No step: velocity changes by at most a_max·dt, position follows the velocity.
        ASSERT_LE(std::abs(out.velocity(i) - previous.velocity(i)), l.acceleration * dt * (1 + 1e-9));
        ASSERT_LE(std::abs(out.pose(i) - previous.pose(i)), (l.velocity + l.acceleration * dt) * dt * (1 + 1e-9));
      }
      previous = out;
    }
  }
}

TEST(SafetyLimiter, BrakesBeforeTheBoundWhenAskedToRunThroughIt) {
  // A request that accelerates surge towards +1 m forever: the limiter stops at 0.18 m.
  const auto limits = platform::chalmers_workspace();
  platform::SafetyLimiter dut(limits, 0.01);
  PlatformState request;
  double max_x = 0.0;
  for (int k = 0; k < 1000; ++k) {
    request.pose(0) = 1.0;
    request.velocity(0) = 1.0;
    request.acceleration(0) = 5.0;
    max_x = std::max(max_x, dut.step(request).pose(0));
  }
  EXPECT_LE(max_x, 0.18);
  EXPECT_GT(max_x, 0.17);  // and it does use the workspace
  EXPECT_NEAR(dut.state().velocity(0), 0.0, 1e-6);
}

// The braking curve's secants (what the MPC's and the oracle's rows use): under v = √(2·b·d) on
// [0, d_stop], on it at the nodes d_i = d_stop·(i/m)², and not below v_max beyond d_stop (where
// the velocity bound takes over).
TEST(BrakingSecants, LieUnderTheLimitersCurveAndTouchItAtTheirNodes) {
  const double v_max = 0.5, b = 1.47;
  const double d_stop = v_max * v_max / (2.0 * b);
  for (int m : {1, 2, 4}) {
    const auto secants = platform::braking_secants(v_max, b, m);
    ASSERT_EQ(secants.size(), static_cast<std::size_t>(m));
    auto bound = [&](double d) {
      double v = std::numeric_limits<double>::infinity();
      for (const auto& c : secants) v = std::min(v, c.v0 + c.slope * (d - c.d0));
      return v;
    };
    for (int k = 0; k <= 1000; ++k) {
      const double d = d_stop * k / 1000.0;
      EXPECT_LE(bound(d), std::sqrt(2.0 * b * d) + 1e-12) << m << " " << d;
    }
    for (int i = 0; i <= m; ++i) {
      const double d = d_stop * i * i / (m * m);
      EXPECT_NEAR(bound(d), std::sqrt(2.0 * b * d), 1e-12) << m << " node " << i;
    }
    EXPECT_GE(bound(1.5 * d_stop), v_max);
  }
  EXPECT_THROW(platform::braking_secants(0.0, b, 2), std::invalid_argument);
  EXPECT_THROW(platform::braking_secants(v_max, b, 0), std::invalid_argument);
}

// A sway run into its bound along the secants' curve (as the MPC's rows allow: P the bound less
// a_max·dt², d = P − p) is not braked by the limiter; the same run 10 % faster is. (0.1 % inside
// the curve and the speed limit: exactly on a bound, rounding alone makes the limiter clamp.)
TEST(BrakingSecants, ARunAlongThemIsNotBrakedByTheLimiterAndOneFasterIs) {
  const auto limits = platform::chalmers_workspace();
  const platform::DofLimits& l = limits[Dof::kSway];
  const double dt = 0.01, b = platform::SafetyLimiterSettings{}.braking_fraction * l.acceleration;
  const auto secants = platform::braking_secants(l.velocity, b, 2);
  const double top = l.position_max - l.acceleration * dt * dt;
  auto curve = [&](double p) {  // the secants' bound at p (the speed limit apart)
    double v = std::numeric_limits<double>::infinity();
    for (const auto& c : secants) v = std::min(v, c.v0 + c.slope * (top - p - c.d0));
    return std::max(0.0, v);
  };
  for (double scale : {0.999, 1.1}) {
    platform::SafetyLimiter dut(limits, dt);
    PlatformState request;
    double p = 0.0, v = 0.0, nearest = 1.0;
    int acting = 0;
    for (int k = 0; k < 600; ++k) {
      // accelerate towards the bound at a_max/2 up to the speed limit until the curve (scaled) is
      // reached, then follow it
      const double v_next = std::min({v + 0.5 * l.acceleration * dt, 0.999 * l.velocity, scale * curve(p + v * dt)});
      const double a = (v_next - v) / dt;
      p += v * dt + 0.5 * a * dt * dt;
      v = v_next;
      request.pose(1) = p;
      request.velocity(1) = v;
      request.acceleration(1) = a;
      dut.step(request);
      if (dut.acting()) ++acting;
      nearest = std::min(nearest, l.position_max - dut.state().pose(1));
    }
    if (scale < 1.0) {
      EXPECT_EQ(acting, 0);
      EXPECT_LT(nearest, 0.01);  // (it does run into the bound: within 1 cm)
    } else {
      EXPECT_GT(acting, 0);
    }
  }
}

TEST(NeutralReturn, ReachesNeutralSmoothlyBelowTheCanalThresholds) {
  const double dt = 0.01;
  platform::NeutralReturnSettings settings;
  PlatformState s;
  s.pose << 0.15, -0.2, 0.1, 0.3, -0.35, 0.2;
  s.velocity << 0.1, 0.0, -0.05, 0.0, 0.1, 0.0;
  double peak_rotation_rate_after_1s = 0.0;
  int k = 0;
  for (; k < 6000 && !platform::is_neutral(s); ++k) {
    s = platform::neutral_return_step(s, dt, settings);
    if (k > 200)
      peak_rotation_rate_after_1s = std::max(peak_rotation_rate_after_1s, s.velocity.tail<3>().cwiseAbs().maxCoeff());
    ASSERT_LE(s.acceleration.head<3>().cwiseAbs().maxCoeff(), settings.translation_acceleration_m_s2 + 1e-12);
  }
  EXPECT_TRUE(platform::is_neutral(s)) << "not neutral after " << k * dt << " s";
  EXPECT_LE(peak_rotation_rate_after_1s, 2.6 * M_PI / 180 + 1e-9);  // below the 2.6°/s yaw threshold
  EXPECT_LT(k * dt, 30.0);
}

namespace {
// ±1e308, ±inf, NaN and alternating extremes, per DOF and per field: the requests of a hostile
// or broken algorithm.
double hostile_value(int k, int i, int field) {
  const double inf = std::numeric_limits<double>::infinity();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double big = 1e308, max = std::numeric_limits<double>::max();
  const int pattern = (k / 50) % 8;
  const double alternating = (k + i + field) % 2 == 0 ? 1.0 : -1.0;
  switch (pattern) {
    case 0:
      return field == 0 ? big : field == 1 ? -big : big;  // the reported case
    case 1:
      return alternating * big;  // alternating extremes
    case 2:
      return alternating * max;
    case 3:
      return (k + i) % 3 == 0 ? nan : alternating * big;  // NaN mixed in
    case 4:
      return (k + field) % 5 == 0 ? alternating * inf : -big;  // inf mixed in
    case 5:
      return alternating * 1e150;  // large, squares overflow
    case 6:
      return field == 2 ? alternating * big : 1e-300 * alternating;
    default:
      return alternating * (i + 1) * 0.3;  // plausible but wild
  }
}
}  // namespace

TEST(SafetyLimiter, HugeFiniteRequestsDoNotTurnTheStateNaN) {
  // GIVEN the request of the report: pose 1e308, velocity −1e308 (inf − inf in the tracking law)
  const auto limits = platform::chalmers_workspace();
  platform::SafetyLimiter dut(limits, 0.01);
  PlatformState request;
  request.pose.setConstant(1e308);
  request.velocity.setConstant(-1e308);
  for (int k = 0; k < 10; ++k) {
    const PlatformState& out = dut.step(request);
    ASSERT_TRUE(out.all_finite()) << k;
    ASSERT_FALSE(platform::check(out, limits).has_value()) << k;
    EXPECT_TRUE(dut.acting());
  }
  // THEN the limiter is not poisoned: an ordinary request afterwards is followed back to neutral.
  for (int k = 0; k < 3000; ++k) dut.step(PlatformState{});
  EXPECT_TRUE(dut.state().all_finite());
  EXPECT_LT(dut.state().pose.cwiseAbs().maxCoeff(), 1e-6);
}

TEST(SafetyLimiter, HostileExtremesAtEveryLoopRateStayFiniteInsideTheLimitsAndContinuous) {
  const auto limits = platform::chalmers_workspace();
  for (const double dt : {0.1, 0.01, 0.0005}) {  // 10 Hz .. 2000 Hz, the allowed loop rates
    platform::SafetyLimiter dut(limits, dt);
    PlatformState previous = dut.state();
    for (int k = 0; k < 4000; ++k) {
      const PlatformState request = otolith::testing::request_of(k, hostile_value);
      const PlatformState out = dut.step(request);
      ASSERT_TRUE(out.all_finite()) << "dt " << dt << " k " << k;
      const auto excess = platform::check(out, limits, 1e-12);
      ASSERT_FALSE(excess.has_value()) << "dt " << dt << " k " << k << ": " << excess->describe();
      for (int i = 0; i < 6; ++i) {
        const double a_max = limits.dof[static_cast<std::size_t>(i)].acceleration;
        ASSERT_LE(std::abs(out.velocity(i) - previous.velocity(i)), a_max * dt * (1 + 1e-9)) << dt << " " << k;
      }
      ASSERT_FALSE(platform::check_command(out, previous, limits, dt).has_value()) << dt << " " << k;
      previous = out;
    }
  }
}

TEST(SafetyLimiter, CommandCheckCatchesNonFiniteOverLimitAndVelocitySteps) {
  const auto limits = platform::chalmers_workspace();
  const double dt = 0.01;
  PlatformState previous, command;
  command.velocity(1) = 0.5 * limits[Dof::kSway].acceleration * dt;
  EXPECT_FALSE(platform::check_command(command, previous, limits, dt).has_value());
  PlatformState nan = command;
  nan.acceleration(5) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_TRUE(platform::check_command(nan, previous, limits, dt).has_value());
  PlatformState over = command;
  over.pose(0) = 0.2;  // surge travel is ±0.18 m
  EXPECT_TRUE(platform::check_command(over, previous, limits, dt).has_value());
  PlatformState step = command;
  step.velocity(3) = 1.5 * limits[Dof::kRoll].acceleration * dt;  // inside v_max, but a step
  const auto excess = platform::check_command(step, previous, limits, dt);
  ASSERT_TRUE(excess.has_value());
  EXPECT_EQ(excess->dof, Dof::kRoll);
  EXPECT_EQ(excess->kind, platform::LimitKind::kAcceleration);
}

TEST(SafetyLimiter, TrackingDoesNotRingAtTheSlowestLoopRate) {
  // GIVEN the default 15 rad/s tracking at 10 Hz (w·dt = 1.5: the tracking law's recursion is
  // unstable above w·dt ≈ 0.73 and would ring between the acceleration bounds)
  const auto limits = platform::chalmers_workspace();
  const double dt = 0.1;
  platform::SafetyLimiter dut(limits, dt);
  PlatformState request;
  request.pose(0) = 0.1;  // WHEN a position step is requested and held
  int reversals = 0, last_sign = 0;
  for (int k = 0; k < 200; ++k) {
    const PlatformState& out = dut.step(request);
    const double significant = 0.05 * limits[Dof::kSurge].acceleration;
    const int sign = out.acceleration(0) > significant ? 1 : out.acceleration(0) < -significant ? -1 : 0;
    if (sign != 0 && last_sign != 0 && sign != last_sign) ++reversals;
    if (sign != 0) last_sign = sign;
  }
  // THEN it settles on the request (no limit cycle) with a few reversals at most
  EXPECT_NEAR(dut.state().pose(0), 0.1, 1e-4);
  EXPECT_NEAR(dut.state().velocity(0), 0.0, 1e-4);
  EXPECT_LE(reversals, 4);
}

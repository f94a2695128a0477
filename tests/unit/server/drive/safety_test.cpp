// The drive's safety state machine, GIVEN a command stream, WHEN it runs tick by tick, THEN what it
// would send: nothing before an engage, ramps within the limits, the command itself once caught,
// hold then park on every kind of bad stream, never a value outside the range (hostile streams with
// NaN, jumps, gaps and replays included), no allocation. Limits are those of the default rig's legs
// (platform.kinematics.actuator): stroke 1.880..3.375 m, 1.21 m/s, 20.5 m/s².
#include "server/drive/safety.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <random>
#include <vector>

#include "tests/unit/support/allocation_counter.hpp"

namespace otolith::server::drive {
namespace {

constexpr double kMin = 1.880, kMax = 3.375, kV = 1.21, kA = 20.5, kNeutral = 2.60;
constexpr double kDt = 0.01;  // output and command rate 100 Hz
constexpr std::int64_t kTickNs = 10'000'000;

SafetySettings settings() {
  SafetySettings s;
  for (std::size_t i = 0; i < kChannels; ++i) {
    // Slightly different neutrals per leg, so a move that is not a straight line would show.
    s.limits[i] = {kMin, kMax, kV, kA, kNeutral + 0.01 * static_cast<double>(i), kMin + 0.02 * static_cast<double>(i)};
  }
  s.output_rate_hz = 100.0;
  s.command_period_s = kDt;
  s.stale_s = 0.1;
  s.hold_s = 0.25;
  s.rearm_s = 0.5;
  s.ramp_fraction = 0.2;
  s.brake_fraction = 0.5;
  return s;
}

Values filled(double v) {
  Values x{};
  x.fill(v);
  return x;
}

Values neutral_of(const SafetySettings& s) {
  Values n{};
  for (std::size_t i = 0; i < kChannels; ++i) n[i] = s.limits[i].neutral;
  return n;
}

/// Drives a SafetyMachine and checks, every tick it sends, the invariants that must always hold.
struct Rig {
  SafetySettings s = settings();
  SafetyMachine dut{s};
  std::int64_t now = 1'000'000'000;
  std::uint64_t seq = 0;
  std::vector<Values> sent;
  std::vector<DriveState> states;
  double worst_speed = 0.0, worst_acceleration = 0.0;  ///< as fractions of the limits

  CommandSample command(const Values& x, std::uint32_t mode = kModeActive) {
    CommandSample c;
    c.sequence = ++seq;
    c.stamp_ns = now;
    c.receive_ns = now;
    c.mode = mode;
    c.position = x;
    return c;
  }

  /// One tick, with `c` arriving just before it (or nothing).
  void tick(const CommandSample* c) {
    now += kTickNs;
    dut.step(now, c);
    states.push_back(dut.state());
    if (!dut.sending()) return;
    const Values& x = dut.position();
    for (std::size_t i = 0; i < kChannels; ++i) {
      ASSERT_TRUE(std::isfinite(x[i]));
      ASSERT_GE(x[i], kMin);
      ASSERT_LE(x[i], kMax);
    }
    if (sent.size() >= 1) {
      for (std::size_t i = 0; i < kChannels; ++i) {
        const double v = (x[i] - sent.back()[i]) / kDt;
        worst_speed = std::max(worst_speed, std::abs(v) / kV);
        if (sent.size() >= 2) {
          const double v0 = (sent.back()[i] - sent[sent.size() - 2][i]) / kDt;
          worst_acceleration = std::max(worst_acceleration, std::abs(v - v0) / kDt / kA);
        }
      }
    }
    sent.push_back(x);
  }
  void tick(const Values& x, std::uint32_t mode = kModeActive) {
    const CommandSample c = command(x, mode);
    tick(&c);
  }
  void idle(int ticks) {
    for (int k = 0; k < ticks; ++k) tick(nullptr);
  }
  /// Until the machine is in `state` (at most `ticks` ticks, each with `next()`'s command).
  bool run_until(DriveState state, int ticks, const std::function<Values()>& next, std::uint32_t mode = kModeActive) {
    for (int k = 0; k < ticks && dut.state() != state; ++k) tick(next(), mode);
    return dut.state() == state;
  }
};

TEST(DriveSafety, NothingIsSentBeforeTheServerEngages) {
  Rig r;
  const Values n = neutral_of(r.s);
  for (int k = 0; k < 500; ++k) r.tick(n, 0 /* PARKED */);
  EXPECT_EQ(r.dut.state(), DriveState::kIdle);
  EXPECT_FALSE(r.dut.sending());
  EXPECT_TRUE(r.sent.empty());
  // An engage on the very first command does not move it either: the stream must be clean first.
  Rig fresh;
  fresh.tick(neutral_of(fresh.s), kModeEngaging);
  EXPECT_EQ(fresh.dut.state(), DriveState::kIdle);
}

TEST(DriveSafety, AnEngageRampsFromHomeToNeutralOnAStraightLineWithinTheRampLimits) {
  Rig r;
  const Values n = neutral_of(r.s);
  for (int k = 0; k < 100; ++k) r.tick(n, 0);
  ASSERT_TRUE(r.run_until(
      DriveState::kParked, 2000, [&] { return n; }, kModeEngaging));
  // The first frame is home itself; every channel covered the same fraction of its way at every tick.
  for (std::size_t i = 0; i < kChannels; ++i) EXPECT_NEAR(r.sent.front()[i], r.s.limits[i].home, 1e-9);
  for (const Values& x : r.sent) {
    const double f0 = (x[0] - r.s.limits[0].home) / (r.s.limits[0].neutral - r.s.limits[0].home);
    for (std::size_t i = 1; i < kChannels; ++i)
      EXPECT_NEAR((x[i] - r.s.limits[i].home) / (r.s.limits[i].neutral - r.s.limits[i].home), f0, 1e-9);
  }
  for (std::size_t i = 0; i < kChannels; ++i) EXPECT_EQ(r.dut.position()[i], n[i]);  // exactly
  EXPECT_LE(r.worst_speed, r.s.ramp_fraction * (1 + 1e-9));
  EXPECT_LE(r.worst_acceleration, r.s.ramp_fraction * (1 + 1e-6));
  EXPECT_GT(r.worst_speed, 0.9 * r.s.ramp_fraction);  // and it used them (0.72 m at 0.24 m/s: a cruise)
}

TEST(DriveSafety, OnceCaughtItSendsTheCommandItselfAndNeverBeforeWithinTheLimits) {
  Rig r;
  const Values n = neutral_of(r.s);
  for (int k = 0; k < 100; ++k) r.tick(n, 0);
  // The server engages and moves on a sine of 5 cm at 1 Hz (0.31 m/s, 2 m/s²) from the start.
  double t = 0.0;
  auto sine = [&] {
    t += kDt;
    Values x = n;
    for (std::size_t i = 0; i < kChannels; ++i) x[i] += 0.05 * std::sin(2 * M_PI * t + static_cast<double>(i));
    return x;
  };
  ASSERT_TRUE(r.run_until(DriveState::kFollow, 3000, sine));
  for (int k = 0; k < 300; ++k) {
    const Values x = sine();
    r.tick(x);
    ASSERT_EQ(r.dut.state(), DriveState::kFollow);
    for (std::size_t i = 0; i < kChannels; ++i) ASSERT_EQ(r.dut.position()[i], x[i]);
  }
  EXPECT_LE(r.worst_speed, 1.0 + 1e-9);
  EXPECT_LE(r.worst_acceleration, 1.0 + 1e-6);
  EXPECT_EQ(r.dut.holds(), 0u);
}

/// A rig following a slow sine, ready for a bad stream.
Rig following() {
  Rig r;
  const Values n = neutral_of(r.s);
  for (int k = 0; k < 100; ++k) r.tick(n, 0);
  EXPECT_TRUE(r.run_until(
      DriveState::kFollow, 3000, [&] { return n; }, kModeEngaging));
  return r;
}

Values moving(Rig& r, int k) {
  Values x = neutral_of(r.s);
  for (std::size_t i = 0; i < kChannels; ++i) x[i] += 0.2 * (1.0 - std::cos(0.02 * k));  // 0.4 m/s, 0.8 m/s² peak
  return x;
}

/// From FOLLOW with a moving command, the bad stream `bad` for some ticks; then expects a hold for
/// `reason`, a park, and PARKED exactly at neutral with the invariants held throughout.
void expect_hold_then_park(const std::function<void(Rig&, int)>& bad, HoldReason reason, int bad_ticks = 1) {
  Rig r = following();
  int k = 0;
  for (; k < 60; ++k) r.tick(moving(r, k));  // speed up
  ASSERT_EQ(r.dut.state(), DriveState::kFollow);
  for (int b = 0; b < bad_ticks; ++b) bad(r, k++);
  // Within the stale time it holds (a stream that merely stops passes through JOIN first: the
  // output brakes at once rather than stop dead with the frozen command).
  for (int j = 0; j < 20 && r.dut.state() != DriveState::kHold; ++j) r.tick(nullptr);
  EXPECT_EQ(r.dut.state(), DriveState::kHold);
  EXPECT_EQ(r.dut.last_hold_reason(), reason) << hold_reason_name(r.dut.last_hold_reason());
  r.idle(400);
  EXPECT_EQ(r.dut.state(), DriveState::kParked);
  for (std::size_t i = 0; i < kChannels; ++i) EXPECT_EQ(r.dut.position()[i], r.s.limits[i].neutral);
  EXPECT_EQ(r.dut.holds(), 1u);
  EXPECT_EQ(r.dut.parks(), 1u);
  EXPECT_LE(r.worst_speed, 1.0 + 1e-9);
  EXPECT_LE(r.worst_acceleration, 1.0 + 1e-6);
}

TEST(DriveSafety, AStaleStreamHoldsThenParks) {
  expect_hold_then_park([](Rig& r, int) { r.idle(1); }, HoldReason::kStale);
}

TEST(DriveSafety, ANonFiniteCommandHoldsThenParks) {
  expect_hold_then_park(
      [](Rig& r, int k) {
        Values x = moving(r, k);
        x[3] = std::numeric_limits<double>::quiet_NaN();
        r.tick(x);
      },
      HoldReason::kNonFinite);
  expect_hold_then_park(
      [](Rig& r, int k) {
        Values x = moving(r, k);
        x[0] = std::numeric_limits<double>::infinity();
        r.tick(x);
      },
      HoldReason::kNonFinite);
}

TEST(DriveSafety, AnOutOfRangeCommandHoldsThenParks) {
  expect_hold_then_park([](Rig& r, int) { r.tick(filled(kMax + 0.001)); }, HoldReason::kOutOfRange);
}

TEST(DriveSafety, AJumpHoldsThenParks) {
  // 2 cm in one 10 ms tick is 2 m/s, beyond the legs' 1.21 m/s.
  expect_hold_then_park(
      [](Rig& r, int k) {
        Values x = moving(r, k);
        x[4] += 0.02;
        r.tick(x);
      },
      HoldReason::kJump);
  // 5 mm more in a tick (+0.5 m/s) after moving at about 0.2 m/s: 50 m/s², beyond 20.5.
  expect_hold_then_park(
      [](Rig& r, int k) {
        Values x = moving(r, k);
        for (double& v : x) v += 0.005;
        r.tick(x);
      },
      HoldReason::kJump);
}

TEST(DriveSafety, ASequenceThatGoesBackHoldsThenParks) {
  expect_hold_then_park(
      [](Rig& r, int k) {
        r.seq -= 50;  // a restarted (or second) server
        r.tick(moving(r, k));
      },
      HoldReason::kSequence);
}

TEST(DriveSafety, AnExitBrakesThenGoesHomeWithinTheLimits) {
  Rig r = following();
  for (int k = 0; k < 60; ++k) r.tick(moving(r, k));
  r.dut.request_exit();
  for (int k = 0; k < 2000 && r.dut.state() != DriveState::kDone; ++k) r.tick(moving(r, k + 60));
  ASSERT_EQ(r.dut.state(), DriveState::kDone);
  for (std::size_t i = 0; i < kChannels; ++i) EXPECT_EQ(r.dut.position()[i], r.s.limits[i].home);
  EXPECT_LE(r.worst_speed, 1.0 + 1e-9);
  EXPECT_LE(r.worst_acceleration, 1.0 + 1e-6);
  // Before an engage an exit sends nothing at all.
  Rig idle;
  idle.tick(neutral_of(idle.s), 0);
  idle.dut.request_exit();
  idle.tick(nullptr);
  EXPECT_EQ(idle.dut.state(), DriveState::kDone);
  EXPECT_FALSE(idle.dut.sending());
}

TEST(DriveSafety, AfterAParkACleanStreamAndAnEngageJoinAgain) {
  Rig r = following();
  r.idle(20);  // stale: hold, then park
  r.idle(400);
  ASSERT_EQ(r.dut.state(), DriveState::kParked);
  // The server comes back ACTIVE off neutral: JOIN catches it within the limits, then FOLLOW.
  int k = 0;
  ASSERT_TRUE(r.run_until(DriveState::kFollow, 2000, [&] { return moving(r, k++); }));
  EXPECT_LE(r.worst_speed, 1.0 + 1e-9);
  EXPECT_LE(r.worst_acceleration, 1.0 + 1e-6);
}

TEST(DriveSafety, ALostLinkHoldsAndAResyncParksFromWhereTheControllerIs) {
  Rig r = following();
  for (int k = 0; k < 60; ++k) r.tick(moving(r, k));
  r.dut.link_lost();
  EXPECT_EQ(r.dut.state(), DriveState::kHold);
  EXPECT_EQ(r.dut.last_hold_reason(), HoldReason::kLink);
  for (int k = 0; k < 10; ++k) r.tick(moving(r, 60 + k));
  // The port is back; its controller is at what it was last sent (here: 3 cm above neutral).
  Values controller = neutral_of(r.s);
  for (double& v : controller) v += 0.03;
  r.dut.resync({true, true, true, true, true, true}, controller);
  r.sent.push_back(controller);  // what the controller holds: the next frames must start from it
  r.sent.push_back(controller);
  r.worst_speed = r.worst_acceleration = 0.0;
  r.idle(400);
  EXPECT_EQ(r.dut.state(), DriveState::kParked);
  EXPECT_LE(r.worst_speed, 1.0 + 1e-9);
  EXPECT_LE(r.worst_acceleration, 1.0 + 1e-6);
}

TEST(DriveSafety, StepTowardArrivesExactlyWithoutOvershootWithinItsLimits) {
  for (double distance : {1e-9, 1e-4, 0.0123, 0.7, -0.5}) {
    double x = 0.0, v = 0.0, peak = 0.0, far = 0.0;
    int k = 0;
    for (; k < 100000 && !(x == distance && v == 0.0); ++k) {
      const double v0 = v;
      step_toward(x, v, distance, 0.3, 2.0, kDt);
      ASSERT_LE(std::abs(v), 0.3 + 1e-12);
      ASSERT_LE(std::abs(v - v0), 2.0 * kDt + 1e-12);
      peak = std::max(peak, std::abs(v));
      far = std::max(far, distance >= 0 ? x : -x);
    }
    EXPECT_EQ(x, distance);
    EXPECT_LE(far, std::abs(distance) * (1 + 1e-12)) << "overshoot";
    EXPECT_LT(k, 100000);
  }
}

// Random and extreme streams: values anywhere (NaN, ±inf, ±1e308 included), jumps, replays, gaps,
// a second server's sequence numbers, every mode. The output must stay finite, inside the range
// and within the speed and acceleration limits at every tick (FOLLOW included: a command reaches
// the output only after it passed the checks).
TEST(DriveSafety, HostileStreamsNeverLeaveTheRangeOrTheLimitsAndDoNotAllocate) {
  std::mt19937_64 rng(25);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Rig r;
  const Values n = neutral_of(r.s);
  Values x = n;
  std::size_t allocations = 0;
  for (int k = 0; k < 200000; ++k) {
    const double p = u(rng);
    CommandSample c;
    bool send = true;
    if (p < 0.70) {  // a plausible stream, slow random walk
      for (double& v : x) v = std::clamp(v + 0.002 * (u(rng) - 0.5), kMin + 0.01, kMax - 0.01);
      c = r.command(x, u(rng) < 0.9 ? kModeActive : static_cast<std::uint32_t>(u(rng) * 5));
    } else if (p < 0.75) {
      Values bad = x;
      const double specials[] = {std::numeric_limits<double>::quiet_NaN(),
                                 std::numeric_limits<double>::infinity(),
                                 -std::numeric_limits<double>::infinity(),
                                 1e308,
                                 -1e308,
                                 kMax + 1.0,
                                 0.0};
      bad[static_cast<std::size_t>(u(rng) * 6)] = specials[static_cast<std::size_t>(u(rng) * 7)];
      c = r.command(bad);
    } else if (p < 0.80) {
      Values jump = x;
      for (double& v : jump) v = kMin + (kMax - kMin) * u(rng);
      c = r.command(jump);
    } else if (p < 0.83) {
      r.seq = static_cast<std::uint64_t>(u(rng) * 1000);  // another server, or a replay
      c = r.command(x);
    } else if (p < 0.90) {
      send = false;  // a gap
    } else {
      c = r.command(x);
      c.receive_ns -= static_cast<std::int64_t>(u(rng) * 2e8);  // late arrivals
    }
    if (k == 150000) r.dut.request_exit();
    otolith::testing::AllocationGuard guard;
    if (send) {
      r.now += kTickNs;
      r.dut.step(r.now, &c);
    } else {
      r.now += kTickNs;
      r.dut.step(r.now, nullptr);
    }
    allocations += guard.count();
    // The invariants, as in Rig::tick.
    if (!r.dut.sending()) continue;
    const Values& out = r.dut.position();
    for (std::size_t i = 0; i < kChannels; ++i) {
      ASSERT_TRUE(std::isfinite(out[i])) << k;
      ASSERT_GE(out[i], kMin) << k;
      ASSERT_LE(out[i], kMax) << k;
    }
    if (r.sent.size() >= 2) {
      for (std::size_t i = 0; i < kChannels; ++i) {
        const double v = (out[i] - r.sent.back()[i]) / kDt,
                     v0 = (r.sent.back()[i] - r.sent[r.sent.size() - 2][i]) / kDt;
        ASSERT_LE(std::abs(v), kV * (1 + r.s.jump_margin) + 1e-6) << k << " " << drive_state_name(r.dut.state());
        ASSERT_LE(std::abs(v - v0) / kDt, kA * (1 + r.s.jump_margin) + 1e-3)
            << k << " " << drive_state_name(r.dut.state());
      }
    }
    r.sent.push_back(out);
    if (r.sent.size() > 4) r.sent.erase(r.sent.begin());
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(r.dut.state(), DriveState::kDone);
  EXPECT_GT(r.dut.holds(), 10u);  // the stream did trip it, many times
}

}  // namespace
}  // namespace otolith::server::drive

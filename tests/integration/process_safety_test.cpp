// No failure of a thread other than the control loop ends the process while the platform is off
// neutral: it parks first, then exits non-zero. The real binary, with a failpoint in its I/O thread.
#include <gtest/gtest.h>
#include <signal.h>
#include <stdlib.h>

#include <cmath>

#include "dds_harness.hpp"

using namespace otolith;
using namespace otolith::testing;
using cueing::CueingMode;

namespace {
// The plausible hostile input of issue 26 item 8: a 0.5 Hz square wave of the roll and yaw rates,
// ±1 rad/s, stamped now; `start` is the wave's t = 0.
server::VehicleMessage square_wave(std::uint64_t sequence, std::int64_t start) {
  server::VehicleMessage m;
  m.sequence_number = sequence;
  m.stamp_ns = server::monotonic_ns();
  const double t = static_cast<double>(m.stamp_ns - start) * 1e-9;
  const double sign = std::fmod(t * 0.5, 1.0) < 0.5 ? 1.0 : -1.0;
  m.sample.angular_velocity = Vec3(sign, 0.0, sign);
  return m;
}
}  // namespace

TEST(ProcessSafety, AFailedIoThreadParksThePlatformAndTheProcessExitsNonZeroOnlyOnceParked) {
  const int domain = 184;
  Observer observer(domain);
  const std::string config = test_config(domain, "engage:\n  engage_time_s: 0.3\n");
  // GIVEN a server whose I/O thread throws 4 s after start, while the simulator drives it
  setenv("OTOLITH_FAILPOINT", "io_thread:4", 1);
  ChildProcess serve(OTOLITH_BINARY, serve_args(config), temp_path("safety184.log"));
  unsetenv("OTOLITH_FAILPOINT");
  ChildProcess sim(OTOLITH_BINARY, {"sim", "--scenario", "slalom", "--loop", "--config", config},
                   temp_path("safety184-sim.log"));
  // THEN it exits with status 1 (not a signal, not 0)
  const auto status = serve.wait(60.0);
  sim.signal(SIGTERM);
  ASSERT_TRUE(status.has_value()) << serve.log();
  EXPECT_EQ(*status, 1) << serve.log();
  EXPECT_NE(serve.log().find("the I/O thread failed: parking"), std::string::npos) << serve.log();
  // AND the platform was moving when it failed, went through PARKING, and the last command is neutral.
  const auto commands = observer.commands();
  ASSERT_FALSE(commands.empty());
  bool was_active = false, parked_after = false;
  for (const auto& c : commands) {
    if (c.message.mode == CueingMode::kActive) was_active = true;
    if (was_active && c.message.mode == CueingMode::kParking) parked_after = true;
  }
  EXPECT_TRUE(was_active);
  EXPECT_TRUE(parked_after);
  EXPECT_EQ(commands.back().message.mode, CueingMode::kParked);
  EXPECT_EQ(commands.back().message.state.pose.norm(), 0.0);
}

// Issue 26, the latency tail: the commands have a thread of their own, so nothing on the I/O thread
// (session rows, status, log lines) delays them. With one thread for both, a 2 s stall of the I/O
// thread (a slow disk under the recorder) stopped the commands for 2 s.
TEST(ProcessSafety, AStalledIoThreadDoesNotDelayTheCommands) {
  const int domain = 188;
  Observer observer(domain);
  // GIVEN a server whose I/O thread stalls for 2 s, 4 s after start
  setenv("OTOLITH_FAILPOINT", "io_stall:4", 1);
  ChildProcess serve(OTOLITH_BINARY, serve_args(test_config(domain)), temp_path("safety188.log"));
  unsetenv("OTOLITH_FAILPOINT");
  ASSERT_TRUE(wait_until([&] { return !observer.commands().empty(); }, 20.0)) << serve.log();
  const std::int64_t first = observer.commands().front().receive_ns;
  // WHEN 8 s have passed since the first command (the stall lies inside them)
  ASSERT_TRUE(
      wait_until([&] { return observer.commands().back().receive_ns - first > static_cast<std::int64_t>(8e9); }, 30.0));
  // THEN the commands kept coming at the loop's 100 Hz: no gap near the stall's 2 s
  const auto commands = observer.commands();
  std::int64_t largest_gap = 0;
  for (std::size_t i = 1; i < commands.size(); ++i)
    largest_gap = std::max(largest_gap, commands[i].receive_ns - commands[i - 1].receive_ns);
  std::printf("[measure] largest gap between commands: %.1f ms over %zu commands\n", largest_gap * 1e-6,
              commands.size());
  EXPECT_LT(largest_gap, static_cast<std::int64_t>(1e9)) << serve.log();
  EXPECT_GT(commands.size(), 500u);
}

// Issue 26: a plausible input that swings the platform at full speed slowly (a 0.5 Hz square wave
// of the roll and yaw rates, ±1 rad/s: one reversal a second, under the reversal watchdog's 1.5 Hz)
// trips the watchdog by its energy, and the platform parks from there.
TEST(ProcessSafety, ASlowFullSpeedSquareWaveTripsTheWatchdogByItsEnergyAndParks) {
  const int domain = 185;
  Observer observer(domain);
  server::DdsParticipant publisher([&] {
    auto s = observer_settings(domain);
    s.participant_name = "square-wave-185";
    return s;
  }());
  publisher.advertise_vehicle_state("otolith/vehicle_state");
  ChildProcess server(OTOLITH_BINARY, serve_args(test_config(domain)), temp_path("serve185.log"));
  ASSERT_TRUE(wait_until([&] { return !observer.commands().empty(); }, 20.0)) << server.log();
  ASSERT_TRUE(wait_until([&] { return publisher.vehicle_state_subscribers() > 0; }, 15.0));
  std::uint64_t sequence = 0;
  const std::int64_t start = server::monotonic_ns();
  bool faulted = false;
  for (int k = 0; k < 2500 && !faulted; ++k) {  // at most 25 s
    publisher.write(square_wave(++sequence, start));
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    if (k % 10 == 0) {
      const auto c = observer.commands();
      faulted = !c.empty() && c.back().message.mode == CueingMode::kFault;
    }
  }
  const double seconds = static_cast<double>(server::monotonic_ns() - start) * 1e-9;
  std::printf("[measure] 0.5 Hz square wave: %s after %.1f s of it\n", faulted ? "FAULT" : "no fault", seconds);
  // THEN FAULT by the energy bound (today: ACTIVE for as long as it lasts, roll and yaw at full speed)
  ASSERT_TRUE(faulted) << server.log();
  EXPECT_NE(server.log().find("sustained full-authority motion on"), std::string::npos) << server.log();
  // AND it returns to neutral and stays in FAULT while the input goes on
  const auto neutral = [&] {
    const auto c = observer.commands();
    return !c.empty() && c.back().message.state.pose.norm() == 0.0 && c.back().message.mode == CueingMode::kFault;
  };
  EXPECT_TRUE(wait_until(neutral, 30.0)) << server.log();
  server.signal(SIGTERM);
  EXPECT_EQ(server.wait(40.0), 0) << server.log();
}

// Issue 26: the energy bound is the configuration's (engage.oscillation_watchdog). At
// energy_fraction 1 (no DOF can keep full speed for a whole window) the same square wave runs 15 s
// without a FAULT, where the shipped 0.25 faults it (the test above); a bound out of range refuses
// the start, naming the file, line and field.
TEST(ProcessSafety, TheWatchdogsEnergyBoundIsTheConfigurations) {
  const std::string bad = test_config(187, "engage:\n  oscillation_watchdog:\n    energy_fraction: 1.5\n");
  ChildProcess refused(OTOLITH_BINARY, serve_args(bad), temp_path("serve187.log"));
  EXPECT_EQ(refused.wait(20.0), 2) << refused.log();
  EXPECT_NE(
      refused.log().find("otolith-187.yaml:9:22: engage.oscillation_watchdog.energy_fraction: must be in [0.01, 1]"),
      std::string::npos)
      << refused.log();

  const int domain = 186;
  Observer observer(domain);
  server::DdsParticipant publisher([&] {
    auto s = observer_settings(domain);
    s.participant_name = "square-wave-186";
    return s;
  }());
  publisher.advertise_vehicle_state("otolith/vehicle_state");
  ChildProcess server(OTOLITH_BINARY,
                      serve_args(test_config(domain, "engage:\n  oscillation_watchdog:\n    energy_fraction: 1\n")),
                      temp_path("serve186.log"));
  ASSERT_TRUE(wait_until([&] { return !observer.commands().empty(); }, 20.0)) << server.log();
  ASSERT_TRUE(wait_until([&] { return publisher.vehicle_state_subscribers() > 0; }, 15.0));
  std::uint64_t sequence = 0;
  const std::int64_t start = server::monotonic_ns();
  bool active = false, faulted = false;
  for (int k = 0; k < 1500 && !faulted; ++k) {  // 15 s of it
    publisher.write(square_wave(++sequence, start));
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    if (k % 10 == 0) {
      const auto c = observer.commands();
      active = active || (!c.empty() && c.back().message.mode == CueingMode::kActive);
      faulted = !c.empty() && c.back().message.mode == CueingMode::kFault;
    }
  }
  // THEN it drove all along without a FAULT (today: the start refuses engage.oscillation_watchdog,
  // an unknown field)
  EXPECT_TRUE(active) << server.log();
  EXPECT_FALSE(faulted) << server.log();
  EXPECT_EQ(server.log().find("sustained full-authority motion on"), std::string::npos) << server.log();
  server.signal(SIGTERM);
  EXPECT_EQ(server.wait(40.0), 0) << server.log();
}

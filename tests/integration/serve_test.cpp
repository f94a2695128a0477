// `otolith serve` and `otolith sim` as separate processes over loopback DDS (each test on its own
// domain). Expectations are physical: rate, sign of the pitch under braking, neutral when parked.
#include <gtest/gtest.h>

#include <signal.h>

#include <cmath>
#include <fstream>
#include <iterator>
#include <limits>

#include "dds_harness.hpp"

using namespace otolith;
using namespace otolith::testing;
using cueing::CueingMode;

namespace {
constexpr double kDeg = M_PI / 180.0;

server::VehicleMessage at_rest(std::uint64_t sequence) {
  server::VehicleMessage m;
  m.sequence_number = sequence;
  m.stamp_ns = server::monotonic_ns();
  return m;
}

bool saw_mode(Observer& o, CueingMode mode) {
  for (const auto& c : o.commands())
    if (c.message.mode == mode) return true;
  return false;
}
}  // namespace

TEST(Serve, PublishesCommandsAtTheLoopRateWhileParked) {
  const int domain = 61;
  Observer observer(domain);
  ChildProcess server(OTOLITH_BINARY, serve_args(test_config(domain)), temp_path("serve61.log"));
  ASSERT_TRUE(wait_until([&] { return observer.commands().size() > 10; }, 15.0)) << server.log();
  observer.clear();
  std::this_thread::sleep_for(std::chrono::seconds(3));
  const auto commands = observer.commands();
  ASSERT_GT(commands.size(), 2u);
  const double span_s = static_cast<double>(commands.back().receive_ns - commands.front().receive_ns) * 1e-9;
  const double rate = static_cast<double>(commands.size() - 1) / span_s;
  EXPECT_NEAR(rate, 100.0, 15.0);  // the configured 100 Hz (loose: a shared, noisy machine)
  for (std::size_t i = 1; i < commands.size(); ++i) {
    EXPECT_EQ(commands[i].message.mode, CueingMode::kParked);
    EXPECT_EQ(commands[i].message.state.pose.norm(), 0.0);
    EXPECT_GT(commands[i].message.sequence_number, commands[i - 1].message.sequence_number);
  }
  server.signal(SIGTERM);
  EXPECT_EQ(server.wait(20.0), 0) << server.log();
}

TEST(Serve, BrakingFromTheSimulatorPitchesThePlatformNoseDown) {
  const int domain = 62;
  Observer observer(domain);
  // Track the vehicle's own deceleration to find the braking onset.
  std::mutex vehicle_mutex;
  std::int64_t brake_onset_ns = 0;
  observer.participant().subscribe_vehicle_state("otolith/vehicle_state",
                                                 [&](const server::VehicleMessage& m, server::PublicationId) {
                                                   std::lock_guard<std::mutex> lock(vehicle_mutex);
                                                   if (brake_onset_ns == 0 && m.sample.specific_force.x() < -3.0)
                                                     brake_onset_ns = server::monotonic_ns();
                                                 });
  const std::string config = test_config(domain, "engage:\n  engage_time_s: 0.3\n");
  ChildProcess server(OTOLITH_BINARY, serve_args(config), temp_path("serve62.log"));
  ASSERT_TRUE(wait_until([&] { return !observer.commands().empty(); }, 15.0)) << server.log();
  ChildProcess sim(OTOLITH_BINARY, {"sim", "--scenario", "step-brake", "--config", config}, temp_path("sim62.log"));
  ASSERT_EQ(sim.wait(40.0), 0) << sim.log();

  std::int64_t onset = 0;
  {
    std::lock_guard<std::mutex> lock(vehicle_mutex);
    onset = brake_onset_ns;
  }
  ASSERT_NE(onset, 0) << "no braking seen on the vehicle topic";
  ASSERT_TRUE(saw_mode(observer, CueingMode::kActive)) << server.log();
  double pitch_before = 0.0, min_pitch_after = 0.0;
  for (const auto& c : observer.commands()) {
    if (c.message.mode != CueingMode::kActive) continue;
    if (c.receive_ns < onset) pitch_before = c.message.state.pose(4);
    if (c.receive_ns > onset && c.receive_ns < onset + 2'000'000'000)
      min_pitch_after = std::min(min_pitch_after, c.message.state.pose(4));
  }
  EXPECT_GT(pitch_before, -0.5 * kDeg);     // cruising: about level
  EXPECT_LT(min_pitch_after, -3.0 * kDeg);  // braking: nose down (θ < 0), within 2 s of the onset
  server.signal(SIGTERM);
  EXPECT_EQ(server.wait(40.0), 0) << server.log();
}

TEST(Serve, AStalePublisherParksThePlatformAtNeutralAndFreshInputReengages) {
  const int domain = 63;
  Observer observer(domain);
  const std::string config = test_config(domain, "engage:\n  engage_time_s: 0.3\n");
  ChildProcess server(OTOLITH_BINARY, serve_args(config), temp_path("serve63.log"));
  ASSERT_TRUE(wait_until([&] { return !observer.commands().empty(); }, 15.0)) << server.log();
  // A sustained lateral force for 3 s, then the publisher stops: input goes stale.
  std::string csv = "t,f_x,f_y,f_z,w_x,w_y,w_z\n";
  for (int k = 0; k <= 300; ++k) csv += std::to_string(k * 0.01) + ",0,3.0,-9.80665,0,0,0\n";
  const std::string path = write_temp_file("lateral.csv", csv);
  ChildProcess sim(OTOLITH_BINARY, {"sim", "--csv", path, "--rate", "200", "--config", config}, temp_path("sim63.log"));
  ASSERT_EQ(sim.wait(30.0), 0) << sim.log();
  ASSERT_TRUE(wait_until([&] { return saw_mode(observer, CueingMode::kParking); }, 5.0)) << server.log();
  ASSERT_TRUE(wait_until(
      [&] {
        const auto c = observer.commands();
        return !c.empty() && c.back().message.mode == CueingMode::kParked;
      },
      40.0))
      << server.log();
  const auto commands = observer.commands();
  double peak_roll = 0.0;
  for (const auto& c : commands) peak_roll = std::max(peak_roll, std::abs(c.message.state.pose(3)));
  EXPECT_GT(peak_roll, 2.0 * kDeg);  // it did tilt for the lateral force
  EXPECT_EQ(commands.back().message.state.pose.norm(), 0.0);
  EXPECT_EQ(commands.back().message.state.velocity.norm(), 0.0);
  // Parking is smooth: no velocity step between consecutive commands.
  for (std::size_t i = 1; i < commands.size(); ++i) {
    const auto dv = (commands[i].message.state.velocity - commands[i - 1].message.state.velocity).cwiseAbs().maxCoeff();
    ASSERT_LT(dv,
              0.6 * 9.80665 * 0.011 * (commands[i].message.sequence_number - commands[i - 1].message.sequence_number));
  }

  // Fresh input again: ENGAGING, then ACTIVE.
  observer.clear();
  ChildProcess again(OTOLITH_BINARY, {"sim", "--csv", path, "--rate", "200", "--config", config},
                     temp_path("sim63b.log"));
  EXPECT_TRUE(wait_until([&] { return saw_mode(observer, CueingMode::kEngaging); }, 10.0)) << server.log();
  EXPECT_TRUE(wait_until([&] { return saw_mode(observer, CueingMode::kActive); }, 10.0)) << server.log();
  again.wait(30.0);
  server.signal(SIGTERM);
  EXPECT_EQ(server.wait(40.0), 0) << server.log();
}

TEST(Serve, NanAbsurdAndOutOfOrderSamplesNeverReachThePlatform) {
  const int domain = 64;
  Observer observer(domain);
  observer.participant().advertise_vehicle_state("otolith/vehicle_state");
  // The stream below is fed by this test's thread every 10 ms; a stall of it beyond the default
  // 100 ms input timeout on a loaded machine would park the platform, which is not what this test is
  // about (stale input parking: cueing_engine_test, bridge_test): 1 s.
  const std::string config = test_config(domain, "loop:\n  input_timeout_ms: 1000\n");
  ChildProcess server(OTOLITH_BINARY, serve_args(config), temp_path("serve64.log"));
  ASSERT_TRUE(wait_until([&] { return !observer.commands().empty(); }, 15.0)) << server.log();
  ASSERT_TRUE(wait_until([&] { return observer.participant().vehicle_state_subscribers() > 0; }, 10.0));

  // GIVEN a vehicle at rest: the server engages and the command stays at neutral.
  std::uint64_t seq = 1000;
  for (int k = 0; k < 300 && !saw_mode(observer, CueingMode::kActive); ++k) {
    observer.participant().write(at_rest(++seq));
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_TRUE(saw_mode(observer, CueingMode::kActive)) << server.log();
  observer.clear();

  // WHEN every other sample is poisoned: NaN, infinite, absurd (100 g), or a hard braking sample
  // carrying an old sequence number
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (int k = 0; k < 300; ++k) {
    observer.participant().write(at_rest(++seq));
    server::VehicleMessage bad = at_rest(++seq);
    switch (k % 4) {
      case 0:
        bad.sample.specific_force.x() = nan;
        break;
      case 1:
        bad.sample.angular_velocity.z() = std::numeric_limits<double>::infinity();
        break;
      case 2:
        bad.sample.specific_force.x() = -981.0;
        break;
      case 3:
        bad.sequence_number = seq - 50;
        bad.sample.specific_force.x() = -8.0;
        break;
    }
    observer.participant().write(bad);
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  const std::int64_t end_ns = server::monotonic_ns();  // after this the input goes stale, on purpose
  std::this_thread::sleep_for(std::chrono::milliseconds(300));

  // THEN the platform never moved and stayed ACTIVE, and the rejections were counted.
  const auto commands = observer.commands();
  ASSERT_GT(commands.size(), 200u);
  for (const auto& c : commands) {
    ASSERT_TRUE(c.message.state.all_finite());
    ASSERT_LT(c.message.state.pose.cwiseAbs().maxCoeff(), 1e-9);
    if (c.receive_ns > end_ns) continue;
    ASSERT_EQ(c.message.mode, CueingMode::kActive) << "command " << c.message.sequence_number << "\n" << server.log();
  }
  const auto statuses = observer.statuses();
  ASSERT_FALSE(statuses.empty());
  EXPECT_GE(statuses.back().rejected_samples, 200u);
  server.signal(SIGTERM);
  EXPECT_EQ(server.wait(20.0), 0) << server.log();
}

TEST(Serve, SigtermParksSmoothlyPublishesNeutralAndExitsZero) {
  const int domain = 65;
  Observer observer(domain);
  const std::string config = test_config(domain, "engage:\n  engage_time_s: 0.3\n");
  ChildProcess server(OTOLITH_BINARY, serve_args(config), temp_path("serve65.log"));
  ASSERT_TRUE(wait_until([&] { return !observer.commands().empty(); }, 15.0)) << server.log();
  ChildProcess sim(OTOLITH_BINARY, {"sim", "--scenario", "steady-corner", "--config", config}, temp_path("sim65.log"));
  // Wait until the platform is well tilted in the corner.
  ASSERT_TRUE(wait_until(
      [&] {
        const auto c = observer.commands();
        return !c.empty() && std::abs(c.back().message.state.pose(3)) > 5 * kDeg;
      },
      40.0))
      << server.log();
  server.signal(SIGTERM);
  ASSERT_EQ(server.wait(45.0), 0) << server.log();
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  const auto commands = observer.commands();
  ASSERT_FALSE(commands.empty());
  const auto& last = commands.back().message;
  EXPECT_EQ(last.mode, CueingMode::kParked);
  EXPECT_EQ(last.state.pose.norm(), 0.0);
  EXPECT_NE(server.log().find("parked and stopped"), std::string::npos) << server.log();
  sim.signal(SIGTERM);
  EXPECT_EQ(sim.wait(10.0), 0) << sim.log();
}

TEST(Cli, BadArgumentsAndBadFilesGiveOneLineAndExitTwo) {
  struct Case {
    std::vector<std::string> args;
    std::string expect;
  };
  const std::string bad_config = write_temp_file("bad.yaml", "loop:\n  rate_hz: 5000\n");
  const std::string bad_csv = write_temp_file("bad.csv", "t,f_x\n0,1\n");
  const std::vector<Case> cases = {
      {{"serve", "--bogus"}, "unknown argument '--bogus'"},
      {{"serve", "--config", bad_config}, "bad.yaml:2:12: loop.rate_hz: must be in [10, 2000] Hz (got 5000)"},
      {{"serve", "--demo", "nowhere"}, "unknown scenario 'nowhere'"},
      {{"sim"}, "give exactly one of --scenario NAME, --csv FILE or --mcap FILE"},
      {{"sim", "--csv", bad_csv}, "bad.csv:1: missing required column"},
      {{"sim", "--scenario", "slalom", "--rate", "fast"}, "--rate must be a number"},
      {{"frobnicate"}, "unknown command 'frobnicate'"},
  };
  int i = 0;
  for (const auto& c : cases) {
    ChildProcess p(OTOLITH_BINARY, c.args, temp_path("cli" + std::to_string(i++) + ".log"));
    EXPECT_EQ(p.wait(20.0), 2) << c.expect;
    const std::string log = p.log();
    EXPECT_NE(log.find(c.expect), std::string::npos) << log;
    EXPECT_EQ(std::count(log.begin(), log.end(), '\n'), 1) << log;
  }
  for (const std::string command : {"serve", "sim", "scenarios", "algorithms"}) {
    ChildProcess p(OTOLITH_BINARY, {command, "--help"}, temp_path("help-" + command + ".log"));
    EXPECT_EQ(p.wait(10.0), 0) << command;
    if (command == "sim") {  // the synopsis names every option (it left out --config and three more)
      std::ifstream out(temp_path("help-sim.log") + ".out");  // stdout (ChildProcess::log() is stderr)
      const std::string log{std::istreambuf_iterator<char>(out), std::istreambuf_iterator<char>()};
      const std::string synopsis = log.substr(0, log.find("options:"));
      EXPECT_NE(synopsis.find("usage: otolith sim"), std::string::npos) << log;
      for (const char* option : {"--scenario", "--csv", "--mcap", "--rate", "--loop", "--domain", "--config",
                                 "--preview", "--preview-rate", "--preview-fault", "--no-driver-input"})
        EXPECT_NE(synopsis.find(option), std::string::npos) << option << " missing from: " << synopsis;
    }
  }
}

// A second DDS vendor against the real server: tests/peer/cyclone_peer.c (Cyclone DDS, written
// only from docs/reference/dds.md, default QoS) publishes a braking manoeuvre and records the
// commands.
#include <gtest/gtest.h>

#include <signal.h>
#include <stdlib.h>

#include <fstream>
#include <map>
#include <sstream>

#include "controllers/kinematics/hexapod.hpp"

#include "dds_harness.hpp"

using namespace otolith::testing;

TEST(Interop, CycloneDdsPeerDrivesTheServerAndReceivesItsCommands) {
  const std::string peer = OTOLITH_CYCLONE_PEER;
  if (peer.empty()) GTEST_SKIP() << "Cyclone DDS not installed: peer not built";
  const int domain = 66;
  const std::string config = test_config(domain, "engage:\n  engage_time_s: 0.3\n");
  ChildProcess server(OTOLITH_BINARY, serve_args(config), temp_path("serve66.log"));
  // Wait for the server to be up: our own observer sees its commands.
  {
    Observer observer(domain);
    ASSERT_TRUE(wait_until([&] { return !observer.commands().empty(); }, 15.0)) << server.log();
  }
  setenv("CYCLONEDDS_URI", "file://" OTOLITH_SOURCE_DIR "/tests/peer/cyclone-loopback.xml", 1);
  const std::string csv = temp_path("peer66.csv");
  const std::string actuator_csv = temp_path("peer66-actuators.csv");
  const std::int64_t peer_start = otolith::server::monotonic_ns();
  ChildProcess p(peer,
                 {"--domain", std::to_string(domain), "--duration", "8", "--publish", "brake", "--record", csv,
                  "--record-actuators", actuator_csv},
                 temp_path("peer66.log"));
  ASSERT_EQ(p.wait(30.0), 0) << p.log();
  server.signal(SIGTERM);
  EXPECT_EQ(server.wait(40.0), 0) << server.log();

  // recv_ns,sequence_number,stamp_ns,source_stamp_ns,mode,x,y,z,roll,pitch,...
  std::ifstream in(csv);
  std::string line;
  std::getline(in, line);
  int rows = 0, active = 0;
  std::map<std::uint64_t, std::vector<double>> commands;  // by sequence number
  double level_before_onset = 0.0, min_pitch_after = 0.0;
  while (std::getline(in, line)) {
    std::stringstream s(line);
    std::string cell;
    std::vector<double> v;
    while (std::getline(s, cell, ',')) v.push_back(std::stod(cell));
    ASSERT_GE(v.size(), 10u) << line;
    ++rows;
    commands[static_cast<std::uint64_t>(v[1])] = v;
    const double t = (v[0] - static_cast<double>(peer_start)) * 1e-9;  // peer's clock ≈ ours: same host
    if (static_cast<int>(v[4]) == 2) ++active;
    if (t < 1.8) level_before_onset = std::max(level_before_onset, std::abs(v[9]));
    if (t > 2.0) min_pitch_after = std::min(min_pitch_after, v[9]);
  }
  EXPECT_GT(rows, 400);    // ~100 Hz for most of 8 s (discovery takes up to ~1 s)
  EXPECT_GT(active, 200);  // the server engaged on the peer's VehicleState
  EXPECT_LT(level_before_onset, 0.5 * M_PI / 180);
  EXPECT_LT(min_pitch_after, -3.0 * M_PI / 180);  // braking at 6 m/s² → nose down

  // ActuatorCommand (docs/reference/dds.md#actuatorcommand-out), received by Cyclone: every one
  // pairs with the PlatformCommand of its sequence number, and its legs are that command's inverse
  // kinematics (the server runs the default hexapod: the test config says nothing of
  // platform.kinematics).
  const auto hexapod = otolith::kinematics::default_hexapod();
  std::ifstream act(actuator_csv);
  std::getline(act, line);
  int paired = 0, actuator_rows = 0;
  double worst_length = 0.0, worst_velocity = 0.0, swing = 0.0;
  while (std::getline(act, line)) {
    std::stringstream s(line);
    std::string cell;
    std::vector<double> v;
    while (std::getline(s, cell, ',')) v.push_back(std::stod(cell));
    ASSERT_EQ(v.size(), 23u) << line;
    ++actuator_rows;
    const auto it = commands.find(static_cast<std::uint64_t>(v[1]));
    if (it == commands.end()) continue;  // its PlatformCommand arrived before the peer matched
    const std::vector<double>& c = it->second;
    ASSERT_EQ(c[2], v[2]) << "stamp_ns of sequence " << v[1];
    ASSERT_EQ(c[4], v[4]) << "mode of sequence " << v[1];
    otolith::PlatformState state;
    for (int i = 0; i < 6; ++i) {
      state.pose(i) = c[5 + i];
      state.velocity(i) = c[11 + i];
      state.acceleration(i) = c[17 + i];
    }
    const otolith::kinematics::LegState legs = otolith::kinematics::legs(hexapod, state);
    for (int i = 0; i < 6; ++i) {
      worst_length = std::max(worst_length, std::abs(v[5 + i] - legs.length(i)));
      worst_velocity = std::max(worst_velocity, std::abs(v[11 + i] - legs.velocity(i)));
      swing = std::max(swing, std::abs(v[5 + i] - 2.5677));  // the legs did move off neutral
    }
    ++paired;
  }
  EXPECT_GT(actuator_rows, 400);
  EXPECT_GT(paired, 400);
  EXPECT_LT(worst_length, 1e-9);
  EXPECT_LT(worst_velocity, 1e-9);
  EXPECT_GT(swing, 0.005);
}

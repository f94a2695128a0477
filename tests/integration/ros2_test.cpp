// ROS 2 on the wire, through the real binary: a Fast DDS peer and a Cyclone DDS peer with ROS 2's
// type names, topics and QoS (tests/peer/ros2_fastdds_peer.cpp, cyclone_ros2_peer.c) publish
// sensor_msgs/msg/Imu (and nav_msgs/msg/Odometry) of a known manoeuvre in REP-103; the server runs
// with dds.input: ros2_imu. Checked against signs derived by hand
// (docs/reference/dds.md#ros-2-on-the-wire):
//   the input as the engine received it (/api/status input.vehicle, our frame x forward, y right,
//   z down): f = C·a_ros, ω = C·ω_ros with C = diag(1, −1, −1);
//   the platform command's direction: what the cueing must do for that manoeuvre —
//     accelerate: surge acceleration forward at the onset (+x), pitch nose-up (+θ: tilt puts g·sinθ
//                 along +x, the sustained forward force);
//     brake:      surge backwards at the onset (−x), pitch nose-down (−θ);
//     turn right: sway towards the right at the onset (+y, the centripetal force points right),
//                 roll left side down (−φ: f_y ≈ −g·φ must be > 0), yaw right (+ψ̇).
// Then the outputs (dds.ros2.publish) read back by a ROS 2 subscriber against the native
// PlatformCommand / ActuatorCommand with the frame conversion written out independently.
#include <gtest/gtest.h>

#include <signal.h>
#include <stdlib.h>
#include <time.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <fstream>
#include <map>
#include <sstream>

#include "http_client.hpp"

using namespace otolith::testing;

namespace {

enum class Peer { kFastDds, kCyclone };
enum class Manoeuvre { kAccelerate, kBrake, kTurnRight };
const char* name(Manoeuvre m) {
  return m == Manoeuvre::kAccelerate ? "accelerate" : m == Manoeuvre::kBrake ? "brake" : "turn-right";
}
constexpr double kRestS = 2.0, kDurationS = 4.5, kDeg = M_PI / 180.0;

std::int64_t realtime_ns() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

std::string ros2_config(int domain, int port, const std::string& ros2_yaml) {
  return write_temp_file("otolith-ros2-" + std::to_string(domain) + ".yaml",
                         "dds:\n  domain: " + std::to_string(domain) +
                             "\n  profile_file: " OTOLITH_SOURCE_DIR
                             "/config/dds-loopback.xml\n  profile: otolith_loopback\n  input: ros2_imu\n  ros2:\n" +
                             ros2_yaml +
                             "engage:\n  engage_time_s: 0.3\nhttp:\n  listen: 127.0.0.1:" + std::to_string(port) +
                             "\n  sessions_dir: " + temp_path("ros2-sessions-" + std::to_string(domain)) + "\n");
}

struct InputSeen {  // /api/status input.vehicle during the manoeuvre's steady part
  Eigen::Vector3d f = Eigen::Vector3d::Zero(), w = Eigen::Vector3d::Zero(), euler = Eigen::Vector3d::Zero(),
                  v = Eigen::Vector3d::Zero();
  int samples = 0;
};

struct RunResult {
  std::vector<ReceivedCommand> commands;
  std::vector<otolith::server::ActuatorMessage> actuators;
  std::int64_t start_stamp_ns = 0;
  InputSeen input;
  nlohmann::json final_status;
  std::string server_log, peer_log;
};

RunResult run(Peer peer, Manoeuvre manoeuvre, int domain, int port, const std::string& qos, bool odometry,
              const std::string& record_outputs = "") {
  RunResult r;
  std::string ros2_yaml = "    imu_topic: /imu\n";
  if (odometry) ros2_yaml += "    odometry_topic: /odom\n";
  if (!record_outputs.empty()) ros2_yaml += "    publish: true\n";
  const std::string config = ros2_config(domain, port, ros2_yaml);
  ChildProcess server(OTOLITH_BINARY, serve_args(config), temp_path("ros2-serve-" + std::to_string(domain) + ".log"));
  Observer observer(domain);
  std::mutex mutex;
  observer.participant().subscribe_actuator_command("otolith/actuator_command",
                                                    [&](const otolith::server::ActuatorMessage& m) {
                                                      std::lock_guard<std::mutex> lock(mutex);
                                                      r.actuators.push_back(m);
                                                    });
  EXPECT_TRUE(wait_until([&] { return !observer.commands().empty(); }, 20.0)) << server.log();

  std::vector<std::string> args = {"--domain",    std::to_string(domain),
                                   "--manoeuvre", name(manoeuvre),
                                   "--duration",  std::to_string(kDurationS),
                                   "--rest",      std::to_string(kRestS),
                                   "--qos",       qos};
  std::string program;
  if (peer == Peer::kFastDds) {
    program = OTOLITH_ROS2_FASTDDS_PEER;
    setenv("OTOLITH_LOOPBACK_PROFILE", OTOLITH_SOURCE_DIR "/config/dds-loopback.xml", 1);
    if (odometry) args.insert(args.end(), {"--odometry-topic", "rt/odom"});
    if (!record_outputs.empty()) args.insert(args.end(), {"--record-outputs", record_outputs, "--bad-every", "25"});
  } else {
    program = OTOLITH_CYCLONE_ROS2_PEER;
    setenv("CYCLONEDDS_URI", "file://" OTOLITH_SOURCE_DIR "/tests/peer/cyclone-loopback.xml", 1);
  }
  ChildProcess p(program, args, temp_path("ros2-peer-" + std::to_string(domain) + ".log"));
  // Poll the input as the engine saw it while the manoeuvre is steady: from 0.6 s after its onset
  // (the peer's t = 0 is in its log once it has matched the server's reader) to its end.
  std::int64_t start = 0;
  for (int i = 0; i < 600 && p.running(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    if (start == 0) {
      const std::string log = p.log();
      const auto at = log.find("start_stamp_ns=");
      if (at == std::string::npos || log.find('\n', at) == std::string::npos) continue;
      start = std::stoll(log.substr(at + 15));
    }
    const double t = static_cast<double>(realtime_ns() - start) * 1e-9;
    if (t < kRestS + 0.6 || t > kDurationS - 0.1) continue;
    try {
      const auto status = get(port, "/api/status").js();
      if (status["mode"] != "ACTIVE") continue;
      const auto& v = status["input"]["vehicle"];
      auto vec = [](const nlohmann::json& j) { return Eigen::Vector3d(j[0], j[1], j[2]); };
      r.input.f += vec(v["specific_force"]);
      r.input.w += vec(v["angular_velocity"]);
      r.input.euler = vec(v["euler"]);  // the newest: the angles grow through the manoeuvre
      r.input.v += vec(v["velocity"]);
      ++r.input.samples;
    } catch (...) {
    }
  }
  EXPECT_EQ(p.wait(30.0), 0) << p.log();
  r.peer_log = p.log();
  const auto at = r.peer_log.find("start_stamp_ns=");
  if (at != std::string::npos) r.start_stamp_ns = std::stoll(r.peer_log.substr(at + 15));
  if (r.input.samples > 0) {
    r.input.f /= r.input.samples;
    r.input.w /= r.input.samples;
    r.input.v /= r.input.samples;
  }
  r.final_status = get(port, "/api/status").js();
  server.signal(SIGTERM);
  EXPECT_EQ(server.wait(40.0), 0) << server.log();
  r.server_log = server.log();
  r.commands = observer.commands();
  std::lock_guard<std::mutex> lock(mutex);
  return r;
}

// Time of a command since the manoeuvre's onset, from the stamp of the input it was computed from.
double tau(const RunResult& r, const ReceivedCommand& c) {
  return static_cast<double>(c.message.source_stamp_ns - r.start_stamp_ns) * 1e-9 - kRestS;
}

struct Cue {
  double onset_surge_acc = 0, onset_sway_acc = 0, yaw_rate = 0;  // means over the onset
  int onset_commands = 0;
  // The platform's velocity at the first command 0.3..1 s into the manoeuvre: the integral of the
  // onset acceleration, robust to a stall of the loaded machine during the onset window.
  double onset_surge_velocity = 0, onset_sway_velocity = 0;
  bool have_onset_velocity = false;
  double max_pitch = 0, min_pitch = 0, max_roll = 0, min_roll = 0;
  int active = 0;
};

Cue cue(const RunResult& r) {
  Cue c;
  int onset = 0, yaw = 0;
  for (const auto& rc : r.commands) {
    const auto& m = rc.message;
    if (m.source_stamp_ns == 0 || m.mode != otolith::cueing::CueingMode::kActive) continue;
    ++c.active;
    const double t = tau(r, rc);
    if (t < 0.0) continue;
    if (t < 0.3) {
      c.onset_surge_acc += m.state.acceleration(0);
      c.onset_sway_acc += m.state.acceleration(1);
      ++onset;
    } else if (t < 1.0 && !c.have_onset_velocity) {
      c.onset_surge_velocity = m.state.velocity(0);
      c.onset_sway_velocity = m.state.velocity(1);
      c.have_onset_velocity = true;
    }
    if (t > 0.2 && t < 0.8) {
      c.yaw_rate += m.state.velocity(5);
      ++yaw;
    }
    c.max_pitch = std::max(c.max_pitch, m.state.pose(4));
    c.min_pitch = std::min(c.min_pitch, m.state.pose(4));
    c.max_roll = std::max(c.max_roll, m.state.pose(3));
    c.min_roll = std::min(c.min_roll, m.state.pose(3));
  }
  c.onset_commands = onset;
  if (onset > 0) {
    c.onset_surge_acc /= onset;
    c.onset_sway_acc /= onset;
  }
  if (yaw > 0) c.yaw_rate /= yaw;
  return c;
}

void print_row(const char* input, Manoeuvre m, const RunResult& r, const Cue& c) {
  std::printf(
      "SIGN-TABLE %s %s: input f=(%+.2f %+.2f %+.2f) w=(%+.3f %+.3f %+.3f) euler=(%+.3f %+.3f %+.3f) "
      "v=(%+.2f %+.2f %+.2f) | onset (%d commands) surge acc %+.3f sway acc %+.3f, then velocity surge %+.3f "
      "sway %+.3f, yaw rate %+.4f | pitch [%+.2f, %+.2f] deg roll [%+.2f, %+.2f] deg\n",
      input, name(m), r.input.f.x(), r.input.f.y(), r.input.f.z(), r.input.w.x(), r.input.w.y(), r.input.w.z(),
      r.input.euler.x(), r.input.euler.y(), r.input.euler.z(), r.input.v.x(), r.input.v.y(), r.input.v.z(),
      c.onset_commands, c.onset_surge_acc, c.onset_sway_acc, c.onset_surge_velocity, c.onset_sway_velocity, c.yaw_rate,
      c.min_pitch / kDeg, c.max_pitch / kDeg, c.min_roll / kDeg, c.max_roll / kDeg);
}

// The hand-derived expectations. Input in our frame (C·REP-103 of tests/peer/ros2_manoeuvre.h).
void check_input(Manoeuvre m, const InputSeen& in, bool odometry) {
  ASSERT_GT(in.samples, 3);
  EXPECT_NEAR(in.f.z(), -9.80665, 0.05);  // +9.81 up at rest in REP-103 → −g along our z (down)
  switch (m) {
    case Manoeuvre::kAccelerate:
      EXPECT_NEAR(in.f.x(), 3.0, 0.05);
      EXPECT_NEAR(in.w.y(), 0.02, 0.002);  // nose pitching up: −y in FLU, +q here
      EXPECT_GT(in.euler.y(), 0.0);        // nose up
      break;
    case Manoeuvre::kBrake:
      EXPECT_NEAR(in.f.x(), -6.0, 0.05);
      EXPECT_NEAR(in.w.y(), -0.02, 0.002);
      EXPECT_LT(in.euler.y(), 0.0);  // nose down
      break;
    case Manoeuvre::kTurnRight:
      EXPECT_NEAR(in.f.y(), 4.0, 0.05);     // towards the right: −y in FLU, +y here
      EXPECT_NEAR(in.w.z(), 0.4, 0.01);     // clockwise from above: −z in FLU (z up), +r here (z down)
      EXPECT_NEAR(in.w.x(), -0.02, 0.002);  // left side going down: −x in both
      EXPECT_GT(in.euler.z(), 0.0);         // heading turned right
      EXPECT_LT(in.euler.x(), 0.0);         // rolled left side down
      break;
  }
  if (odometry) {
    EXPECT_GT(in.v.x(), 1.0);           // forward
    EXPECT_NEAR(in.v.y(), -0.5, 0.01);  // +0.5 left in FLU → −0.5 (y right)
    EXPECT_NEAR(in.v.z(), -0.2, 0.01);  // +0.2 up → −0.2 (z down)
  } else {
    EXPECT_EQ(in.v, Eigen::Vector3d::Zero());
  }
}

void check_cue(Manoeuvre m, const Cue& c) {
  EXPECT_GT(c.active, 200);
  ASSERT_TRUE(c.have_onset_velocity);
  const double tilt = 1.0 * kDeg, quiet = 0.5 * kDeg;
  const bool onset_seen = c.onset_commands >= 5;  // the loaded machine may stall through the 0.3 s window
  switch (m) {
    case Manoeuvre::kAccelerate:
      if (onset_seen) EXPECT_GT(c.onset_surge_acc, 0.05);
      EXPECT_GT(c.onset_surge_velocity, 0.01);
      EXPECT_GT(c.max_pitch, tilt);
      EXPECT_GT(c.min_pitch, -quiet);
      EXPECT_LT(std::max(c.max_roll, -c.min_roll), quiet);
      break;
    case Manoeuvre::kBrake:
      if (onset_seen) EXPECT_LT(c.onset_surge_acc, -0.05);
      EXPECT_LT(c.onset_surge_velocity, -0.01);
      EXPECT_LT(c.min_pitch, -tilt);
      EXPECT_LT(c.max_pitch, quiet);
      EXPECT_LT(std::max(c.max_roll, -c.min_roll), quiet);
      break;
    case Manoeuvre::kTurnRight:
      if (onset_seen) EXPECT_GT(c.onset_sway_acc, 0.05);
      EXPECT_GT(c.onset_sway_velocity, 0.01);
      EXPECT_LT(c.min_roll, -tilt);
      EXPECT_LT(c.max_roll, quiet);
      EXPECT_GT(c.yaw_rate, 0.0);
      break;
  }
}

void manoeuvre_test(Peer peer, Manoeuvre m, int domain, int port, const std::string& qos, bool odometry) {
  if (peer == Peer::kCyclone && std::string(OTOLITH_CYCLONE_ROS2_PEER).empty())
    GTEST_SKIP() << "Cyclone DDS not installed: peer not built";
  const RunResult r = run(peer, m, domain, port, qos, odometry);
  ASSERT_NE(r.start_stamp_ns, 0) << r.peer_log;
  const Cue c = cue(r);
  print_row(peer == Peer::kCyclone ? "cyclone-imu" : odometry ? "fastdds-imu+odometry" : "fastdds-imu", m, r, c);
  {  // A measurement, not a check: Imu header.stamp (CLOCK_REALTIME) → PlatformCommand received here.
    timespec rt{}, mono{};
    clock_gettime(CLOCK_REALTIME, &rt);
    clock_gettime(CLOCK_MONOTONIC, &mono);
    const std::int64_t offset =
        (static_cast<std::int64_t>(rt.tv_sec) - mono.tv_sec) * 1'000'000'000 + (rt.tv_nsec - mono.tv_nsec);
    std::vector<double> ages;
    for (const auto& rc : r.commands)
      if (rc.message.source_stamp_ns != 0 && rc.message.mode == otolith::cueing::CueingMode::kActive)
        ages.push_back(static_cast<double>(rc.receive_ns + offset - rc.message.source_stamp_ns) * 1e-6);
    std::sort(ages.begin(), ages.end());
    if (!ages.empty())
      std::printf("ROS2-AGE %s: Imu stamp -> PlatformCommand received, median %.2f ms, p99 %.2f ms (%zu commands)\n",
                  name(m), ages[ages.size() / 2], ages[ages.size() * 99 / 100], ages.size());
  }
  check_input(m, r.input, odometry);
  check_cue(m, c);
  EXPECT_EQ(r.final_status["input"]["source"], "ros2_imu");
  EXPECT_EQ(r.final_status["input"]["rejected"], 0);
  EXPECT_EQ(r.final_status["input"]["foreign_samples"], 0);
}
}  // namespace

// Fast DDS, ROS 2's default QoS (reliable, keep last 10).
TEST(Ros2Input, FastDdsImuAccelerate) {
  manoeuvre_test(Peer::kFastDds, Manoeuvre::kAccelerate, 190, 18300, "default", false);
}
TEST(Ros2Input, FastDdsImuBrake) {
  manoeuvre_test(Peer::kFastDds, Manoeuvre::kBrake, 191, 18301, "default", false);
}
TEST(Ros2Input, FastDdsImuTurnRight) {
  manoeuvre_test(Peer::kFastDds, Manoeuvre::kTurnRight, 192, 18302, "default", false);
}
// Cyclone DDS, ROS 2's sensor-data QoS (best effort, keep last 5).
TEST(Ros2Input, CycloneImuAccelerate) {
  manoeuvre_test(Peer::kCyclone, Manoeuvre::kAccelerate, 193, 18303, "sensor", false);
}
TEST(Ros2Input, CycloneImuBrake) {
  manoeuvre_test(Peer::kCyclone, Manoeuvre::kBrake, 194, 18304, "sensor", false);
}
TEST(Ros2Input, CycloneImuTurnRight) {
  manoeuvre_test(Peer::kCyclone, Manoeuvre::kTurnRight, 195, 18305, "sensor", false);
}
// Imu + Odometry from Fast DDS with the sensor-data QoS.
TEST(Ros2Input, FastDdsImuOdometryAccelerate) {
  manoeuvre_test(Peer::kFastDds, Manoeuvre::kAccelerate, 196, 18306, "sensor", true);
}
TEST(Ros2Input, FastDdsImuOdometryBrake) {
  manoeuvre_test(Peer::kFastDds, Manoeuvre::kBrake, 197, 18307, "sensor", true);
}
TEST(Ros2Input, FastDdsImuOdometryTurnRight) {
  manoeuvre_test(Peer::kFastDds, Manoeuvre::kTurnRight, 198, 18308, "sensor", true);
}

namespace {
std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> cells;
  std::stringstream s(line);
  std::string cell;
  while (std::getline(s, cell, ',')) cells.push_back(cell);
  return cells;
}

// REP-103 orientation of our Euler angles, written out independently of the server's matrix
// conjugation: C = diag(1, −1, −1) turns (φ, θ, ψ) into the REP-103 Z-Y-X angles (φ, −θ, −ψ),
// and q = qz(ψ')·qy(θ')·qx(φ') by the half-angle product.
Eigen::Quaterniond expected_orientation(const Eigen::Vector3d& e) {
  const double r = e.x() / 2, p = -e.y() / 2, y = -e.z() / 2;
  return Eigen::Quaterniond(std::cos(r) * std::cos(p) * std::cos(y) + std::sin(r) * std::sin(p) * std::sin(y),
                            std::sin(r) * std::cos(p) * std::cos(y) - std::cos(r) * std::sin(p) * std::sin(y),
                            std::cos(r) * std::sin(p) * std::cos(y) + std::sin(r) * std::cos(p) * std::sin(y),
                            std::cos(r) * std::cos(p) * std::sin(y) - std::sin(r) * std::sin(p) * std::cos(y));
}

// The angular velocity in the neutral frame from Z-Y-X Euler rates: ω = ψ̇·ẑ + θ̇·Rz(ψ)ŷ +
// φ̇·Rz(ψ)Ry(θ)x̂ (each rate about its own intermediate axis), in our axes; then C·ω.
Eigen::Vector3d expected_angular_velocity(const Eigen::Vector3d& e, const Eigen::Vector3d& rate) {
  const Eigen::Matrix3d rz = Eigen::AngleAxisd(e.z(), Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Matrix3d ry = Eigen::AngleAxisd(e.y(), Eigen::Vector3d::UnitY()).toRotationMatrix();
  const Eigen::Vector3d w = rate.z() * Eigen::Vector3d::UnitZ() + rate.y() * (rz * Eigen::Vector3d::UnitY()) +
                            rate.x() * (rz * ry * Eigen::Vector3d::UnitX());
  return {w.x(), -w.y(), -w.z()};
}
}  // namespace

// PoseStamped, TwistStamped and JointState as a ROS 2 subscriber (Fast DDS, reliable) receives them,
// against the native PlatformCommand / ActuatorCommand of the same input stamp. The peer also sends
// a NaN linear_acceleration every 25th sample: each is refused by the gate and none reaches a command.
TEST(Ros2Output, PoseTwistAndJointStateAreTheNativeCommandsInRep103) {
  const std::string csv = temp_path("ros2-outputs.csv");
  const int domain = 199, port = 18309;
  // With --record-outputs run() also passes --bad-every 25.
  const RunResult r = run(Peer::kFastDds, Manoeuvre::kTurnRight, domain, port, "default", false, csv);
  ASSERT_NE(r.start_stamp_ns, 0) << r.peer_log;
  // Native commands by their input stamp (only stamps used by exactly one command pair uniquely).
  std::map<std::int64_t, int> uses;
  for (const auto& c : r.commands) ++uses[c.message.source_stamp_ns];
  std::map<std::int64_t, otolith::server::CommandMessage> native;
  std::map<std::uint64_t, std::int64_t> stamp_of_sequence;
  for (const auto& c : r.commands) {
    EXPECT_TRUE(c.message.state.all_finite());
    if (c.message.source_stamp_ns != 0 && uses[c.message.source_stamp_ns] == 1) {
      native[c.message.source_stamp_ns] = c.message;
      stamp_of_sequence[c.message.sequence_number] = c.message.source_stamp_ns;
    }
  }
  std::map<std::int64_t, otolith::server::ActuatorMessage> legs;
  for (const auto& a : r.actuators) {
    const auto it = stamp_of_sequence.find(a.sequence_number);
    if (it != stamp_of_sequence.end()) legs[it->second] = a;
  }

  std::ifstream in(csv);
  std::string line;
  int poses = 0, twists = 0, joints = 0;
  double worst_position = 0, worst_angle = 0, worst_linear = 0, worst_angular = 0, worst_leg = 0, worst_leg_rate = 0;
  double max_roll = 0, max_yaw_rate = 0;
  while (std::getline(in, line)) {
    const auto v = split(line);
    ASSERT_GE(v.size(), 2u) << line;
    const auto it = native.find(std::stoll(v[1]));
    if (it == native.end()) continue;
    const auto& s = it->second.state;
    if (v[0] == "pose") {
      ASSERT_EQ(v.size(), 10u) << line;
      EXPECT_EQ(v[9], "otolith_neutral");
      const Eigen::Vector3d p(std::stod(v[2]), std::stod(v[3]), std::stod(v[4]));
      worst_position = std::max(worst_position, (p - Eigen::Vector3d(s.pose(0), -s.pose(1), -s.pose(2))).norm());
      const Eigen::Quaterniond q(std::stod(v[8]), std::stod(v[5]), std::stod(v[6]), std::stod(v[7]));
      worst_angle = std::max(worst_angle, q.angularDistance(expected_orientation(s.euler())));
      max_roll = std::max(max_roll, std::abs(s.pose(3)));
      ++poses;
    } else if (v[0] == "twist") {
      ASSERT_EQ(v.size(), 9u) << line;
      const Eigen::Vector3d lin(std::stod(v[2]), std::stod(v[3]), std::stod(v[4]));
      const Eigen::Vector3d ang(std::stod(v[5]), std::stod(v[6]), std::stod(v[7]));
      worst_linear =
          std::max(worst_linear, (lin - Eigen::Vector3d(s.velocity(0), -s.velocity(1), -s.velocity(2))).norm());
      worst_angular = std::max(worst_angular, (ang - expected_angular_velocity(s.euler(), s.euler_rate())).norm());
      max_yaw_rate = std::max(max_yaw_rate, std::abs(s.velocity(5)));
      ++twists;
    } else if (v[0] == "joints") {
      ASSERT_EQ(v.size(), 21u) << line;
      for (int i = 0; i < 6; ++i) EXPECT_EQ(v[2 + i], "leg" + std::to_string(i + 1));
      EXPECT_EQ(v[20], "0");  // no effort
      const auto l = legs.find(it->first);
      if (l == legs.end()) continue;
      for (int i = 0; i < 6; ++i) {  // std::to_string: 6 decimals
        worst_leg = std::max(worst_leg, std::abs(std::stod(v[8 + i]) - l->second.legs.length(i)));
        worst_leg_rate = std::max(worst_leg_rate, std::abs(std::stod(v[14 + i]) - l->second.legs.velocity(i)));
      }
      ++joints;
    }
  }
  std::printf(
      "ROS2-OUTPUT poses %d twists %d joints %d: worst |dp| %.3g m, angle %.3g rad, |dv| %.3g m/s, "
      "|dw| %.3g rad/s, leg %.3g m, leg rate %.3g m/s (max |roll| %.2f deg, |yaw rate| %.3f rad/s)\n",
      poses, twists, joints, worst_position, worst_angle, worst_linear, worst_angular, worst_leg, worst_leg_rate,
      max_roll / kDeg, max_yaw_rate);
  EXPECT_GT(poses, 200);
  EXPECT_GT(twists, 200);
  EXPECT_GT(joints, 200);
  EXPECT_GT(max_roll, 1.0 * kDeg);  // the comparison covered real motion
  EXPECT_GT(max_yaw_rate, 0.01);
  EXPECT_LT(worst_position, 1e-12);
  EXPECT_LT(worst_angle, 1e-9);
  EXPECT_LT(worst_linear, 1e-12);
  EXPECT_LT(worst_angular, 1e-12);
  EXPECT_LT(worst_leg, 1e-6);
  EXPECT_LT(worst_leg_rate, 1e-6);
  // Every 25th Imu sample carried a NaN: each one refused (reliable on loopback: all delivered).
  const auto published = r.peer_log.find("published=");
  ASSERT_NE(published, std::string::npos) << r.peer_log;
  const long sent = std::stol(r.peer_log.substr(published + 10));
  EXPECT_EQ(r.final_status["input"]["rejected"].get<long>(), sent / 25);
}

// Configuration: the shipped file loads; every error names file, line and field.
#include <gtest/gtest.h>

#include <sys/stat.h>
#include <unistd.h>

#include <fstream>

#include "server/config/server_config.hpp"
#include "tests/common/scratch_path.hpp"

using otolith::server::ConfigError;
using otolith::server::load_config;

namespace {
using otolith::testing::scratch_path;

std::string write_file(const std::string& name, const std::string& text) {
  const std::string path = scratch_path(name);
  std::ofstream(path) << text;
  return path;
}

// Expects load_config to fail with "FILE:LINE:COL: FIELD: ..." containing `what`.
void expect_error(const std::string& yaml, int line, const std::string& field, const std::string& what) {
  const std::string path = write_file("otolith_config_test.yaml", yaml);
  try {
    load_config(path);
    ADD_FAILURE() << "accepted:\n" << yaml;
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.line(), line) << e.what();
    EXPECT_EQ(e.field(), field) << e.what();
    EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    EXPECT_EQ(std::string(e.what()).rfind(path + ":" + std::to_string(line) + ":", 0), 0u) << e.what();
  }
}
}  // namespace

TEST(ServerConfig, TheShippedConfigurationLoadsWithItsDocumentedValues) {
  const auto c = load_config(OTOLITH_SOURCE_DIR "/config/otolith.yaml");
  EXPECT_EQ(c.loop.rate_hz, 100.0);
  EXPECT_DOUBLE_EQ(c.loop.input_timeout_s, 0.1);
  EXPECT_EQ(c.active_algorithm, "classical");
  EXPECT_EQ(c.dds.vehicle_state_topic, "otolith/vehicle_state");
  EXPECT_NEAR(c.context.limits.dof[4].position_max, 25 * M_PI / 180, 1e-12);
  EXPECT_NEAR(c.context.limits.dof[4].position_min, -23 * M_PI / 180, 1e-12);
  EXPECT_NE(c.dds.profile_file.find("dds-same-host-shm.xml"), std::string::npos);
}

TEST(ServerConfig, AnEmptyFileIsTheDefaults) {
  const auto c = load_config(write_file("empty.yaml", ""));
  EXPECT_EQ(c.loop.rate_hz, 100.0);
  EXPECT_TRUE(c.dds.profile_file.empty());
}

TEST(ServerConfig, UnknownFieldIsNamedWithItsLine) {
  expect_error("loop:\n  rate_hz: 100\n  rate_hertz: 50\n", 3, "loop.rate_hertz", "unknown field");
}

TEST(ServerConfig, OutOfRangeValue) {
  expect_error("loop:\n  rate_hz: 5000\n", 2, "loop.rate_hz", "must be in [10, 2000] Hz (got 5000)");
}

// Issue 27: a vector with named elements may be a mapping by those names; the washouts' tilt pairs
// (pitch, roll) until 2026-12-24, (roll, pitch) now, refuse a list of unequal values (it could be in
// either order) with the file, line and field; a list of equal values, the MPC's (roll, pitch) list
// and any mapping are read as they are.
TEST(ServerConfig, VectorsByElementNameAndTheWashoutsOldTiltOrderRefused) {
  const auto c =
      load_config(write_file("named.yaml",
                             "algorithms:\n  classical:\n    tilt_rate_limit_deg_s: {pitch: 3.5, roll: 2.5}\n"
                             "    tilt_scale: [0.4, 0.4]\n  mpc:\n    tilt_rate_limit_deg_s: [2.0, 3.0]\n"));
  EXPECT_EQ(c.algorithm_parameters.at("classical").vector("tilt_rate_limit_deg_s"), (std::vector<double>{2.5, 3.5}));
  EXPECT_EQ(c.algorithm_parameters.at("classical").vector("tilt_scale"), (std::vector<double>{0.4, 0.4}));
  EXPECT_EQ(c.algorithm_parameters.at("mpc").vector("tilt_rate_limit_deg_s"), (std::vector<double>{2.0, 3.0}));
  expect_error("algorithms:\n  optimal:\n    tilt_weight: [0.1, 0.2]\n", 3, "algorithms.optimal.tilt_weight",
               "the order is (roll, pitch) now, (pitch, roll) until 2026-12-24: a list of unequal values could mean "
               "either; give the elements by name ({roll: …, pitch: …} in YAML");
  expect_error("algorithms:\n  adaptive:\n    tilt_gain: {roll: 0.05, yaw: 0.05}\n", 3, "algorithms.adaptive.tilt_gain",
               "no element 'yaw' (elements: roll, pitch)");
  expect_error("algorithms:\n  adaptive:\n    tilt_gain: {roll: 0.05}\n", 3, "algorithms.adaptive.tilt_gain",
               "element 'pitch' missing");
  expect_error("algorithms:\n  adaptive:\n    tilt_gain: {roll: 0.05, roll: 0.04, pitch: 0.05}\n", 3,
               "algorithms.adaptive.tilt_gain.roll", "duplicate key");
  expect_error("algorithms:\n  classical:\n    tilt_scale: {roll: 0.5, pitch: 9}\n", 3,
               "algorithms.classical.tilt_scale", "must be in [0, 2]");
  expect_error("algorithms:\n  classical:\n    tilt_scale: 0.5\n", 3, "algorithms.classical.tilt_scale",
               "must be a list of 2 numbers or a mapping {roll: …, pitch: …}");
}

// The phase lock's offset is at most half a period: later, the tick would land nearer the next
// sample than the one it waited for.
TEST(ServerConfig, ThePhaseOffsetIsInMillisecondsAndAtMostHalfAPeriod) {
  const auto c = load_config(write_file("phase.yaml", "loop:\n  rate_hz: 1000\n  phase_offset_ms: 0.25\n"));
  EXPECT_DOUBLE_EQ(c.loop.phase_offset_s, 0.25e-3);
  EXPECT_DOUBLE_EQ(load_config(write_file("phase0.yaml", "")).loop.phase_offset_s, 0.3e-3);
  expect_error("loop:\n  rate_hz: 1000\n  phase_offset_ms: 0.6\n", 3, "loop.phase_offset_ms",
               "must be in [0, 0.5] ms (got 0.6)");
}

TEST(ServerConfig, WrongType) {
  expect_error("engage:\n  auto_engage: maybe\n", 2, "engage.auto_engage", "true or false");
  expect_error("platform:\n  limits:\n    x: {min_m: -0.18, max_m: fast}\n", 3, "platform.limits.x.max_m",
               "must be a number");
}

TEST(ServerConfig, UnknownAlgorithm) {
  expect_error("algorithm: magic\n", 1, "algorithm", "unknown algorithm 'magic'");
}

TEST(ServerConfig, BadAlgorithmParameterPointsAtItsLine) {
  expect_error("algorithms:\n  classical:\n    translation_scale: [0.5, 0.5]\n", 3,
               "algorithms.classical.translation_scale", "expects 3 value(s)");
  expect_error("algorithms:\n  classical:\n    tilt_rate_limit_deg_s: {roll: 3.0, pitch: 99}\n", 3,
               "algorithms.classical.tilt_rate_limit_deg_s", "must be in [0, 30]");
  expect_error("algorithms:\n  classical:\n    washout: 1\n", 3, "algorithms.classical.washout", "unknown parameter");
}

TEST(ServerConfig, SyntaxErrorHasItsLine) {
  expect_error("loop:\n  rate_hz: [100\n", 3, "(syntax)", "");
}

TEST(ServerConfig, MissingProfileFile) {
  expect_error("dds:\n  profile_file: nowhere.xml\n  profile: x\n", 2, "dds.profile_file", "no such file");
}

// http.listen used to be split at the last ':' and passed to std::stoi at start-up, after DDS:
// ":99999" listened on 34463 (99999 mod 65536) and ":abc" died with "stoi" (exit 1).
TEST(ServerConfig, ListenAddressIsValidatedAtLoadWithItsLine) {
  expect_error("http:\n  listen: 127.0.0.1:99999\n", 2, "http.listen", "the port 99999 must be in 1..65535");
  expect_error("http:\n  listen: \"127.0.0.1:abc\"\n", 2, "http.listen", "the port 'abc' must be an integer");
  expect_error("http:\n  listen: \"127.0.0.1:0\"\n", 2, "http.listen", "must be in 1..65535");
  expect_error("http:\n  listen: \"127.0.0.1:-80\"\n", 2, "http.listen", "must be an integer");
  expect_error("http:\n  listen: \"127.0.0.1:\"\n", 2, "http.listen", "must be an integer");
  expect_error("http:\n  listen: \"127.0.0.1\"\n", 2, "http.listen", "must be HOST:PORT");
  expect_error("http:\n  listen: \":8080\"\n", 2, "http.listen", "the host is missing");
  expect_error("http:\n  listen: \"example.org:8080\"\n", 2, "http.listen", "must be an IPv4 address");
  expect_error("http:\n  listen: \"300.1.1.1:8080\"\n", 2, "http.listen", "must be an IPv4 address");
  expect_error("http:\n  listen: \"::1:8080\"\n", 2, "http.listen", "needs brackets: [::1]:8080");
  expect_error("http:\n  listen: \"[::g]:8080\"\n", 2, "http.listen", "not an IPv6 address");
  for (const std::string ok : {"127.0.0.1:8080", "0.0.0.0:1", "localhost:65535", "[::1]:8080", "[::]:80", ""}) {
    // (a token: the non-loopback ones need one)
    const auto c = load_config(write_file("ok.yaml", "http:\n  listen: \"" + ok + "\"\n  token: t\n"));
    EXPECT_EQ(c.http.listen, ok);
  }
}

TEST(ServerConfig, ParseListenAddressGivesHostWithoutBracketsAndThePort) {
  otolith::server::ListenAddress a;
  EXPECT_EQ(otolith::server::parse_listen_address("[::1]:8081", a), "");
  EXPECT_EQ(a.host, "::1");
  EXPECT_EQ(a.port, 8081);
  EXPECT_EQ(otolith::server::parse_listen_address("127.0.0.1:00080", a), "");
  EXPECT_EQ(a.port, 80);
  EXPECT_NE(otolith::server::parse_listen_address("127.0.0.1:123456", a), "");
  EXPECT_NE(otolith::server::parse_listen_address("127.0.0.1: 80", a), "");
}

// yaml-cpp 0.7 accepts a key twice and the reader saw only the first: the second value was
// silently ignored.
TEST(ServerConfig, DuplicateKeysAreRefusedWithTheLineOfTheSecond) {
  expect_error("loop:\n  rate_hz: 100\n  rate_hz: 500\n", 3, "loop.rate_hz", "duplicate key (first given on line 2)");
  expect_error("loop:\n  rate_hz: 100\nloop:\n  rate_hz: 200\n", 3, "loop", "duplicate key");
  expect_error("platform:\n  limits:\n    x: {min_m: -0.1, min_m: -0.2}\n", 3, "platform.limits.x.min_m",
               "duplicate key");
  expect_error("algorithms:\n  classical:\n    tilt_scale: [0.5, 0.5]\n    tilt_scale: [0.6, 0.6]\n", 4,
               "algorithms.classical.tilt_scale", "duplicate key");
}

TEST(ServerConfig, EmptyNamesAreRefused) {
  expect_error("dds:\n  topics:\n    vehicle_state: \"\"\n", 3, "dds.topics.vehicle_state", "must not be empty");
  expect_error("dds:\n  topics:\n    cueing_status: ''\n", 3, "dds.topics.cueing_status", "must not be empty");
  expect_error("http:\n  sessions_dir: \"\"\n", 2, "http.sessions_dir", "must not be empty");
  expect_error("dds:\n  topics:\n    vehicle_state: a\n    platform_command: a\n", 4, "dds.topics.platform_command",
               "must differ");
}

TEST(ServerConfig, ADirectoryOrFifoIsRefusedWithoutBlocking) {
  const std::string dir = scratch_path("dir");
  ASSERT_EQ(mkdir(dir.c_str(), 0700), 0);
  try {
    load_config(dir);
    ADD_FAILURE() << "accepted a directory";
  } catch (const ConfigError& e) {
    EXPECT_EQ(std::string(e.what()), dir + ":0:0: (file): is a directory, not a file");
  }
  const std::string fifo = scratch_path("fifo");
  ASSERT_EQ(mkfifo(fifo.c_str(), 0600), 0);
  try {
    load_config(fifo);  // blocked in open() before: no writer
    ADD_FAILURE() << "accepted a FIFO";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("is not a regular file"), std::string::npos) << e.what();
  }
  EXPECT_THROW(load_config(dir + "/missing.yaml"), ConfigError);
  unlink(fifo.c_str());
  rmdir(dir.c_str());
}

TEST(ServerConfig, ControlBytesOfTheFileAreEscapedInTheErrorLine) {
  try {
    load_config(write_file("ctl.yaml", "loop:\n  \"rate\\e[2J\": 1\n"));
    ADD_FAILURE() << "accepted";
  } catch (const ConfigError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("loop.rate\\x1b[2J: unknown field"), std::string::npos) << what;
    for (const char c : what) EXPECT_FALSE(static_cast<unsigned char>(c) < 0x20) << what;
  }
}

TEST(ServerConfig, LoadFromStringIsWhatLoadConfigDoes) {
  const std::string text = "loop:\n  rate_hz: 200\nalgorithm: mpc\n";
  const auto a = otolith::server::load_config_from_string(text, "mem.yaml", "/");
  EXPECT_EQ(a.loop.rate_hz, 200.0);
  EXPECT_EQ(a.active_algorithm, "mpc");
  EXPECT_EQ(a.source_file, "mem.yaml");
  try {
    otolith::server::load_config_from_string("loop:\n  rate_hz: 1\n", "mem.yaml", "/");
    ADD_FAILURE();
  } catch (const ConfigError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("mem.yaml:2:", 0), 0u) << e.what();
  }
}

TEST(ServerConfig, ShippedKinematicsIsTheDefaultHexapodAndWorkspaceBoth) {
  const auto c = load_config(OTOLITH_SOURCE_DIR "/config/otolith.yaml");
  const auto d = otolith::kinematics::default_hexapod();
  for (int i = 0; i < 6; ++i) {
    EXPECT_LT((c.context.hexapod.base_joints_m[i] - d.base_joints_m[i]).norm(), 1e-6) << i;
    EXPECT_LT((c.context.hexapod.platform_joints_m[i] - d.platform_joints_m[i]).norm(), 1e-6) << i;
  }
  EXPECT_EQ(c.context.hexapod.base_to_platform_m, d.base_to_platform_m);
  EXPECT_EQ(c.context.hexapod.actuator.max_length_m, d.actuator.max_length_m);
  EXPECT_EQ(c.context.workspace, otolith::platform::WorkspaceMode::kBoth);
}

TEST(ServerConfig, WorkspaceActuatorsLoadsAndRefusesAGeometryTooIllConditionedForTheLegSpaceLimiter) {
  // GIVEN the default rig under workspace: actuators THEN it loads (the legs alone).
  const auto c = load_config(write_file("actuators.yaml", "platform:\n  workspace: actuators\n"));
  EXPECT_EQ(c.context.workspace, otolith::platform::WorkspaceMode::kActuators);
  // GIVEN a valid geometry (condition 41.5 at neutral, under kinematics' 100) whose platform joints
  // sit on a 0.105 m circle: the 1-norm reciprocal condition at neutral is 0.0104 THEN actuators is
  // refused at the workspace line, naming the bound, while both still loads it.
  const std::string small_platform =
      "platform:\n  kinematics:\n    platform_joints_m: [[0.074246, -0.074246, 0], [0.074246, 0.074246, 0],\n"
      "      [0.027176, 0.101422, 0], [-0.101422, 0.027176, 0], [-0.101422, -0.027176, 0], [0.027176, -0.101422, 0]]\n";
  expect_error(small_platform + "  workspace: actuators\n", 5, "platform.workspace", "reciprocal condition >= 0.04");
  EXPECT_EQ(load_config(write_file("both.yaml", small_platform + "  workspace: both\n")).context.workspace,
            otolith::platform::WorkspaceMode::kBoth);
}

TEST(ServerConfig, KinematicsErrorsNameTheFieldAndLine) {
  expect_error("platform:\n  workspace: legs\n", 2, "platform.workspace", "must be actuators, box or both");
  expect_error("platform:\n  kinematics:\n    base_joints_m: [[1, 0, 0]]\n", 3, "platform.kinematics.base_joints_m",
               "list of 6 joints");
  expect_error(
      "platform:\n  kinematics:\n    platform_joints_m: [[0.5, 0, 0], [0, 0.5, 0], [-0.5, 0, 0],\n"
      "      [0, -0.5, 0], [0.5, 0, 0], [0.3, 0.3, 0]]\n",
      4, "platform.kinematics.platform_joints_m[4]", "coincides with joint 0");
  expect_error("platform:\n  kinematics:\n    actuator: {min_length_m: 2.6, max_length_m: 3.0}\n", 3,
               "platform.kinematics", "outside the stroke");
  expect_error("platform:\n  kinematics:\n    actuator: {velocity_m_s: fast}\n", 3,
               "platform.kinematics.actuator.velocity_m_s", "must be a number");
  // Every platform joint on one line through the centre: rotations about it do not move the legs.
  expect_error(
      "platform:\n  kinematics:\n    platform_joints_m: [[0.1, 0, 0], [0.2, 0, 0], [0.3, 0, 0],\n"
      "      [-0.1, 0, 0], [-0.2, 0, 0], [-0.3, 0, 0]]\n",
      3, "platform.kinematics", "ill-conditioned");
}

TEST(ServerConfig, Ros2InputAndOutputs) {
  const auto c = load_config(write_file("ros2.yaml",
                                        "dds:\n  input: ros2_imu\n  ros2:\n    imu_topic: /carla/ego_vehicle/imu\n"
                                        "    odometry_topic: /carla/ego_vehicle/odometry\n    publish: true\n"));
  EXPECT_EQ(c.dds.input, otolith::server::InputSource::kRos2Imu);
  EXPECT_EQ(otolith::server::ros2_dds_topic(c.dds.ros2.imu_topic), "rt/carla/ego_vehicle/imu");
  EXPECT_EQ(c.dds.ros2.odometry_topic, "/carla/ego_vehicle/odometry");
  EXPECT_TRUE(c.dds.ros2.publish);
  EXPECT_EQ(c.dds.ros2.frame_id, "otolith_neutral");
  const auto d = load_config(write_file("default.yaml", ""));
  EXPECT_EQ(d.dds.input, otolith::server::InputSource::kOtolith);
  EXPECT_FALSE(d.dds.ros2.publish);
}

TEST(ServerConfig, Ros2ErrorsNameTheField) {
  expect_error("dds:\n  input: ros2\n", 2, "dds.input", "must be otolith or ros2_imu (got ros2)");
  expect_error("dds:\n  ros2:\n    imu_topic: imu\n", 3, "dds.ros2.imu_topic", "starting with '/'");
  expect_error("dds:\n  ros2:\n    imu_topic: /a//b\n", 3, "dds.ros2.imu_topic", "\"//\"");
  expect_error("dds:\n  ros2:\n    imu_topic: /a/1b\n", 3, "dds.ros2.imu_topic", "must not start with a digit");
  expect_error("dds:\n  ros2:\n    imu_topic: /imu/\n", 3, "dds.ros2.imu_topic", "must not end with '/'");
  expect_error("dds:\n  ros2:\n    odometry_topic: /odom-1\n", 3, "dds.ros2.odometry_topic", "only letters");
  expect_error("dds:\n  ros2:\n    pose_topic: /imu\n", 3, "dds.ros2.pose_topic",
               "must differ from dds.ros2.imu_topic");
  expect_error("dds:\n  ros2:\n    frame_id: \"a b\"\n", 3, "dds.ros2.frame_id", "letters, digits");
  expect_error("dds:\n  ros2:\n    angular_acceleration_filter_s: 2\n", 3, "dds.ros2.angular_acceleration_filter_s",
               "");
  expect_error("dds:\n  ros2:\n    imu: /imu\n", 3, "dds.ros2.imu", "unknown field");
}

// GIVEN dashboard.alerts (docs/guide/dashboard.md "Alert rules")
// THEN each rule is read as given (a name by default), and a rule that is not one is refused with
// its field and line.
TEST(ServerConfig, DashboardAlertRulesAreReadAndChecked) {
  const auto c = otolith::server::load_config_from_string(
      "dashboard:\n  alerts:\n    - {signal: timing.period_jitter_p99_us, above: 500, for_s: 2, name: jitter}\n"
      "    - {signal: headroom, below: 10}\n",
      "alerts.yaml", "/");
  ASSERT_EQ(c.dashboard_alerts.size(), 2u);
  EXPECT_EQ(c.dashboard_alerts[0].name, "jitter");
  EXPECT_EQ(c.dashboard_alerts[0].signal, "timing.period_jitter_p99_us");
  EXPECT_TRUE(c.dashboard_alerts[0].above);
  EXPECT_EQ(c.dashboard_alerts[0].value, 500.0);
  EXPECT_EQ(c.dashboard_alerts[0].for_s, 2.0);
  EXPECT_FALSE(c.dashboard_alerts[1].above);
  EXPECT_EQ(c.dashboard_alerts[1].name, "headroom < 10");
  expect_error("dashboard:\n  alerts:\n    - {signal: headroom, above: 1, below: 2}\n", 3, "dashboard.alerts[0]",
               "exactly one of above and below");
  expect_error("dashboard:\n  alerts:\n    - {signal: \"usage; rm\", above: 1}\n", 3, "dashboard.alerts[0].signal",
               "must be a path of the stream frame");
  expect_error("dashboard:\n  alerts:\n    - {signal: headroom, above: 1, for_s: -1}\n", 3, "dashboard.alerts[0].for_s",
               "must be in [0, 3600] s");
  expect_error("dashboard:\n  alert: []\n", 2, "dashboard.alert", "unknown field");
}

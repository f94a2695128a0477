// `otolith sim --mcap`: a recorded drive (eval --mcap-out of a built-in scenario) replayed over real
// DDS into a real server, whose own session (downloaded as MCAP over HTTP) shows the same vehicle
// input; bad and foreign files are refused with one line and exit 2. DDS domains 205-206, port 18330.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "dds_harness.hpp"
#include "http_client.hpp"
#include "server/mcap/mcap_reader.hpp"
#include "server/mcap/mcap_writer.hpp"
#include "usage_error.hpp"

using namespace otolith;
using namespace otolith::testing;
namespace fs = std::filesystem;
using nlohmann::json;

namespace {
const std::string kConfig = OTOLITH_SOURCE_DIR "/config/otolith.yaml";

// The fresh /vehicle_input samples' f_x (surge specific force) and their time span.
struct InputTrace {
  std::vector<double> f_x;
  double span_s = 0.0;
};
InputTrace input_trace(const mcap::McapContents& file) {
  InputTrace trace;
  std::uint16_t channel = 0xFFFF;
  for (const auto& c : file.channels)
    if (c.topic == "/vehicle_input") channel = c.id;
  std::uint64_t first = 0, last = 0;
  for (const auto& m : file.messages) {
    if (m.channel_id != channel) continue;
    const json j = json::parse(m.data);
    if (!j["fresh"].get<bool>()) continue;
    if (trace.f_x.empty()) first = m.log_time_ns;
    last = m.log_time_ns;
    trace.f_x.push_back(j["specific_force"]["x"].get<double>());
  }
  trace.span_s = static_cast<double>(last - first) * 1e-9;
  return trace;
}
}  // namespace

TEST(McapReplay, ARecordedDriveReplayedWithSimMcapReachesTheServerAsRecorded) {
  // GIVEN a recording of the step brake (0.8 g from 100 km/h, 8 s)
  const std::string recording = temp_path("step-brake.mcap");
  const Outcome eval = run_otolith(
      {"eval", "--scenario", "step-brake", "--algorithm", "classical", "--config", kConfig, "--mcap-out", recording},
      "mcap-eval");
  ASSERT_EQ(eval.exit, std::optional<int>(0)) << eval.stderr_text;
  const InputTrace source = input_trace(mcap::read_mcap(recording));
  ASSERT_GT(source.f_x.size(), 700u);
  const double source_min = *std::min_element(source.f_x.begin(), source.f_x.end());
  ASSERT_LT(source_min, -0.7 * 9.81);  // the brake is in it

  // WHEN `otolith sim --mcap` replays it into a running server
  const int domain = 205, port = 18330;
  const std::string dir = temp_path("sessions-205");
  fs::remove_all(dir);
  const std::string config =
      test_config(domain, "engage:\n  engage_time_s: 0.3\nhttp:\n  listen: 127.0.0.1:" + std::to_string(port) +
                              "\n  sessions_dir: " + dir + "\n");
  ChildProcess server(OTOLITH_BINARY, serve_args(config), temp_path("serve205.log"));
  ASSERT_TRUE(wait_until(
      [&] {
        try {
          return get(port, "/api/status").js().is_object();
        } catch (...) {
          return false;
        }
      },
      20.0))
      << server.log();
  ChildProcess sim(OTOLITH_BINARY, {"sim", "--mcap", recording, "--config", config}, temp_path("sim205.log"));
  ASSERT_EQ(sim.wait(60.0), std::optional<int>(0)) << sim.log();
  // THEN the server cued it and, once the input stopped, parked and closed the session
  json session;
  ASSERT_TRUE(wait_until(
      [&] {
        const json list = get(port, "/api/sessions").js();
        if (!list.is_array() || list.empty() || list[0]["recording"] != false) return false;
        session = list[0];
        return true;
      },
      30.0))
      << server.log();
  const Reply download = get(port, "/api/sessions/" + session["id"].get<std::string>() + "/session.mcap");
  ASSERT_EQ(download.status, 200);
  const mcap::McapContents recorded = mcap::parse_mcap(download.body, "session.mcap");
  ASSERT_TRUE(recorded.complete);
  // AND its /vehicle_input is the recording's: the same span and the same peak braking force
  // (the server samples the 1 kHz replay at its 100 Hz loop: within the interpolation error).
  const InputTrace replayed = input_trace(recorded);
  EXPECT_NEAR(replayed.span_s, source.span_s, 0.3);
  const double replayed_min = *std::min_element(replayed.f_x.begin(), replayed.f_x.end());
  EXPECT_NEAR(replayed_min, source_min, 0.03 * std::abs(source_min));
  std::printf(
      "replay: source %zu samples over %.2f s, min f_x %.3f; server %zu fresh samples over %.2f s, min f_x %.3f\n",
      source.f_x.size(), source.span_s, source_min, replayed.f_x.size(), replayed.span_s, replayed_min);
  server.signal(SIGTERM);
  EXPECT_EQ(server.wait(40.0), std::optional<int>(0)) << server.log();
}

TEST(McapReplay, BadAndForeignFilesAreRefusedWithOneLineAndExit2) {
  const std::string csv =
      write_temp_file("drive.csv", "t,f_x,f_y,f_z,w_x,w_y,w_z\n0,0,0,-9.81,0,0,0\n1,0,0,-9.81,0,0,0\n");
  expect_usage_error({"sim", "--mcap", csv, "--config", kConfig}, "mcap-csv", "not an MCAP file");
  expect_usage_error({"sim", "--mcap", temp_path("absent.mcap"), "--config", kConfig}, "mcap-absent", "absent.mcap");
  expect_usage_error({"sim", "--mcap", ::testing::TempDir(), "--config", kConfig}, "mcap-dir", "directory");

  // A foreign recording: valid MCAP, but a camera's, without our /vehicle_input.
  mcap::Writer foreign("ros2", "someone else");
  const auto schema = foreign.add_schema("sensor_msgs/msg/Image", "ros2msg", "uint32 height\n");
  const auto channel = foreign.add_channel(schema, "/camera", "cdr");
  foreign.add_message(channel, 1, 1, std::string(8, '\0'));
  foreign.finish();
  const std::string foreign_path = write_temp_file("foreign.mcap", foreign.out());
  expect_usage_error({"sim", "--mcap", foreign_path, "--config", kConfig}, "mcap-foreign", "no /vehicle_input channel");

  // Ours, cut short (a partial download): refused, not half-replayed.
  const std::string whole = temp_path("whole.mcap");
  ASSERT_EQ(run_otolith({"eval", "--scenario", "step-brake", "--algorithm", "classical", "--config", kConfig,
                         "--mcap-out", whole},
                        "mcap-eval2")
                .exit,
            std::optional<int>(0));
  std::ifstream in(whole, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string cut = write_temp_file("cut.mcap", bytes.substr(0, bytes.size() / 2));
  expect_usage_error({"sim", "--mcap", cut, "--config", kConfig}, "mcap-cut", "incomplete");

  // A vehicle input that is not physically plausible (|f| > 50 m/s²): named, with its message.
  mcap::Writer bad("", "test");
  const auto s = bad.add_schema("otolith.VehicleInput", "jsonschema", "{}");
  const auto c = bad.add_channel(s, "/vehicle_input", "json");
  const std::string sample =
      R"(,"angular_velocity":{"x":0,"y":0,"z":0},"angular_acceleration":{"x":0,"y":0,"z":0},)"
      R"("euler":{"roll":0,"pitch":0,"yaw":0},"velocity":{"x":0,"y":0,"z":0},"steering_angle":0,)"
      R"("longitudinal_force_front":0,"longitudinal_force_rear":0})";
  bad.add_message(c, 0, 0, R"({"fresh":true,"specific_force":{"x":0,"y":0,"z":-9.8})" + sample);
  bad.add_message(c, 10'000'000, 0, R"({"fresh":true,"specific_force":{"x":80,"y":0,"z":-9.8})" + sample);
  bad.finish();
  const std::string bad_path = write_temp_file("implausible.mcap", bad.out());
  expect_usage_error({"sim", "--mcap", bad_path, "--config", kConfig}, "mcap-implausible",
                     "/vehicle_input message 2: physically implausible");

  // eval --mcap-out into a directory that does not exist: checked before the run.
  expect_usage_error({"eval", "--scenario", "step-brake", "--algorithm", "classical", "--config", kConfig, "--mcap-out",
                      temp_path("no-such-dir") + "/x.mcap"},
                     "mcap-out-unwritable", "--mcap-out");
}

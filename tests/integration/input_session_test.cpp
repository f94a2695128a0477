// Input stream integrity and durable sessions through the real binary: real DDS publishers (each its
// own participant, so its own writer GUID), the real HTTP API, kill -9, a file-size limit.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/resource.h>

#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <nlohmann/json.hpp>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <thread>

#include "dds_harness.hpp"
#include "http_client.hpp"
#include "vehicle_publisher.hpp"

using namespace otolith;
using namespace otolith::testing;
using cueing::CueingMode;
namespace beast = boost::beast;
namespace http = beast::http;
namespace net = boost::asio;
namespace fs = std::filesystem;
using tcp = net::ip::tcp;
using nlohmann::json;

namespace {
constexpr double kDeg = M_PI / 180.0;

json get_json(int port, const std::string& target) {
  return otolith::testing::get(port, target).js();
}
bool answers(int port) {
  try {
    return get_json(port, "/api/status").is_object();
  } catch (...) {
    return false;
  }
}

// The input timeout is 400 ms, not 100: a test publisher starved on a loaded machine must not park
// the server (each case here would park it for seconds on the code before the fix).
std::string config_with_http(int domain, int port, const std::string& sessions_dir, const std::string& extra = "",
                             const std::string& dds_yaml = "") {
  const std::string path =
      test_config(domain, "loop:\n  input_timeout_ms: 400\nengage:\n  engage_time_s: 0.3\nhttp:\n  listen: 127.0.0.1:" +
                              std::to_string(port) + "\n  sessions_dir: " + sessions_dir + "\n" + extra);
  if (dds_yaml.empty()) return path;
  // More keys of the dds section (test_config writes it first): into it, not a second `dds:`.
  std::stringstream text;
  text << std::ifstream(path).rdbuf();
  std::string yaml = text.str();
  yaml.insert(yaml.find("dds:\n") + 5, dds_yaml);
  std::ofstream(path, std::ios::trunc) << yaml;
  return path;
}

std::uint64_t metric(const std::string& text, const std::string& series) {
  const auto at = text.find(series + " ");
  return at == std::string::npos ? ~0ULL : std::stoull(text.substr(at + series.size() + 1));
}

std::string read(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}
std::size_t lines(const std::string& text) {
  return static_cast<std::size_t>(std::count(text.begin(), text.end(), '\n'));
}

std::vector<std::string> csv_files(const std::string& dir) {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().extension() == ".csv") out.push_back(e.path().string());
  return out;
}
}  // namespace

TEST(InputIntegrity, ACorruptedSequenceNumberCostsOneSampleAndTheServerStaysActive) {
  const int domain = 120, port = 18220;
  Observer observer(domain);
  Publisher vehicle(domain, "vehicle-120");
  ChildProcess server(OTOLITH_BINARY, serve_args(config_with_http(domain, port, temp_path("sessions-120"))),
                      temp_path("serve120.log"));
  ASSERT_TRUE(wait_until([&] { return answers(port); }, 20.0)) << server.log();
  engage(observer, vehicle);
  observer.clear();

  // WHEN one sample in 200 carries a sequence number 900 too high (the rest are valid, 100 Hz)
  for (int k = 0; k < 200; ++k) {
    if (k == 50) {
      server::VehicleMessage corrupt = vehicle.next();
      corrupt.sequence_number += 899;  // next() counted one: 900 above the last
      vehicle.write(corrupt);
    } else {
      vehicle.send();
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  const std::int64_t end_ns = server::monotonic_ns();

  // THEN the server stayed ACTIVE throughout (today: 900 valid samples dropped, parked for 4.4 s)
  const auto commands = observer.commands();
  ASSERT_GT(commands.size(), 100u);
  for (const auto& c : commands) {
    if (c.receive_ns < end_ns) {
      ASSERT_EQ(c.message.mode, CueingMode::kActive) << "command " << c.message.sequence_number << "\n" << server.log();
    }
  }
  // and exactly that sample was held back (besides the publisher's very first, which has no reference)
  const json input = get_json(port, "/api/status")["input"];
  EXPECT_EQ(input["sequence_jumps"], 2) << input.dump();
  EXPECT_EQ(input["stale_sequence"], 0) << input.dump();
  EXPECT_EQ(
      metric(otolith::testing::get(port, "/metrics").body, "otolith_input_samples_total{outcome=\"sequence_jump\"}"),
      2u);
  server.signal(SIGTERM);
  EXPECT_EQ(server.wait(40.0), 0) << server.log();
}

TEST(InputIntegrity, ReplayedOldSamplesAreRefused) {
  const int domain = 121, port = 18221;
  Observer observer(domain);
  Publisher vehicle(domain, "vehicle-121");
  ChildProcess server(OTOLITH_BINARY, serve_args(config_with_http(domain, port, temp_path("sessions-121"))),
                      temp_path("serve121.log"));
  ASSERT_TRUE(wait_until([&] { return answers(port); }, 20.0)) << server.log();
  // GIVEN hard braking recorded long ago (sequence numbers 5001.., their old stamps)
  std::vector<server::VehicleMessage> recorded;
  const std::int64_t long_ago = server::monotonic_ns() - 60'000'000'000;
  for (std::uint64_t s = 5001; s <= 5200; ++s) {
    server::VehicleMessage m;
    m.sequence_number = s;
    m.stamp_ns = long_ago + static_cast<std::int64_t>(s) * 10'000'000;
    m.sample.specific_force.x() = -8.0;
    recorded.push_back(m);
  }
  // and the live vehicle at rest, now far past them (more than 1000 samples on)
  for (int k = 0; k < 2000; ++k) vehicle.next();
  engage(observer, vehicle);
  observer.clear();

  // WHEN the recording is replayed into the live stream, one old sample after each live one
  for (const auto& old : recorded) {
    vehicle.send();
    vehicle.write(old);
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  const std::int64_t end_ns = server::monotonic_ns();

  // THEN the platform never moved (today: anything 1000 behind is a "restarted publisher", accepted)
  const auto commands = observer.commands();
  ASSERT_GT(commands.size(), 100u);
  for (const auto& c : commands) {
    ASSERT_LT(c.message.state.pose.cwiseAbs().maxCoeff(), 1e-9) << server.log();
    if (c.receive_ns < end_ns) {
      ASSERT_EQ(c.message.mode, CueingMode::kActive) << server.log();
    }
  }
  const json input = get_json(port, "/api/status")["input"];
  EXPECT_GE(input["stale_sequence"].get<int>(), 190) << input.dump();
  EXPECT_GE(
      metric(otolith::testing::get(port, "/metrics").body, "otolith_input_samples_total{outcome=\"stale_sequence\"}"),
      190u);
  server.signal(SIGTERM);
  EXPECT_EQ(server.wait(40.0), 0) << server.log();
}

namespace {
/// Publishes `first` (at rest) and `second` (3 m/s² lateral: a clear roll if it drives) at 100 Hz
/// for `seconds`; `first` pauses from `stall_from_s` for `stall_s`.
void publish_both(Publisher& first, Publisher& second, double seconds, double stall_from_s = -1.0,
                  double stall_s = 0.0) {
  for (int k = 0; k < static_cast<int>(seconds * 100); ++k) {
    const double t = k * 0.01;
    if (!(t >= stall_from_s && t < stall_from_s + stall_s)) first.send(0.0);
    second.send(3.0);
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

/// Calls `send` every 10 ms on a thread of its own until stop() or the end of its scope.
class EveryTenMs {
 public:
  explicit EveryTenMs(std::function<void()> send)
      : thread_([this, send = std::move(send)] {
          while (!stop_) {
            send();
            std::this_thread::sleep_for(std::chrono::milliseconds(10));
          }
        }) {}
  ~EveryTenMs() { stop(); }
  EveryTenMs(const EveryTenMs&) = delete;
  EveryTenMs& operator=(const EveryTenMs&) = delete;
  void stop() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
  }

 private:
  std::atomic<bool> stop_{false};  // before thread_: set before the thread starts
  std::thread thread_;
};

/// Whether, within 40 s, the newest command is ACTIVE and rolls the platform by more than 1°: the
/// second vehicle's lateral force drives it.
bool tilts_while_active(Observer& observer) {
  return wait_until(
      [&] {
        const auto c = observer.commands();
        return !c.empty() && c.back().message.mode == CueingMode::kActive &&
               std::abs(c.back().message.state.pose(3)) > 1.0 * kDeg;
      },
      40.0);
}
}  // namespace

TEST(InputIntegrity, ASecondPublisherNeverTakesOverByItselfAndTheOperatorCanChooseIt) {
  const int domain = 122, port = 18222;
  Observer observer(domain);
  Publisher first(domain, "vehicle-122-a"), second(domain, "vehicle-122-b");
  ChildProcess server(OTOLITH_BINARY, serve_args(config_with_http(domain, port, temp_path("sessions-122"))),
                      temp_path("serve122.log"));
  ASSERT_TRUE(wait_until([&] { return answers(port); }, 20.0)) << server.log();
  engage(observer, first);
  ASSERT_TRUE(wait_until([&] { return second.matched(); }, 15.0));
  observer.clear();

  // WHEN a second vehicle with another motion (3 m/s² lateral) publishes on the same topic
  publish_both(first, second, 2.0);
  // THEN the platform follows the first only
  auto commands = observer.commands();
  ASSERT_GT(commands.size(), 100u);
  for (const auto& c : commands) {
    ASSERT_EQ(c.message.mode, CueingMode::kActive) << server.log();
    ASSERT_LT(c.message.state.pose.cwiseAbs().maxCoeff(), 1e-9) << server.log();
  }
  // and the operator is told: status, metrics, log
  json input = get_json(port, "/api/status")["input"];
  EXPECT_EQ(input["foreign_publisher"], true) << input.dump();
  EXPECT_EQ(input["foreign_publishers"], 1) << input.dump();
  EXPECT_GE(input["foreign_samples"].get<int>(), 150) << input.dump();
  ASSERT_TRUE(input["publisher"].is_string() && input["last_foreign_publisher"].is_string()) << input.dump();
  EXPECT_NE(input["publisher"], input["last_foreign_publisher"]);
  EXPECT_EQ(input["takeover_policy"], "when_parked") << input.dump();
  EXPECT_EQ(input["followed_live"], true) << input.dump();
  EXPECT_GE(metric(otolith::testing::get(port, "/metrics").body,
                   "otolith_input_samples_total{outcome=\"foreign_publisher\"}"),
            150u);
  EXPECT_NE(server.log().find("another publisher"), std::string::npos) << server.log();
  const std::string first_id = input["publisher"], second_id = input["last_foreign_publisher"];

  // WHEN the first stalls for 0.6 s (beyond the 0.4 s input timeout: the platform starts to park)
  // while the second goes on, and then resumes
  observer.clear();
  publish_both(first, second, 4.0, 0.5, 0.6);
  // THEN the second never drove the platform (today: it took over after 0.4 s, tilted the
  // platform, and the first was ignored from then on), and the first drives again
  commands = observer.commands();
  EXPECT_LT(peak_pose(commands, 3), 0.05 * kDeg) << server.log();
  // (at rest the platform is at neutral: it may go from ACTIVE to PARKED without PARKING)
  EXPECT_TRUE(saw_mode(observer, CueingMode::kParking) || saw_mode(observer, CueingMode::kParked)) << server.log();
  ASSERT_FALSE(commands.empty());
  EXPECT_EQ(commands.back().message.mode, CueingMode::kActive) << server.log();
  input = get_json(port, "/api/status")["input"];
  EXPECT_EQ(input["publisher"], first_id) << input.dump();
  EXPECT_EQ(input["publisher_takeovers"], 1) << input.dump();
  EXPECT_TRUE(input["last_takeover"].is_null()) << input.dump();

  // WHEN the operator asks for the second while the first drives: refused (park first)
  const std::string choose = json({{"publisher", second_id}}).dump();
  EXPECT_EQ(post(port, "/api/input/follow", choose).status, 409u);
  EXPECT_EQ(post(port, "/api/input/follow", R"({"publisher": "not-an-id"})").status, 400u);
  // and after parking: it is followed, the takeover is in the status (by whom, from, to), the
  // platform engages with it (auto_engage) and tilts for its lateral force
  ASSERT_EQ(post(port, "/api/park", "").status, 200u);
  EveryTenMs drive([&] {
    first.send(0.0);
    second.send(3.0);
  });
  const bool parked = wait_until(
      [&] {
        const auto c = observer.commands();
        return !c.empty() && c.back().message.mode == CueingMode::kParked;
      },
      40.0);
  const Reply followed = post(port, "/api/input/follow", choose);
  ASSERT_TRUE(wait_until([&] { return get_json(port, "/api/status")["input"]["publisher"] == second_id; }, 5.0));
  ASSERT_EQ(post(port, "/api/engage", "").status, 200u);
  const bool tilted = tilts_while_active(observer);
  input = get_json(port, "/api/status")["input"];
  drive.stop();
  EXPECT_TRUE(parked) << server.log();
  EXPECT_EQ(followed.status, 202u) << followed.body;
  EXPECT_TRUE(tilted) << server.log();
  EXPECT_EQ(input["publisher"], second_id) << input.dump();
  EXPECT_EQ(input["publisher_takeovers"], 2) << input.dump();
  ASSERT_TRUE(input["last_takeover"].is_object()) << input.dump();
  EXPECT_EQ(input["last_takeover"]["by"], "operator") << input.dump();
  EXPECT_EQ(input["last_takeover"]["from"], first_id) << input.dump();
  EXPECT_EQ(input["last_takeover"]["to"], second_id) << input.dump();
  EXPECT_GE(input["last_takeover"]["age_s"].get<double>(), 0.0) << input.dump();
  EXPECT_EQ(input["foreign_publisher"], true) << input.dump();  // the first, now ignored
  EXPECT_NE(server.log().find("chosen by the operator"), std::string::npos) << server.log();
  server.signal(SIGTERM);
  EXPECT_EQ(server.wait(40.0), 0) << server.log();
}

TEST(InputIntegrity, WithTheAfterSilencePolicyASecondPublisherTakesOverLoudly) {
  const int domain = 128, port = 18228;
  Observer observer(domain);
  Publisher first(domain, "vehicle-128-a"), second(domain, "vehicle-128-b");
  ChildProcess server(OTOLITH_BINARY,
                      serve_args(config_with_http(domain, port, temp_path("sessions-128"), "",
                                                  "  publisher_takeover: after_silence\n")),
                      temp_path("serve128.log"));
  ASSERT_TRUE(wait_until([&] { return answers(port); }, 20.0)) << server.log();
  engage(observer, first);
  ASSERT_TRUE(wait_until([&] { return second.matched(); }, 15.0));
  publish_both(first, second, 1.0);
  const std::string first_id = get_json(port, "/api/status")["input"]["publisher"];
  // WHEN the first stops: after the input timeout the second is followed, by the policy
  EveryTenMs drive([&] { second.send(3.0); });
  const bool tilted = tilts_while_active(observer);
  const json input = get_json(port, "/api/status")["input"];
  drive.stop();
  EXPECT_TRUE(tilted) << server.log();
  EXPECT_EQ(input["takeover_policy"], "after_silence") << input.dump();
  EXPECT_EQ(input["publisher_takeovers"], 2) << input.dump();
  ASSERT_TRUE(input["last_takeover"].is_object()) << input.dump();
  EXPECT_EQ(input["last_takeover"]["by"], "policy") << input.dump();
  EXPECT_EQ(input["last_takeover"]["from"], first_id) << input.dump();
  EXPECT_EQ(input["last_takeover"]["to"], input["publisher"]) << input.dump();
  server.signal(SIGTERM);
  EXPECT_EQ(server.wait(40.0), 0) << server.log();
}

TEST(InputIntegrity, ASequenceNumberWrappingPast2To64IsFollowedOn) {
  const int domain = 127, port = 18227;
  Observer observer(domain);
  Publisher vehicle(domain, "vehicle-127");
  vehicle.set_sequence(~std::uint64_t{0} - 120);  // 2^64 - 121: it wraps about a second from now
  ChildProcess server(OTOLITH_BINARY, serve_args(config_with_http(domain, port, temp_path("sessions-127"))),
                      temp_path("serve127.log"));
  ASSERT_TRUE(wait_until([&] { return answers(port); }, 20.0)) << server.log();
  engage(observer, vehicle);
  ASSERT_LT(vehicle.sequence(), ~std::uint64_t{0} - 20) << "engaged too late to see the wrap while ACTIVE";
  observer.clear();
  for (int k = 0; k < 300; ++k) {
    vehicle.send(0.5);
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  const std::int64_t end_ns = server::monotonic_ns();
  ASSERT_LT(vehicle.sequence(), 1000u);  // wrapped
  // THEN ACTIVE throughout (today: every sample after the wrap is "stale", the server parks and
  // stays PARKED with input at 100 Hz)
  const auto commands = observer.commands();
  ASSERT_GT(commands.size(), 100u);
  for (const auto& c : commands)
    if (c.receive_ns < end_ns) ASSERT_EQ(c.message.mode, CueingMode::kActive) << server.log();
  const json input = get_json(port, "/api/status")["input"];
  EXPECT_EQ(input["stale_sequence"], 0) << input.dump();
  EXPECT_EQ(input["sequence_jumps"], 1) << input.dump();  // the publisher's first sample only
  server.signal(SIGTERM);
  EXPECT_EQ(server.wait(40.0), 0) << server.log();
}

TEST(Sessions, ASessionSurvivesKill9AndIsListedAgainAfterARestart) {
  const int domain = 123, port = 18223;
  const std::string dir = temp_path("sessions-123");
  fs::remove_all(dir);
  const std::string config = config_with_http(domain, port, dir);
  Observer observer(domain);
  Publisher vehicle(domain, "vehicle-123");
  std::size_t running_commands = 0, rows_at_kill = 0;
  {
    ChildProcess server(OTOLITH_BINARY, serve_args(config), temp_path("serve123.log"));
    ASSERT_TRUE(wait_until([&] { return answers(port); }, 20.0)) << server.log();
    engage(observer, vehicle);
    for (int k = 0; k < 300; ++k) {  // 3 s of a session
      vehicle.send(1.0 + std::sin(k * 0.05));
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    // WHEN the server is killed mid-session
    for (const auto& c : observer.commands())
      running_commands += c.message.mode == CueingMode::kEngaging || c.message.mode == CueingMode::kActive;
    server.signal(SIGKILL);
    ASSERT_EQ(server.wait(10.0), -SIGKILL);
    const auto files = csv_files(dir);
    ASSERT_EQ(files.size(), 1u);
    rows_at_kill = lines(read(files[0])) - 1;
  }
  // THEN the rows up to about a second before the kill are on disk (100 Hz: 100 rows a second)
  std::printf("kill -9: %zu rows on disk, %zu running commands seen\n", rows_at_kill, running_commands);
  EXPECT_GE(rows_at_kill + 150, running_commands) << "rows " << rows_at_kill << ", commands " << running_commands;

  // WHEN it starts again on the same directory
  ChildProcess again(OTOLITH_BINARY, serve_args(config), temp_path("serve123b.log"));
  ASSERT_TRUE(wait_until([&] { return answers(port); }, 20.0)) << again.log();
  // THEN the session is listed again, marked, with its rows; its CSV ends with a complete row
  const json sessions = get_json(port, "/api/sessions");
  ASSERT_TRUE(sessions.is_array() && sessions.size() == 1) << sessions.dump() << again.log();
  const json& s = sessions[0];
  EXPECT_EQ(s["recording"], false);
  EXPECT_EQ(s["recovered"], true);
  EXPECT_EQ(s["truncated"], true);
  EXPECT_TRUE(s["truncated_reason"].is_string());
  EXPECT_GE(s["rows"].get<std::size_t>(), rows_at_kill);
  EXPECT_TRUE(s["metrics"].is_object());
  const std::string csv =
      otolith::testing::get(port, "/api/sessions/" + s["id"].get<std::string>() + "/samples.csv").body;
  ASSERT_FALSE(csv.empty());
  EXPECT_EQ(csv.back(), '\n');
  EXPECT_EQ(lines(csv) - 1, s["rows"].get<std::size_t>());
  const std::string last_row = csv.substr(csv.rfind('\n', csv.size() - 2) + 1);
  EXPECT_EQ(std::count(last_row.begin(), last_row.end(), ','), 43)
      << last_row;  // 44 columns (leg1..leg6, then predictor,preview_weight,route_weight,pedal_weight)
  again.signal(SIGTERM);
  EXPECT_EQ(again.wait(40.0), 0) << again.log();
}

TEST(Sessions, AFullDiskTruncatesTheSessionWithAReasonAndTheServerCarriesOn) {
  const int domain = 124, port = 18224;
  const std::string dir = temp_path("sessions-124");
  fs::remove_all(dir);
  Observer observer(domain);
  Publisher vehicle(domain, "vehicle-124");
  ChildProcess server(OTOLITH_BINARY, serve_args(config_with_http(domain, port, dir)), temp_path("serve124.log"));
  ASSERT_TRUE(wait_until([&] { return answers(port); }, 20.0)) << server.log();
  engage(observer, vehicle);
  // GIVEN the disk fills up mid-session: from now on the server's files cannot grow beyond 40 kB, room
  // for the first second's rows (~22 kB with the legs), not for four seconds' (RLIMIT_FSIZE, set on
  // the running server: writes beyond fail with EFBIG, and SIGXFSZ, which kills by default, must
  // not. Set after start-up: Fast DDS sizes its data-sharing segments then.)
  rlimit limit{40000, 40000};
  ASSERT_EQ(prlimit(server.pid(), RLIMIT_FSIZE, &limit, nullptr), 0);
  ASSERT_EQ(csv_files(dir).size(), 1u);
  ASSERT_LT(fs::file_size(csv_files(dir)[0]), 40000u);
  for (int k = 0; k < 400; ++k) {  // 4 s of rows: more than 40 kB
    vehicle.send(1.0 + std::sin(k * 0.05));
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  // WHEN the vehicle stops: the session ends (PARKED) and is closed
  ASSERT_TRUE(wait_until(
      [&] {
        const json s = get_json(port, "/api/sessions");
        return s.is_array() && s.size() == 1 && s[0]["recording"] == false;
      },
      40.0))
      << server.log();
  // THEN it says truncated, why, and the CSV ends with a complete row; the server runs on
  const json s = get_json(port, "/api/sessions")[0];
  EXPECT_EQ(s["truncated"], true) << s.dump();
  EXPECT_NE(s.value("truncated_reason", "").find("File too large"), std::string::npos) << s.dump();
  EXPECT_GT(s["samples"].get<std::size_t>(), s["rows"].get<std::size_t>());
  const auto files = csv_files(dir);
  ASSERT_EQ(files.size(), 1u);
  const std::string csv = read(files[0]);
  EXPECT_LE(csv.size(), 40000u);
  EXPECT_GT(s["rows"].get<std::size_t>(), 0u);  // what fitted is kept
  ASSERT_FALSE(csv.empty());
  EXPECT_EQ(csv.back(), '\n');
  EXPECT_EQ(lines(csv) - 1, s["rows"].get<std::size_t>());
  // logged once for the CSV, once for the session's MCAP (which stops at its last whole chunk)
  const std::string log = server.log();
  std::size_t logged = 0, logged_mcap = 0;
  for (auto at = log.find("write failed"); at != std::string::npos; at = log.find("write failed", at + 1))
    ++(log.rfind("MCAP: ", at) != std::string::npos && log.rfind("MCAP: ", at) > log.rfind('\n', at) ? logged_mcap
                                                                                                     : logged);
  EXPECT_EQ(logged, 1u) << log;
  EXPECT_EQ(logged_mcap, 1u) << log;
  EXPECT_TRUE(server.running());
  server.signal(SIGTERM);
  EXPECT_EQ(server.wait(40.0), 0) << server.log();
}

TEST(Sessions, AnUnusableSessionsDirectoryStopsTheStartWithExit2AndOneClearLine) {
  const std::string file = write_temp_file("not-a-directory", "x");
  struct Case {
    int domain;
    std::string dir, says;
  };
  for (const Case& c : {Case{125, file, "not a directory"}, Case{126, file + "/sessions", "cannot be created"}}) {
    ChildProcess server(OTOLITH_BINARY,
                        serve_args(test_config(c.domain, "http:\n  listen: \"\"\n  sessions_dir: " + c.dir + "\n")),
                        temp_path("serve" + std::to_string(c.domain) + ".log"));
    EXPECT_EQ(server.wait(30.0), 2) << server.log();
    const std::string log = server.log();
    EXPECT_NE(log.find("http.sessions_dir"), std::string::npos) << log;
    EXPECT_NE(log.find(c.says), std::string::npos) << log;
    EXPECT_EQ(log.find("serving on DDS"), std::string::npos) << log;  // refused before DDS started
    EXPECT_EQ(lines(log), 1u) << log;
  }
}

// Switching and reloading cannot be abused: a request that changes nothing changes nothing, real
// switches are one at a time, SIGHUPs coalesce, and start-up errors are found before the platform
// can move. Real `otolith serve` processes over loopback DDS and HTTP.
#include <gtest/gtest.h>
#include <signal.h>

#include <algorithm>
#include <fstream>
#include <regex>
#include <sstream>

#include "dds_harness.hpp"
#include "http_client.hpp"

using namespace otolith;
using namespace otolith::testing;
using nlohmann::json;

namespace {
std::size_t count_of(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (auto p = text.find(what); p != std::string::npos; p = text.find(what, p + 1)) ++n;
  return n;
}

json classical_parameters_body(int port) {
  const json config = get(port, "/api/config").js();
  json body;
  for (const auto& p : config["parameters"]["classical"])
    body["algorithms"]["classical"][p["name"].get<std::string>()] = p["value"];
  return body;
}

/// `otolith sim` driving the slalom round and round, on the server's configuration.
std::vector<std::string> slalom_args(const std::string& config) {
  return {"sim", "--scenario", "slalom", "--loop", "--config", config};
}

/// Whether the server says ACTIVE within 20 s.
bool becomes_active(int port) {
  return wait_until([&] { return get(port, "/api/status").js()["mode"] == "ACTIVE"; }, 20.0);
}
}  // namespace

TEST(Switching, RequestsThatChangeNothingChangeNothing) {
  const int domain = 180, port = 18280;
  Observer observer(domain);
  Server s(domain, port, "engage:\n  engage_time_s: 0.3\n");
  ChildProcess sim(OTOLITH_BINARY, slalom_args(s.config), temp_path("switch-sim180.log"));
  ASSERT_TRUE(becomes_active(port)) << s.process.log();
  const json unchanged = classical_parameters_body(port);
  // WHEN the active algorithm is requested again, and its unchanged parameters are PUT, at 20 Hz for 3 s
  int answered = 0;
  bool ever_blending = false;
  for (int k = 0; k < 60; ++k) {
    const Reply a = post(port, "/api/algorithm", R"({"name": "classical"})");
    ASSERT_EQ(a.status, 200u) << a.body;
    EXPECT_EQ(a.js()["changed"], false);
    const Reply c = request(port, http::verb::put, "/api/config", unchanged.dump());
    ASSERT_EQ(c.status, 200u) << c.body;
    ever_blending = ever_blending || get(port, "/api/status").js()["switching"].get<bool>();
    ++answered;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  EXPECT_EQ(answered, 60);
  // THEN no instance was ever switched in: no blend, no switch in the log.
  EXPECT_FALSE(ever_blending);
  EXPECT_EQ(s.process.log().find("algorithm switched"), std::string::npos) << s.process.log();
  sim.signal(SIGTERM);
}

TEST(Switching, AStormOfRealSwitchesIsTakenOneAtATimeAndTheRestRefusedWith429) {
  const int domain = 181, port = 18281;
  Observer observer(domain);
  Server s(domain, port, "engage:\n  engage_time_s: 0.3\n");
  ChildProcess sim(OTOLITH_BINARY, slalom_args(s.config), temp_path("switch-sim181.log"));
  ASSERT_TRUE(becomes_active(port)) << s.process.log();
  // A calm reference: 6 s of the same drive with no switch.
  observer.clear();
  std::this_thread::sleep_for(std::chrono::seconds(6));
  const double calm_sway = peak_pose(observer.commands(), 1);
  // WHEN two algorithms are requested alternately at 20 Hz for 6 s
  observer.clear();
  int accepted = 0, refused = 0, unchanged = 0;
  const auto start = std::chrono::steady_clock::now();
  for (int k = 0; k < 120; ++k) {
    const Reply r = post(port, "/api/algorithm", json({{"name", k % 2 ? "classical" : "optimal"}}).dump());
    if (r.status == 200u && r.js()["changed"] == true)
      ++accepted;
    else if (r.status == 200u && r.js()["changed"] == false)
      ++unchanged;  // named the active one
    else if (r.status == 429u)
      ++refused;
    else
      FAIL() << r.status << " " << r.body;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  const double storm_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  sim.signal(SIGTERM);
  const auto commands = observer.commands();
  // THEN at most one switch per second (the blend) was taken, the rest refused, nothing jumped,
  EXPECT_GE(accepted, 2);
  EXPECT_LE(accepted, static_cast<int>(storm_s / 1.0) + 1);
  EXPECT_EQ(accepted + refused + unchanged, 120);
  EXPECT_GE(refused, 40) << accepted << " accepted, " << unchanged << " unchanged";
  EXPECT_EQ(count_of(s.process.log(), "algorithm switched"), static_cast<std::size_t>(accepted));
  const auto limits = platform::chalmers_workspace();
  ASSERT_GT(commands.size(), 300u);
  for (std::size_t i = 1; i < commands.size(); ++i) {
    const auto& a = commands[i - 1].message;
    const auto& b = commands[i].message;
    ASSERT_FALSE(platform::check(b.state, limits).has_value());
    const double gap = static_cast<double>(b.sequence_number - a.sequence_number);
    for (int d = 0; d < 6; ++d)
      ASSERT_LE(std::abs(b.state.velocity(d) - a.state.velocity(d)),
                limits.dof[static_cast<std::size_t>(d)].acceleration * 0.01 * gap * (1 + 1e-9));
  }
  // AND the platform moved about as much as the drive itself moves it (today's main: sway to 100 %
  // of its travel; the calm drive uses about a tenth of it).
  const double travel = limits.dof[1].position_max;
  EXPECT_LE(peak_pose(commands, 1), std::max(2.0 * calm_sway, calm_sway + 0.1 * travel))
      << "calm " << calm_sway << " m, storm " << peak_pose(commands, 1) << " m";
}

TEST(Switching, SighupsCoalesceAndAReloadAppliesOnlyWhatChangedAndNamesWhatNeedsARestart) {
  const int domain = 182, port = 18282;
  Server s(domain, port);
  const std::string original = [&] {
    std::ifstream in(s.config);
    std::stringstream t;
    t << in.rdbuf();
    return t.str();
  }();
  // An unchanged file: a reload switches nothing.
  s.process.signal(SIGHUP);
  ASSERT_TRUE(wait_until([&] { return s.process.log().find("no run-time change") != std::string::npos; }, 10.0))
      << s.process.log();
  EXPECT_EQ(s.process.log().find("algorithm switched"), std::string::npos);

  // A file that changes a run-time parameter and a restart-only field, then a storm of SIGHUPs.
  std::ofstream(s.config)
      << original
      << "loop:\n  park_timeout_s: 20\nalgorithms:\n  classical:\n    tilt_scale: {roll: 0.3, pitch: 0.35}\n";
  for (int k = 0; k < 1000; ++k) s.process.signal(SIGHUP);
  // THEN the API still answers, the parameter is applied, the restart-only field is named,
  EXPECT_EQ(get(port, "/api/status").status, 200u);
  auto tilt_scale = [&] { return parameter_value(port, "classical", "tilt_scale"); };
  EXPECT_TRUE(wait_until([&] { return tilt_scale() == json({0.3, 0.35}); }, 10.0)) << s.process.log();
  EXPECT_TRUE(wait_until(
      [&] { return s.process.log().find("need a restart): loop.park_timeout_s") != std::string::npos; }, 10.0))
      << s.process.log();
  // AND the 1000 signals became a handful of reloads, not 1000 queued ones.
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  EXPECT_LE(count_of(s.process.log(), "SIGHUP:"), 30u) << s.process.log();
  EXPECT_LE(count_of(s.process.log(), "algorithm switched"), 1u);
}

TEST(Switching, ABusyHttpPortIsAStartupErrorFoundBeforeDdsStarts) {
  const int domain = 183, port = 18283;
  // GIVEN the port is taken
  boost::asio::io_context ioc;
  boost::asio::ip::tcp::acceptor taken(ioc,
                                       {boost::asio::ip::make_address("127.0.0.1"), static_cast<unsigned short>(port)});
  Observer observer(domain);
  const std::string config = test_config(domain, "http:\n  listen: 127.0.0.1:" + std::to_string(port) + "\n");
  // WHEN the server (with its demo vehicle) starts
  ChildProcess serve(OTOLITH_BINARY, {"serve", "--config", config, "--demo", "slalom"},
                     temp_path("switch-busy183.log"));
  // THEN it exits 2 with one clear line (today: SIGABRT from a joinable thread during unwinding)
  EXPECT_EQ(serve.wait(20.0), 2) << serve.log();
  EXPECT_NE(serve.log().find("cannot listen on 127.0.0.1:" + std::to_string(port)), std::string::npos) << serve.log();
  // AND it never published a command.
  EXPECT_TRUE(observer.commands().empty());
}

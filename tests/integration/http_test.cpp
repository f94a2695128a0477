// The HTTP API and the WebSocket stream against the running server (real HTTP on loopback), and
// switching algorithms while the simulator drives it.
#include <gtest/gtest.h>
#include <signal.h>

#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <nlohmann/json.hpp>

#include <fstream>
#include <sstream>

#include "dds_harness.hpp"
#include "http_client.hpp"

using namespace otolith;
using namespace otolith::testing;
namespace beast = boost::beast;
namespace http = beast::http;
namespace net = boost::asio;
using tcp = net::ip::tcp;
using nlohmann::json;

TEST(Http, EveryEndpointAndEveryBadRequestGivesAClearAnswerAndChangesNothing) {
  const int domain = 67, port = 18167;
  Server s(domain, port, "engage:\n  engage_time_s: 0.3\n");
  ChildProcess sim(OTOLITH_BINARY, {"sim", "--scenario", "slalom", "--loop", "--config", s.config},
                   temp_path("http-sim67.log"));

  // Status, algorithms, the dashboard and its files.
  const auto status = get(port, "/api/status");
  ASSERT_EQ(status.status, 200u) << s.process.log();
  EXPECT_TRUE(status.js().contains("mode"));
  const auto algorithms = get(port, "/api/algorithms").js();
  EXPECT_EQ(algorithms["algorithms"].size(), 5u);
  EXPECT_EQ(algorithms["active"], "classical");
  EXPECT_EQ(get(port, "/").status, 200u);
  EXPECT_EQ(get(port, "/app.js").status, 200u);
  EXPECT_EQ(get(port, "/style.css").status, 200u);
  // The 3-D view (its own bundle, three.js inside it).
  EXPECT_EQ(get(port, "/view3d.js").status, 200u);
  {  // the hexapod of platform.kinematics, as config/otolith.yaml's defaults give it
    const json k = get(port, "/api/config").js()["kinematics"];
    ASSERT_EQ(k["base_joints_m"].size(), 6u);
    ASSERT_EQ(k["platform_joints_m"].size(), 6u);
    EXPECT_DOUBLE_EQ(k["base_to_platform_m"][2].get<double>(), -2.5);
    EXPECT_DOUBLE_EQ(k["actuator"]["min_length_m"].get<double>(), 1.880);
  }

  // Switch: known and unknown; bad JSON.
  EXPECT_EQ(post(port, "/api/algorithm", R"({"name": "optimal"})").status, 200u);
  EXPECT_EQ(active(port), "optimal");
  EXPECT_EQ(post(port, "/api/algorithm", R"({"name": "magic"})").status, 400u);
  EXPECT_EQ(post(port, "/api/algorithm", R"({"name": )").status, 400u);
  EXPECT_EQ(post(port, "/api/algorithm", R"({"nom": "mpc"})").status, 400u);
  EXPECT_EQ(active(port), "optimal");

  // Config: invalid values rejected with the field, nothing changed; a valid edit round-trips.
  auto tilt_scale = [&] { return parameter_value(port, "classical", "tilt_scale"); };
  const json before = tilt_scale();
  auto bad = request(port, http::verb::put, "/api/config", R"({"algorithms": {"classical": {"tilt_scale": [9, 9]}}})");
  EXPECT_EQ(bad.status, 400u);
  EXPECT_EQ(bad.js()["field"], "algorithms.classical.tilt_scale");
  bad = request(port, http::verb::put, "/api/config",
                R"({"algorithms": {"classical": {"tilt_scale": [0.5, 0.5], "bogus": 1}}})");
  EXPECT_EQ(bad.status, 400u);
  EXPECT_EQ(bad.js()["field"], "algorithms.classical.bogus");
  EXPECT_EQ(request(port, http::verb::put, "/api/config", R"({"loop": {"rate_hz": 50}})").status, 400u);
  EXPECT_EQ(request(port, http::verb::put, "/api/config", "not json").status, 400u);
  EXPECT_EQ(tilt_scale(), before);  // nothing changed, not even the valid half of the second request
  EXPECT_EQ(
      request(port, http::verb::put, "/api/config", R"({"algorithms": {"classical": {"tilt_scale": [0.5, 0.45]}}})")
          .status,
      200u);
  EXPECT_EQ(tilt_scale(), json({0.5, 0.45}));
  // A choice whose values are numbers takes a JSON integer as well as its text (it was refused:
  // "must be a string"); a fraction or another type is refused by name.
  auto reference_method = [&] { return parameter_value(port, "mpc", "reference_method"); };
  const json shipped_method = reference_method();
  EXPECT_TRUE(shipped_method.is_string());
  bad = request(port, http::verb::put, "/api/config", R"({"algorithms": {"mpc": {"reference_method": 1.5}}})");
  EXPECT_EQ(bad.status, 400u);
  EXPECT_EQ(bad.js()["field"], "algorithms.mpc.reference_method");
  bad = request(port, http::verb::put, "/api/config", R"({"algorithms": {"mpc": {"reference_method": 7}}})");
  EXPECT_EQ(bad.status, 400u);
  EXPECT_EQ(bad.js()["field"], "algorithms.mpc.reference_method");
  EXPECT_EQ(reference_method(), shipped_method);
  const auto as_number =
      request(port, http::verb::put, "/api/config", R"({"algorithms": {"mpc": {"reference_method": 3}}})");
  EXPECT_EQ(as_number.status, 200u) << as_number.body;
  EXPECT_EQ(reference_method(), "3");
  EXPECT_EQ(request(port, http::verb::put, "/api/config",
                    R"({"algorithms": {"mpc": {"reference_method": ")" + shipped_method.get<std::string>() + R"("}}})")
                .status,
            200u);
  EXPECT_EQ(reference_method(), shipped_method);

  // Limits of the protocol: oversize body, path traversal, unknown paths, wrong methods.
  EXPECT_EQ(post(port, "/api/algorithm", std::string(100 * 1024, ' ')).status, 413u);
  EXPECT_EQ(get(port, "/../etc/passwd").status, 400u);
  const unsigned encoded = get(port, "/static/..%2f..%2fetc/passwd").status;
  EXPECT_TRUE(encoded == 400u || encoded == 404u) << encoded;
  EXPECT_EQ(get(port, "/nothing-here").status, 404u);
  EXPECT_EQ(request(port, http::verb::delete_, "/api/status").status, 405u);
  EXPECT_EQ(get(port, "/api/engage").status, 405u);
  EXPECT_EQ(active(port), "optimal");

  // Metrics in Prometheus text.
  const auto metrics = get(port, "/metrics");
  EXPECT_EQ(metrics.status, 200u);
  EXPECT_NE(metrics.body.find("otolith_loop_period_seconds_bucket"), std::string::npos);
  EXPECT_NE(metrics.body.find("otolith_active_algorithm{name=\"optimal\"} 1"), std::string::npos);

  // Engage / park, and the session they make.
  ASSERT_TRUE(wait_until([&] { return get(port, "/api/status").js()["mode"] == "ACTIVE"; }, 20.0)) << s.process.log();
  EXPECT_EQ(post(port, "/api/park", "").status, 200u);
  ASSERT_TRUE(wait_until([&] { return get(port, "/api/status").js()["mode"] == "PARKED"; }, 40.0));
  ASSERT_TRUE(wait_until(
      [&] {
        const auto list = get(port, "/api/sessions").js();
        return list.is_array() && !list.empty() && list[0]["recording"] == false;
      },
      5.0));
  const auto session = get(port, "/api/sessions").js()[0];
  EXPECT_GE(session["samples"].get<int>(), 25);  // at least the 0.3 s of ENGAGING
  EXPECT_TRUE(session["metrics"]["f_y"]["rmse"].is_number());
  const auto csv = get(port, "/api/sessions/" + session["id"].get<std::string>() + "/samples.csv");
  EXPECT_EQ(csv.status, 200u);
  EXPECT_EQ(csv.body.rfind("t,mode,algorithm,fv_x", 0), 0u);
  EXPECT_EQ(get(port, "/api/sessions/nope").status, 404u);
  EXPECT_EQ(post(port, "/api/engage", "").status, 200u);
  EXPECT_TRUE(wait_until([&] { return get(port, "/api/status").js()["mode"] != "PARKED"; }, 10.0));
  sim.signal(SIGTERM);
}

TEST(Http, StateChangesNeedTheBearerTokenWhenOneIsConfigured) {
  const int domain = 68, port = 18168;
  Server s(domain, port, "  token: s3cret\n");
  EXPECT_EQ(get(port, "/api/status").status, 200u);  // reading needs no token
  EXPECT_EQ(post(port, "/api/algorithm", R"({"name": "mpc"})").status, 401u);
  EXPECT_EQ(post(port, "/api/algorithm", R"({"name": "mpc"})", "wrong").status, 401u);
  // So do the configuration file's and the operator's notes' requests
  // (docs/reference/http-api.md#web-security).
  for (const char* path :
       {"/api/config/save", "/api/config/restore", "/api/config/undo", "/api/markers", "/api/sessions/x/notes"})
    EXPECT_EQ(post(port, path, R"({"text": "a note"})", "wrong").status, 401u) << path;
  EXPECT_EQ(get(port, "/api/markers").js()["revision"], 0);  // no note was added
  EXPECT_EQ(active(port), "classical");
  EXPECT_EQ(post(port, "/api/algorithm", R"({"name": "mpc"})", "s3cret").status, 200u);
  EXPECT_EQ(active(port), "mpc");
}

TEST(Http, TheStreamSendsAtLeastTwentyFramesPerSecondAndASlowClientHurtsNoOne) {
  const int domain = 69, port = 18169;
  Server s(domain, port);
  net::io_context ioc;
  tcp::resolver resolver(ioc);
  // A client that connects and never reads.
  beast::websocket::stream<tcp::socket> slow(ioc);
  net::connect(slow.next_layer(), resolver.resolve("127.0.0.1", std::to_string(port)));
  slow.handshake("127.0.0.1:" + std::to_string(port), "/ws");
  // A client that reads.
  beast::websocket::stream<tcp::socket> ws(ioc);
  net::connect(ws.next_layer(), resolver.resolve("127.0.0.1", std::to_string(port)));
  ws.handshake("127.0.0.1:" + std::to_string(port), "/ws");
  const auto start = std::chrono::steady_clock::now();
  int frames = 0;
  std::uint64_t first_seq = 0, last_seq = 0;
  while (std::chrono::steady_clock::now() - start < std::chrono::seconds(3)) {
    beast::flat_buffer buffer;
    ws.read(buffer);
    const json frame = json::parse(beast::buffers_to_string(buffer.data()));
    ASSERT_TRUE(frame.contains("felt"));
    if (frames == 0) first_seq = frame["seq"];
    last_seq = frame["seq"];
    ++frames;
  }
  EXPECT_GE(frames, 60) << "frames in 3 s";  // configured 25/s; ≥ 20/s required
  EXPECT_GT(last_seq, first_seq);
  // The loop kept its rate: about 100 ticks per second of stream.
  const auto st = get(port, "/api/status").js();
  EXPECT_LT(st["timing"]["overruns"].get<int>(), 5);
  beast::error_code ec;
  ws.close(beast::websocket::close_code::normal, ec);
}

TEST(Http, SwitchingBetweenAllAlgorithmsUnderLoadNeverJumpsOrViolates) {
  const int domain = 70, port = 18170;
  Observer observer(domain);
  Server s(domain, port, "engage:\n  engage_time_s: 0.3\n");
  ChildProcess sim(OTOLITH_BINARY, {"sim", "--scenario", "mixed-drive", "--config", s.config},
                   temp_path("http-sim70.log"));
  ASSERT_TRUE(wait_until([&] { return get(port, "/api/status").js()["mode"] == "ACTIVE"; }, 20.0)) << s.process.log();
  const std::vector<std::string> order = {"mpc",     "adaptive", "nonlinear", "optimal",   "classical", "mpc",
                                          "optimal", "adaptive", "classical", "nonlinear", "mpc",       "classical"};
  for (const auto& name : order) {
    // One switch per second at most: a 429 (the previous blend still running on a loaded machine)
    // is retried, as a client following Retry-After would.
    unsigned status = 0;
    for (int attempt = 0; attempt < 20 && status != 200u; ++attempt) {
      status = post(port, "/api/algorithm", json({{"name", name}}).dump()).status;
      if (status == 429u) std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    ASSERT_EQ(status, 200u) << name;
    std::this_thread::sleep_for(std::chrono::milliseconds(1000));
  }
  sim.signal(SIGTERM);
  const auto commands = observer.commands();
  ASSERT_GT(commands.size(), 800u);
  const auto limits = platform::chalmers_workspace();
  for (std::size_t i = 1; i < commands.size(); ++i) {
    const auto& a = commands[i - 1].message;
    const auto& b = commands[i].message;
    ASSERT_FALSE(platform::check(b.state, limits).has_value()) << platform::check(b.state, limits)->describe();
    const double gap = static_cast<double>(b.sequence_number - a.sequence_number);
    for (int d = 0; d < 6; ++d) {
      const auto& l = limits.dof[static_cast<std::size_t>(d)];
      ASSERT_LE(std::abs(b.state.velocity(d) - a.state.velocity(d)), l.acceleration * 0.01 * gap * (1 + 1e-9))
          << "dof " << d << " at command " << b.sequence_number;
      ASSERT_LE(std::abs(b.state.pose(d) - a.state.pose(d)),
                (l.velocity + l.acceleration * 0.01) * 0.01 * gap * (1 + 1e-9))
          << "dof " << d << " at command " << b.sequence_number;
    }
  }
  EXPECT_NE(s.process.log().find("algorithm switched to nonlinear"), std::string::npos);
}

TEST(Http, SighupReloadsTheFileAndAnInvalidFileChangesNothing) {
  const int domain = 74, port = 18174;
  Server s(domain, port);
  auto tilt_scale = [&] { return parameter_value(port, "classical", "tilt_scale"); };
  const std::string original = [&] {
    std::ifstream in(s.config);
    std::stringstream t;
    t << in.rdbuf();
    return t.str();
  }();
  std::ofstream(s.config)
      << original << "algorithm: optimal\nalgorithms:\n  classical:\n    tilt_scale: {roll: 0.3, pitch: 0.35}\n";
  s.process.signal(SIGHUP);
  EXPECT_TRUE(wait_until([&] { return tilt_scale() == json({0.3, 0.35}); }, 10.0)) << s.process.log();
  EXPECT_TRUE(wait_until([&] { return active(port) == "optimal"; }, 10.0));
  // An invalid file: rejected with its line, nothing changes.
  std::ofstream(s.config) << original << "algorithm: classical\nalgorithms:\n  classical:\n    tilt_scale: [7, 7]\n";
  s.process.signal(SIGHUP);
  EXPECT_TRUE(wait_until([&] { return s.process.log().find("reload rejected") != std::string::npos; }, 10.0));
  EXPECT_EQ(tilt_scale(), json({0.3, 0.35}));
  EXPECT_EQ(active(port), "optimal");
}

// Issue 9, the HTTP side, through the real binary with raw sockets: hostile bytes and malformed
// requests are answered and the loop keeps publishing; HEAD has no body; cross-site requests,
// foreign Hosts and foreign-Origin /ws upgrades are refused; connection and WebSocket-client caps;
// the WebSocket read limit; the bearer scheme; a non-loopback listen needs a token; accept errors
// back off; /metrics histograms are complete. Issue 26: the operator gets through a slowloris and
// a WebSocket flood (per-address caps, idle timeouts, the oldest idle reclaimed first), downloads are
// streamed with bounded memory off the API thread, configuration save and restore refuse what the
// start refuses without blocking. Domains 100-119, ports 18200-18219.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>

#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <atomic>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>

#include "dds_harness.hpp"
#include "server/mcap/mcap_writer.hpp"

using namespace otolith;
using namespace otolith::testing;
namespace beast = boost::beast;
namespace net = boost::asio;
using tcp = net::ip::tcp;
using nlohmann::json;

namespace {
/// A plain TCP connection to 127.0.0.1:port (closed on destruction).
class Raw {
 public:
  explicit Raw(int port, const char* source = nullptr) {
    fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    if (source != nullptr) {  // another loopback address (127.0.0.2) is another client address
      sockaddr_in from{};
      from.sin_family = AF_INET;
      ::inet_pton(AF_INET, source, &from.sin_addr);
      ::bind(fd_, reinterpret_cast<sockaddr*>(&from), sizeof from);
    }
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<std::uint16_t>(port));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    connected_ = ::connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
  }
  ~Raw() {
    if (fd_ >= 0) ::close(fd_);
  }
  Raw(const Raw&) = delete;
  Raw& operator=(const Raw&) = delete;
  bool connected() const { return connected_; }
  void send(const std::string& bytes) {
    std::size_t done = 0;
    while (done < bytes.size()) {
      const ssize_t n = ::send(fd_, bytes.data() + done, bytes.size() - done, MSG_NOSIGNAL);
      if (n <= 0) return;
      done += static_cast<std::size_t>(n);
    }
  }
  /// Reads until the peer closes (closed() then true), `enough` says stop, or timeout_s passes.
  std::string receive(double timeout_s, const std::function<bool(const std::string&)>& enough = {}) {
    std::string data;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (!closed_) {
      const auto left =
          std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
      if (left.count() <= 0) break;
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, static_cast<int>(left.count())) <= 0) break;
      char buffer[65536];
      const ssize_t n = ::recv(fd_, buffer, sizeof buffer, 0);
      if (n <= 0) {
        closed_ = true;
        break;
      }
      data.append(buffer, static_cast<std::size_t>(n));
      if (enough && enough(data)) break;
    }
    return data;
  }
  bool closed() const { return closed_; }

 private:
  int fd_ = -1;
  bool connected_ = false;
  bool closed_ = false;
};

unsigned status_of(const std::string& response) {
  if (response.rfind("HTTP/1.", 0) != 0 || response.size() < 12) return 0;
  return static_cast<unsigned>(std::stoi(response.substr(9, 3)));
}
bool complete_response(const std::string& d) {
  const auto end = d.find("\r\n\r\n");
  if (end == std::string::npos) return false;
  const auto cl = d.find("Content-Length: ");
  if (cl == std::string::npos || cl > end) return true;
  return d.size() >= end + 4 + std::stoul(d.substr(cl + 16));
}

std::string escaped(const std::string& bytes) {
  std::string out;
  for (const char ch : bytes) {
    const auto c = static_cast<unsigned char>(ch);
    if (c >= 0x20 && c < 0x7f) {
      out.push_back(ch);
    } else {
      char hex[8];
      std::snprintf(hex, sizeof hex, "\\x%02x", c);
      out += hex;
    }
  }
  return out;
}

std::string host(int port) {
  return "127.0.0.1:" + std::to_string(port);
}

/// One request on a fresh connection (Connection: close); the whole response.
std::string raw_exchange(int port, const std::string& head_and_body, double timeout_s = 10.0) {
  Raw raw(port);
  raw.send(head_and_body);
  return raw.receive(timeout_s);
}
std::string http_request(int port, const std::string& method, const std::string& target,
                         const std::string& extra_headers = "", const std::string& body = "",
                         const std::string& host_header = "") {
  std::string r = method + " " + target + " HTTP/1.1\r\nHost: " + (host_header.empty() ? host(port) : host_header) +
                  "\r\nConnection: close\r\n" + extra_headers;
  if (!body.empty() || method == "POST" || method == "PUT")
    r += "Content-Length: " + std::to_string(body.size()) + "\r\n";
  return raw_exchange(port, r + "\r\n" + body);
}
std::string body_of(const std::string& response) {
  const auto end = response.find("\r\n\r\n");
  return end == std::string::npos ? "" : response.substr(end + 4);
}
json get_json(int port, const std::string& target) {
  return json::parse(body_of(http_request(port, "GET", target)), nullptr, false);
}
std::string active(int port) {
  const json j = get_json(port, "/api/algorithms");
  return j.is_object() ? j.value("active", "") : "";
}
std::string upgrade_request(int port, const std::string& extra = "", const std::string& target = "/ws") {
  return "GET " + target + " HTTP/1.1\r\nHost: " + host(port) +
         "\r\nUpgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
         "Sec-WebSocket-Version: 13\r\n" +
         extra + "\r\n";
}
/// Status line of a /ws upgrade attempt (101 accepted), on a connection kept in `keep` if given.
unsigned upgrade(int port, const std::string& extra = "", std::unique_ptr<Raw>* keep = nullptr) {
  auto raw = std::make_unique<Raw>(port);
  raw->send(upgrade_request(port, extra));
  const std::string reply =
      raw->receive(10.0, [](const std::string& d) { return d.find("\r\n\r\n") != std::string::npos; });
  if (keep) *keep = std::move(raw);
  return status_of(reply);
}

using WebSocket = beast::websocket::stream<tcp::socket>;
std::unique_ptr<WebSocket> websocket(net::io_context& ioc, int port) {
  auto ws = std::make_unique<WebSocket>(ioc);
  tcp::resolver resolver(ioc);
  net::connect(ws->next_layer(), resolver.resolve("127.0.0.1", std::to_string(port)));
  ws->handshake(host(port), "/ws");
  return ws;
}

struct Server {
  Server(int domain, int port, const std::string& extra = "", const std::string& shell_prefix = "",
         const std::string& listen_host = "127.0.0.1")
      : config(test_config(domain, "http:\n  listen: " + listen_host + ":" + std::to_string(port) +
                                       "\n  sessions_dir: " + temp_path("sessions-" + std::to_string(domain)) + "\n" +
                                       extra)),
        process(
            shell_prefix.empty() ? OTOLITH_BINARY : "/bin/sh",
            shell_prefix.empty()
                ? serve_args(config)
                : std::vector<std::string>{"-c", shell_prefix + " exec " OTOLITH_BINARY " serve --config " + config},
            temp_path("hardening-serve-" + std::to_string(domain) + ".log")),
        port_(port) {
    up = wait_until([&] { return status_of(http_request(port_, "GET", "/api/status")) == 200; }, 20.0);
  }
  ~Server() {
    process.signal(SIGTERM);
    process.wait(40.0);
  }
  std::string config;
  ChildProcess process;
  int port_;
  bool up = false;
};
}  // namespace

TEST(HttpHardening, NonUtf8AndHostileBytesAreAnsweredAndTheLoopKeepsPublishing) {
  const int domain = 100, port = 18200;
  Observer observer(domain);
  Server s(domain, port, "engage:\n  engage_time_s: 0.3\n");
  ASSERT_TRUE(s.up) << s.process.log();
  ChildProcess sim(OTOLITH_BINARY, {"sim", "--scenario", "slalom", "--loop", "--config", s.config},
                   temp_path("hardening-sim100.log"));
  ASSERT_TRUE(wait_until([&] { return get_json(port, "/api/status").value("mode", "") == "ACTIVE"; }, 20.0))
      << s.process.log();
  // Each of these killed the server with SIGABRT (json::dump of a message carrying the raw bytes).
  const std::vector<std::string> targets = {
      "/\xff",   "/api/\xc3\x28", "/api/sessions/\xfe\xff", "/\x80x?y=\xff", "/api/sessions/\xed\xa0\x80/samples.csv",
      "/%ff\xff"};
  for (const auto& target : targets) {
    const unsigned status = status_of(http_request(port, "GET", target));
    EXPECT_TRUE(status == 400u || status == 404u) << escaped(target) << ": " << status;
  }
  // Non-UTF-8 in a JSON body and in a header value.
  EXPECT_EQ(status_of(http_request(port, "POST", "/api/algorithm", "Content-Type: application/json\r\n",
                                   "{\"name\": \"\xff\"}")),
            400u);
  EXPECT_EQ(status_of(http_request(port, "GET", "/api/status", "X-Junk: \xff\xfe\r\n")), 200u);
  EXPECT_TRUE(s.process.running()) << s.process.log();
  // Still the same algorithm, still ACTIVE, and the commands keep coming.
  EXPECT_EQ(active(port), "classical");
  EXPECT_EQ(get_json(port, "/api/status").value("mode", ""), "ACTIVE");
  const std::size_t before = observer.commands().size();
  EXPECT_TRUE(wait_until([&] { return observer.commands().size() > before + 30; }, 5.0));
  const auto commands = observer.commands();
  ASSERT_FALSE(commands.empty());
  EXPECT_EQ(commands.back().message.mode, cueing::CueingMode::kActive);
  EXPECT_TRUE(s.process.running());
  sim.signal(SIGTERM);
}

TEST(HttpHardening, MalformedRequestsGet400AndAreClosedAndHeadHasNoBody) {
  const int domain = 101, port = 18201;
  Server s(domain, port);
  ASSERT_TRUE(s.up) << s.process.log();
  for (const std::string bad :
       {"NOT A REQUEST\r\n\r\n", "GET / HTTP/1.1\r\nno colon here\r\n\r\n", "GET /\x01 HTTP/1.1\r\nHost: x\r\n\r\n",
        "GET / HTTP/1.1\r\nContent-Length: abc\r\n\r\n",
        "\x16\x03\x01\x02\x00\x01\x00\x01\xfc\x03\x03"}) {  // the last: a TLS ClientHello
    Raw raw(port);
    raw.send(bad);
    const std::string reply = raw.receive(10.0);
    EXPECT_EQ(status_of(reply), 400u) << "reply: " << reply.substr(0, 40);
    EXPECT_TRUE(raw.closed());
  }
  // HEAD: the GET's headers (its Content-Length), no body. The connection closes after it, so
  // every byte the server sent is here.
  for (const std::string target : {"/", "/app.js", "/api/status", "/nothing-here"}) {
    const std::string get = http_request(port, "GET", target);
    const std::string head = http_request(port, "HEAD", target);
    EXPECT_EQ(status_of(head), status_of(get)) << target;
    const auto end = head.find("\r\n\r\n");
    ASSERT_NE(end, std::string::npos) << target;
    EXPECT_EQ(head.size(), end + 4) << target << ": HEAD sent a body";
    const auto cl = head.find("Content-Length: ");
    ASSERT_NE(cl, std::string::npos) << target;
    if (target != "/api/status")  // the status changes between the two requests
      EXPECT_EQ(std::stoul(head.substr(cl + 16)), body_of(get).size()) << target;
    else
      EXPECT_GT(std::stoul(head.substr(cl + 16)), 0u);
  }
  EXPECT_TRUE(s.process.running());

  // /metrics: complete histograms (cumulative buckets ending at +Inf == _count, a _sum).
  ASSERT_TRUE(wait_until([&] { return get_json(port, "/api/status").value("seq", 0) > 10; }, 10.0));
  const std::string metrics = body_of(http_request(port, "GET", "/metrics"));
  for (const std::string name : {"otolith_loop_period_seconds", "otolith_step_time_seconds"}) {
    std::istringstream lines(metrics);
    std::string line;
    long long previous = -1, inf = -1, count = -2;
    bool sum = false;
    while (std::getline(lines, line)) {
      if (line.rfind(name + "_bucket{le=\"", 0) == 0) {
        const long long v = std::stoll(line.substr(line.rfind(' ') + 1));
        EXPECT_GE(v, previous) << line;
        previous = v;
        if (line.find("le=\"+Inf\"") != std::string::npos) inf = v;
      } else if (line.rfind(name + "_sum ", 0) == 0) {
        sum = true;
      } else if (line.rfind(name + "_count ", 0) == 0) {
        count = std::stoll(line.substr(line.rfind(' ') + 1));
      }
    }
    EXPECT_TRUE(sum) << name;
    EXPECT_EQ(inf, count) << name;
    EXPECT_GT(count, 0) << name;
  }
  const json status = get_json(port, "/api/status");
  EXPECT_TRUE(status["timing"].contains("period_max_us"));
}

TEST(HttpHardening, CrossSiteRequestsForeignHostsAndForeignWebSocketOriginsAreRefused) {
  const int domain = 102, port = 18202;
  Server s(domain, port, "  allowed_origins: [\"http://dash.example:9000\"]\n  allowed_hosts: [rig.local]\n");
  ASSERT_TRUE(s.up) << s.process.log();
  const std::string evil = "Origin: http://evil.example\r\nContent-Type: text/plain\r\n";
  // What any web page can send (a "simple" cross-site request, no preflight): refused, nothing changes.
  EXPECT_EQ(status_of(http_request(port, "POST", "/api/algorithm", evil, R"({"name": "mpc"})")), 403u);
  EXPECT_EQ(status_of(http_request(port, "PUT", "/api/config", evil,
                                   R"({"algorithms": {"classical": {"tilt_scale": [0.1, 0.1]}}})")),
            403u);
  EXPECT_EQ(status_of(http_request(port, "POST", "/api/park", evil)), 403u);
  EXPECT_EQ(status_of(http_request(port, "POST", "/api/algorithm", "Origin: null\r\n", R"({"name": "mpc"})")), 403u);
  EXPECT_EQ(active(port), "classical");
  const json config = get_json(port, "/api/config");
  for (const auto& p : config["parameters"]["classical"])
    if (p["name"] == "tilt_scale") EXPECT_NE(p["value"], json({0.1, 0.1}));
  // The dashboard's own origin, a configured one, and no Origin at all (curl) are accepted (one
  // switch only: switches are rate-limited).
  EXPECT_EQ(status_of(http_request(port, "POST", "/api/algorithm", "Origin: http://" + host(port) + "\r\n",
                                   R"({"name": "optimal"})")),
            200u);
  EXPECT_EQ(active(port), "optimal");
  EXPECT_EQ(status_of(http_request(port, "POST", "/api/park", "Origin: http://dash.example:9000\r\n")), 200u);
  EXPECT_EQ(status_of(http_request(port, "POST", "/api/engage", "")), 200u);

  // Host: the listen address, localhost with the port, a configured name; nothing else (DNS rebinding).
  EXPECT_EQ(status_of(http_request(port, "GET", "/api/status", "", "", "evil.example:" + std::to_string(port))), 421u);
  EXPECT_EQ(status_of(http_request(port, "GET", "/api/status", "", "", "127.0.0.1")), 421u);
  EXPECT_EQ(status_of(http_request(port, "GET", "/", "", "", "127.0.0.1:1")), 421u);
  EXPECT_EQ(status_of(raw_exchange(port, "GET /api/status HTTP/1.0\r\n\r\n")), 421u);
  EXPECT_EQ(status_of(http_request(port, "GET", "/api/status", "", "", "localhost:" + std::to_string(port))), 200u);
  EXPECT_EQ(status_of(http_request(port, "GET", "/api/status", "", "", "rig.local")), 200u);
  // A rebinding page: its own name in Host and Origin.
  const std::string rebound = "rebind.example:" + std::to_string(port);
  EXPECT_EQ(status_of(http_request(port, "POST", "/api/algorithm", "Origin: http://" + rebound + "\r\n",
                                   R"({"name": "mpc"})", rebound)),
            421u);
  EXPECT_EQ(active(port), "optimal");

  // /ws upgrades: a foreign Origin or Host is refused; the own origin and no Origin are accepted.
  EXPECT_EQ(upgrade(port, "Origin: http://evil.example\r\n"), 403u);
  EXPECT_EQ(upgrade(port, "Origin: http://" + host(port) + "\r\n"), 101u);
  EXPECT_EQ(upgrade(port), 101u);
  {
    Raw raw(port);
    raw.send("GET /ws HTTP/1.1\r\nHost: " + rebound +
             "\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
             "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\nOrigin: http://" +
             rebound + "\r\n\r\n");
    EXPECT_EQ(status_of(raw.receive(10.0)), 421u);
  }
  EXPECT_TRUE(s.process.running());
}

TEST(HttpHardening, AtTheCapsTheOldestStreamAndTheOldestIdleConnectionMakeRoom) {
  const int domain = 103, port = 18203;
  Server s(domain, port, "  max_connections: 6\n  max_websocket_clients: 2\n");
  ASSERT_TRUE(s.up) << s.process.log();
  // A third WebSocket client replaces the oldest one (none of them reads; no queue is full yet)
  std::unique_ptr<Raw> ws1, ws2, ws3;
  ASSERT_EQ(upgrade(port, "", &ws1), 101u);
  ASSERT_EQ(upgrade(port, "", &ws2), 101u);
  ASSERT_EQ(upgrade(port, "", &ws3), 101u);  // today: 503
  ws1->receive(5.0);                         // the frames it was sent, then the close
  EXPECT_TRUE(ws1->closed());
  ws2->receive(0.3);
  EXPECT_FALSE(ws2->closed());
  // Four idle keep-alive HTTP connections (each answered once): 6 open with the two streams.
  std::vector<std::unique_ptr<Raw>> idle;
  for (int i = 0; i < 4; ++i) {
    idle.push_back(std::make_unique<Raw>(port));
    idle.back()->send("GET /api/status HTTP/1.1\r\nHost: " + host(port) + "\r\n\r\n");
    EXPECT_EQ(status_of(idle.back()->receive(10.0, complete_response)), 200u);
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  // A fresh request closes the oldest idle connection and is answered (today: 503)
  EXPECT_EQ(status_of(http_request(port, "GET", "/api/status")), 200u);
  EXPECT_EQ(status_of(http_request(port, "POST", "/api/engage")), 200u);
  idle[0]->receive(2.0);
  EXPECT_TRUE(idle[0]->closed());  // the oldest idle one
  idle[3]->receive(0.2);
  EXPECT_FALSE(idle[3]->closed());  // the newest is kept
  ws3->receive(0.2);
  EXPECT_FALSE(ws3->closed());
  EXPECT_TRUE(s.process.running());
  EXPECT_NE(s.process.log().find("connection limit (6) reached"), std::string::npos) << s.process.log();
}

TEST(HttpHardening, AClientSendingAnOversizeWebSocketMessageIsDroppedAndOthersKeepStreaming) {
  const int domain = 104, port = 18204;
  Server s(domain, port);
  ASSERT_TRUE(s.up) << s.process.log();
  net::io_context ioc;
  auto loud = websocket(ioc, port);
  auto quiet = websocket(ioc, port);
  beast::flat_buffer buffer;
  quiet->read(buffer);  // streaming
  loud->write(net::buffer(std::string(8 * 1024, 'x')));
  // The loud one is closed by the server (close code 1009) within a bounded time.
  bool dropped = false;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (std::chrono::steady_clock::now() < deadline) {
    beast::flat_buffer b;
    beast::error_code ec;
    loud->read(b, ec);
    if (ec) {
      dropped = true;
      break;
    }
  }
  EXPECT_TRUE(dropped);
  EXPECT_EQ(loud->reason().code, beast::websocket::close_code::too_big);
  // The other one keeps receiving frames, and a small message is fine.
  quiet->write(net::buffer(std::string(100, 'y')));
  int frames = 0;
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(1);
  while (std::chrono::steady_clock::now() < until) {
    beast::flat_buffer b;
    quiet->read(b);
    ++frames;
  }
  EXPECT_GE(frames, 10);
  EXPECT_TRUE(s.process.running());
}

TEST(HttpHardening, TheBearerSchemeIsCaseInsensitive) {
  const int domain = 105, port = 18205;
  Server s(domain, port, "  token: s3cret\n");
  ASSERT_TRUE(s.up) << s.process.log();
  auto post = [&](const std::string& authorization, const std::string& path, const std::string& body = "") {
    return status_of(http_request(port, "POST", path,
                                  authorization.empty() ? "" : "authorization: " + authorization + "\r\n", body));
  };
  EXPECT_EQ(post("bearer s3cret", "/api/algorithm", R"({"name": "mpc"})"), 200u);
  EXPECT_EQ(active(port), "mpc");
  EXPECT_EQ(post("BEARER s3cret", "/api/park"), 200u);
  for (const std::string wrong : {"Bearer s3cre", "Bearer s3cretX", "bearer S3CRET", "Basic s3cret", "s3cret", ""}) {
    EXPECT_EQ(post(wrong, "/api/algorithm", R"({"name": "classical"})"), 401u) << wrong;
    EXPECT_EQ(post(wrong, "/api/engage"), 401u) << wrong;
  }
  EXPECT_EQ(active(port), "mpc");
}

TEST(HttpHardening, ANonLoopbackListenWithoutATokenRefusesToStart) {
  const int domain = 106, port = 18206;
  const std::string open_config = test_config(domain, "http:\n  listen: 0.0.0.0:" + std::to_string(port) + "\n");
  ChildProcess refused(OTOLITH_BINARY, serve_args(open_config), temp_path("hardening-open106.log"));
  const auto code = refused.wait(20.0);
  ASSERT_TRUE(code.has_value()) << refused.log();
  EXPECT_EQ(*code, 2) << refused.log();
  EXPECT_NE(refused.log().find("http.token"), std::string::npos) << refused.log();
  EXPECT_NE(refused.log().find("allow_unauthenticated"), std::string::npos) << refused.log();

  // Explicitly allowed: it starts; an IP literal Host with the port is fine, a name is not.
  Server s(domain, port, "  allow_unauthenticated: true\n", "", "0.0.0.0");
  ASSERT_TRUE(s.up) << s.process.log();
  EXPECT_EQ(status_of(http_request(port, "GET", "/api/status", "", "", "attacker.example:" + std::to_string(port))),
            421u);
}

TEST(HttpHardening, AcceptErrorsBackOffWithOneLogLinePerBurst) {
  const int domain = 107, port = 18207;
  // A small descriptor limit for the server only, and a connection cap above it: accept() fails
  // with EMFILE while the connections below are open.
  Server s(domain, port, "  max_connections: 1000\n  max_connections_per_address: 1000\n", "ulimit -n 96;");
  ASSERT_TRUE(s.up) << s.process.log();
  std::vector<std::unique_ptr<Raw>> flood;
  for (int i = 0; i < 150; ++i) flood.push_back(std::make_unique<Raw>(port));
  std::this_thread::sleep_for(std::chrono::seconds(2));
  const std::string log = s.process.log();
  std::size_t lines = 0;
  for (std::size_t at = log.find("accept:"); at != std::string::npos; at = log.find("accept:", at + 1)) ++lines;
  EXPECT_GE(lines, 1u) << "the flood did not reach the descriptor limit";
  EXPECT_LE(lines, 3u) << "accept errors are logged per attempt";
  flood.clear();
  EXPECT_TRUE(wait_until([&] { return status_of(http_request(port, "GET", "/api/status")) == 200; }, 10.0))
      << s.process.log().substr(0, 2000);
  EXPECT_TRUE(s.process.running());
}

// ---- issue 26: availability under attack (the operator's reserve), downloads, configuration files

namespace {
std::uint64_t proc_kb(pid_t pid, const std::string& key) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind(key, 0) == 0) return std::stoull(line.substr(key.size()));
  return ~0ULL;
}

/// Slowloris: `count` sockets that connect and dribble a request header (never completing it),
/// reopened as soon as the server closes one, until stop(). From `source`.
class Slowloris {
 public:
  Slowloris(int port, int count, const char* source = "127.0.0.1")
      : thread_([this, port, count, source] {
          std::vector<std::unique_ptr<Raw>> sockets;
          int step = 0;
          while (!stop_) {
            for (auto& s : sockets)
              if (s->closed() || !s->connected()) s.reset();
            sockets.erase(std::remove(sockets.begin(), sockets.end(), nullptr), sockets.end());
            while (static_cast<int>(sockets.size()) < count && !stop_) {
              sockets.push_back(std::make_unique<Raw>(port, source));
              sockets.back()->send("GET /api/status HTTP/1.1\r\n");
              opened_.fetch_add(1);
            }
            for (auto& s : sockets) {
              if (step % 10 == 0) s->send("X-a: b\r\n");
              s->receive(0.0);  // notices a close
            }
            ++step;
            std::this_thread::sleep_for(std::chrono::milliseconds(20));
          }
        }) {}
  ~Slowloris() { stop(); }
  void stop() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
  }
  int opened() const { return opened_.load(); }

 private:
  std::atomic<bool> stop_{false};
  std::atomic<int> opened_{0};
  std::thread thread_;
};
}  // namespace

TEST(HttpHardening, TheOperatorGetsThroughASlowlorisAndAWebSocketFlood) {
  const int domain = 108, port = 18208;
  Server s(domain, port);  // the default caps: 64 connections, 16 WebSocket clients
  ASSERT_TRUE(s.up) << s.process.log();
  // GIVEN 16 WebSocket clients that never read, and 70 sockets that never finish a request,
  // reopened as they close (all from the operator's own address: loopback)
  std::vector<std::unique_ptr<Raw>> flood;
  for (int i = 0; i < 16; ++i) {
    std::unique_ptr<Raw> ws;
    ASSERT_EQ(upgrade(port, "", &ws), 101u);
    flood.push_back(std::move(ws));
  }
  Slowloris attack(port, 70);
  std::this_thread::sleep_for(std::chrono::seconds(1));
  // WHEN the operator loads a fresh page, opens its stream and parks, 40 times over 4 s
  int answered = 0, streams = 0, parks = 0;
  for (int k = 0; k < 40; ++k) {
    const std::string target = k % 4 == 0 ? "/" : k % 4 == 1 ? "/app.js" : "/api/status";
    answered += status_of(http_request(port, "GET", target)) == 200;
    if (k % 10 == 0) {
      std::unique_ptr<Raw> ws;
      if (upgrade(port, "", &ws) == 101) {
        // a frame arrives on the new stream
        const std::string frame = ws->receive(5.0, [](const std::string& d) { return d.size() > 100; });
        streams += frame.size() > 100;
      }
      parks += status_of(http_request(port, "POST", "/api/park")) == 200;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  attack.stop();
  std::printf("[measure] under the flood (%d slow sockets opened): %d/40 answered, %d/4 streams, %d/4 parks\n",
              attack.opened(), answered, streams, parks);
  // THEN every request got through (today: 39 of 40 answered 503, no stream, no park)
  EXPECT_EQ(answered, 40) << s.process.log().substr(0, 3000);
  EXPECT_EQ(streams, 4);
  EXPECT_EQ(parks, 4);
  EXPECT_TRUE(s.process.running());
}

TEST(HttpHardening, OneAddressKeepsAtMostItsShareOfConnectionsTheOldestIdleReclaimedFirst) {
  const int domain = 109, port = 18209;
  Server s(domain, port, "  max_connections_per_address: 8\n");
  ASSERT_TRUE(s.up) << s.process.log();
  // 20 idle sockets from another client address: the server keeps its newest 8
  std::vector<std::unique_ptr<Raw>> held;
  for (int i = 0; i < 20; ++i) {
    held.push_back(std::make_unique<Raw>(port, "127.0.0.2"));
    ASSERT_TRUE(held.back()->connected());
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  std::vector<int> closed;
  for (int i = 0; i < 20; ++i) {
    held[static_cast<std::size_t>(i)]->receive(0.2);
    if (held[static_cast<std::size_t>(i)]->closed()) closed.push_back(i);
  }
  EXPECT_EQ(closed, (std::vector<int>{0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11})) << "the oldest 12 are reclaimed";
  // and the operator's address is not touched by it
  EXPECT_EQ(status_of(http_request(port, "GET", "/api/status")), 200u);
  // An idle connection is closed after the idle timeout (10 s), a busy one is not
  Raw idle(port);
  Raw busy(port);
  busy.send("GET /api/status HTTP/1.1\r\nHost: " + host(port) + "\r\n\r\n");
  EXPECT_EQ(status_of(busy.receive(5.0, complete_response)), 200u);
  const std::string nothing = idle.receive(13.0);
  EXPECT_TRUE(nothing.empty() || status_of(nothing) == 408u) << nothing;
  EXPECT_TRUE(idle.closed());
  EXPECT_TRUE(s.process.running());
}

TEST(HttpHardening, DownloadsAreStreamedWithBoundedMemoryAndTheApiStaysLive) {
  const int domain = 110, port = 18210;
  // GIVEN a closed session with a 32 MB MCAP
  const std::string dir = temp_path("sessions-110");
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  ::chmod(dir.c_str(), 0755);
  const std::string id = "20250101-000010";
  std::ofstream(dir + "/" + id + ".csv") << "t,mode\n";
  std::ofstream(dir + "/" + id + ".json")
      << json({{"id", id}, {"start", "2025-01-01T00:00:10Z"}, {"complete", true}, {"rows", 0}, {"samples", 0}}).dump();
  mcap::Writer writer("otolith", "test");
  const auto channel = writer.add_channel(writer.add_schema("b", "jsonschema", "{}"), "/b", "json", {});
  const std::string payload(64 * 1024, 'm');
  for (int k = 0; k < 512; ++k) {
    writer.add_message(channel, 1000 + k, 1000 + k, payload);
    writer.end_chunk();
  }
  writer.finish();
  const std::string mcap_bytes = writer.out();
  std::ofstream(dir + "/" + id + ".mcap", std::ios::binary) << mcap_bytes;
  ASSERT_GT(mcap_bytes.size(), 32u << 20);
  Server s(domain, port, "  max_connections_per_address: 64\n");  // 40 at once from one address
  ASSERT_TRUE(s.up) << s.process.log();
  const std::uint64_t rss_before = proc_kb(s.process.pid(), "VmRSS:");

  // WHEN 40 clients ask for it and never read
  const std::string request = "GET /api/sessions/" + id + "/session.mcap HTTP/1.1\r\nHost: " + host(port) + "\r\n\r\n";
  std::vector<std::unique_ptr<Raw>> clients;
  for (int i = 0; i < 40; ++i) {
    clients.push_back(std::make_unique<Raw>(port));
    clients.back()->send(request);
  }
  // THEN the API answers meanwhile (today: frozen ~15 s), memory stays bounded (today: 1.28 GB)
  int answered = 0;
  for (int k = 0; k < 20; ++k) {
    answered += status_of(http_request(port, "GET", "/api/status")) == 200;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  const std::uint64_t rss_during = proc_kb(s.process.pid(), "VmRSS:");
  std::printf("[measure] 40 non-reading downloads of %zu bytes: RSS %llu kB -> %llu kB\n", mcap_bytes.size(),
              static_cast<unsigned long long>(rss_before), static_cast<unsigned long long>(rss_during));
  EXPECT_EQ(answered, 20);
  EXPECT_LT(rss_during, rss_before + 64 * 1024) << "kB";
  // AND at most half of http.max_downloads (8) stream at once to one client address (all of these
  // are on loopback), the others are told to come back later
  int streaming = 0, refused = 0;
  for (auto& c : clients) {
    const std::string head =
        c->receive(5.0, [](const std::string& d) { return d.find("\r\n\r\n") != std::string::npos; });
    const unsigned st = status_of(head);
    streaming += st == 200;
    refused += st == 503 && head.find("Retry-After") != std::string::npos;
  }
  EXPECT_EQ(streaming, 4);
  EXPECT_EQ(refused, 36);
  clients.clear();
  // AND a client that reads gets the file byte for byte (once the slots are free again)
  std::string body;
  ASSERT_TRUE(wait_until(
      [&] {
        Raw reader(port);
        reader.send("GET /api/sessions/" + id + "/session.mcap HTTP/1.1\r\nHost: " + host(port) +
                    "\r\nConnection: close\r\n\r\n");
        const std::string all = reader.receive(60.0);
        if (status_of(all) != 200) return false;
        body = body_of(all);
        return true;
      },
      30.0));
  EXPECT_EQ(body.size(), mcap_bytes.size());
  EXPECT_TRUE(body == mcap_bytes);
  EXPECT_TRUE(s.process.running());
}

TEST(HttpHardening, SavingOrRestoringTheConfigurationRefusesWhatTheStartRefusesWithoutBlocking) {
  const int domain = 111, port = 18211;
  Server s(domain, port);
  ASSERT_TRUE(s.up) << s.process.log();
  const std::string path = s.config;
  const std::string original = [&] {
    std::ifstream in(path);
    std::stringstream t;
    t << in.rdbuf();
    return t.str();
  }();
  // A save with a change, so that there is a backup to restore.
  ASSERT_EQ(status_of(http_request(port, "PUT", "/api/config", "Content-Type: application/json\r\n",
                                   R"({"algorithms": {"classical": {"tilt_scale": [0.5, 0.5]}}})")),
            200u);
  const std::string saved = http_request(port, "POST", "/api/config/save");
  ASSERT_EQ(status_of(saved), 200u) << saved;
  const std::string dir = std::filesystem::path(path).parent_path().string();
  auto backups = [&] {
    int n = 0;
    for (const auto& e : std::filesystem::directory_iterator(dir))
      n += e.path().filename().string().rfind(std::filesystem::path(path).filename().string() + ".bak-", 0) == 0;
    return n;
  };
  const int backups_before = backups();

  struct Case {
    std::string name, says;
    std::function<void()> make;
  };
  const std::vector<Case> cases = {
      {"a 100 MB file", "larger than",
       [&] { std::ofstream(path) << original << "# " << std::string(100u << 20, 'x') << "\n"; }},
      {"a link to /dev/zero", "not a regular file", [&] { std::filesystem::create_symlink("/dev/zero", path); }},
      {"a FIFO", "not a regular file", [&] { ASSERT_EQ(::mkfifo(path.c_str(), 0644), 0); }},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    std::filesystem::remove(path);
    c.make();
    // THEN save and restore are refused with the reason, at once, and the API answers (today: a
    // FIFO blocks the HTTP thread for good, /dev/zero grows the process to 5.4 GB, 100 MB take 22 s)
    const std::string save = http_request(port, "POST", "/api/config/save");
    EXPECT_EQ(status_of(save), 409u) << save;
    EXPECT_NE(body_of(save).find(c.says), std::string::npos) << save;
    const std::string restore = http_request(port, "POST", "/api/config/restore");
    EXPECT_EQ(status_of(restore), 409u) << restore;
    EXPECT_NE(body_of(restore).find(c.says), std::string::npos) << restore;
    EXPECT_EQ(status_of(http_request(port, "GET", "/api/status")), 200u);
    EXPECT_EQ(backups(), backups_before);
  }
  EXPECT_LT(proc_kb(s.process.pid(), "VmHWM:"), 400u * 1024u);
  // A backup that the start would refuse is not restored either.
  std::filesystem::remove(path);
  std::ofstream(path) << original;
  const std::string huge_backup = path + ".bak-20990101-000000";
  std::ofstream(huge_backup) << original << "# " << std::string(100u << 20, 'x') << "\n";
  const std::string restore =
      http_request(port, "POST", "/api/config/restore", "Content-Type: application/json\r\n",
                   R"({"backup": ")" + std::filesystem::path(huge_backup).filename().string() + "\"}");
  EXPECT_EQ(status_of(restore), 409u) << restore;
  EXPECT_NE(body_of(restore).find("larger than"), std::string::npos) << restore;
  std::filesystem::remove(huge_backup);
  std::ifstream check(path);
  std::stringstream now;
  now << check.rdbuf();
  EXPECT_EQ(now.str(), original);
  // AND it still stops on SIGTERM (today: it parks and never exits, the HTTP thread stuck in open())
  s.process.signal(SIGTERM);
  EXPECT_EQ(s.process.wait(40.0), 0) << s.process.log();
}

// otolith_soak: runs against a running `otolith serve` for a while, as a rig's day would: VehicleState
// at --rate Hz over DDS, --clients WebSocket clients reading the stream, and periodic HTTP requests
// (status, metrics, dashboard, HEAD). Prints, at the start and at the end, the server's RSS, open
// file descriptors and threads (/proc/PID/status, /proc/PID/fd) and its loop period p99, again
// once the clients have closed (leaks), plus what the clients saw. A measuring tool, not a test: it asserts nothing.
// Run it in a network namespace when others share the machine (see docs/results/benchmarks.md).
#include <dirent.h>
#include <unistd.h>

#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <nlohmann/json.hpp>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "server/dds/dds_bridge.hpp"
#include "server/realtime/clock.hpp"
#include "tests/bench/paced_vehicle.hpp"

using namespace otolith;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;
using nlohmann::json;

namespace {
struct Options {
  server::DdsEndpointSettings dds;
  int pid = 0;
  int port = 8080;
  double duration_s = 60.0, rate_hz = 1000.0, http_period_s = 0.2;
  int clients = 50;
};

struct Reply {
  unsigned status = 0;
  std::string body;
};

Reply request(int port, http::verb method, const std::string& target) {
  try {
    net::io_context ioc;
    beast::tcp_stream stream(ioc);
    stream.expires_after(std::chrono::seconds(5));
    stream.connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), static_cast<unsigned short>(port)));
    http::request<http::empty_body> req{method, target, 11};
    req.set(http::field::host, "127.0.0.1:" + std::to_string(port));
    http::write(stream, req);
    beast::flat_buffer buffer;
    http::response_parser<http::string_body> parser;
    parser.body_limit(16 * 1024 * 1024);
    if (method == http::verb::head) parser.skip(true);
    http::read(stream, buffer, parser);
    beast::error_code ec;
    stream.socket().shutdown(tcp::socket::shutdown_both, ec);
    return {parser.get().result_int(), parser.get().body()};
  } catch (const std::exception&) {
    return {};
  }
}

struct Process {
  double rss_kb = 0, hwm_kb = 0;
  int threads = 0, fds = 0;
};
Process process(int pid) {
  Process p;
  std::ifstream status("/proc/" + std::to_string(pid) + "/status");
  std::string key;
  while (status >> key) {
    if (key == "VmRSS:")
      status >> p.rss_kb;
    else if (key == "VmHWM:")
      status >> p.hwm_kb;
    else if (key == "Threads:")
      status >> p.threads;
    std::getline(status, key);
  }
  if (DIR* d = opendir(("/proc/" + std::to_string(pid) + "/fd").c_str())) {
    while (const dirent* e = readdir(d))
      if (e->d_name[0] != '.') ++p.fds;
    closedir(d);
  }
  return p;
}

/// The process with a socket listening on 127.0.0.1:port or *:port (via /proc/net/tcp); 0 if none.
int listening_pid(int port) {
  std::ifstream tcp_table("/proc/net/tcp");
  std::string line, inode;
  std::getline(tcp_table, line);
  char wanted[8];
  std::snprintf(wanted, sizeof wanted, ":%04X", port);
  while (std::getline(tcp_table, line)) {
    std::istringstream f(line);
    std::string sl, local, remote, state, queues, timer, retransmits, uid, timeout;
    f >> sl >> local >> remote >> state >> queues >> timer >> retransmits >> uid >> timeout >> inode;
    if (state == "0A" && local.size() > 5 && local.compare(local.size() - 5, 5, wanted) == 0) break;
    inode.clear();
  }
  if (inode.empty()) return 0;
  const std::string target = "socket:[" + inode + "]";
  DIR* proc = opendir("/proc");
  if (!proc) return 0;
  int found = 0;
  while (const dirent* p = readdir(proc)) {
    if (found || p->d_name[0] < '0' || p->d_name[0] > '9') continue;
    const std::string dir = std::string("/proc/") + p->d_name + "/fd";
    if (DIR* fds = opendir(dir.c_str())) {
      while (const dirent* e = readdir(fds)) {
        char link[64] = {};
        if (readlink((dir + "/" + e->d_name).c_str(), link, sizeof link - 1) > 0 && target == link) {
          found = std::atoi(p->d_name);
          break;
        }
      }
      closedir(fds);
    }
  }
  closedir(proc);
  return found;
}

/// Cumulative buckets of one /metrics histogram: le [s] → count.
std::map<double, double> buckets(const std::string& metrics, const std::string& name) {
  std::map<double, double> out;
  std::istringstream lines(metrics);
  std::string line;
  const std::string prefix = name + "_bucket{le=\"";
  while (std::getline(lines, line)) {
    if (line.rfind(prefix, 0) != 0) continue;
    const std::string le = line.substr(prefix.size(), line.find('"', prefix.size()) - prefix.size());
    out[le == "+Inf" ? INFINITY : std::stod(le)] = std::stod(line.substr(line.rfind(' ') + 1));
  }
  return out;
}
/// The bucket bound holding quantile q of the counts that arrived between `a` and `b`.
double window_quantile(const std::map<double, double>& a, const std::map<double, double>& b, double q) {
  if (b.empty()) return NAN;
  const double total = b.rbegin()->second - (a.empty() ? 0.0 : a.rbegin()->second);
  if (total <= 0) return NAN;
  for (const auto& [le, count] : b) {
    const auto it = a.find(le);
    if (count - (it == a.end() ? 0.0 : it->second) >= q * total) return le;
  }
  return INFINITY;
}

class WsClient : public std::enable_shared_from_this<WsClient> {
 public:
  WsClient(net::io_context& ioc, int port) : ws_(ioc), port_(port) {}
  void start() {
    beast::error_code ec;
    ws_.next_layer().connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), static_cast<unsigned short>(port_)), ec);
    if (!ec) ws_.handshake("127.0.0.1:" + std::to_string(port_), "/ws", ec);
    if (ec) {
      failed_ = true;
      return;
    }
    read();
  }
  void stop() {
    beast::error_code ec;
    ws_.next_layer().close(ec);
  }
  std::uint64_t frames() const { return frames_.load(); }
  bool failed() const { return failed_.load(); }

 private:
  void read() {
    ws_.async_read(buffer_, [self = shared_from_this()](beast::error_code ec, std::size_t) {
      if (ec) {
        self->failed_ = true;
        return;
      }
      self->frames_.fetch_add(1);
      self->buffer_.consume(self->buffer_.size());
      self->read();
    });
  }
  websocket::stream<tcp::socket> ws_;
  int port_;
  beast::flat_buffer buffer_;
  std::atomic<std::uint64_t> frames_{0};
  std::atomic<bool> failed_{false};
};

json snapshot(const Options& o, const char* label) {
  const Process p = process(o.pid);
  const Reply status = request(o.port, http::verb::get, "/api/status");
  const json s = json::parse(status.body, nullptr, false);
  json j = {
      {"at", label}, {"rss_kb", p.rss_kb}, {"rss_peak_kb", p.hwm_kb}, {"open_fds", p.fds}, {"threads", p.threads}};
  if (s.is_object() && s.contains("timing")) {
    j["mode"] = s["mode"];
    j["period_p50_us_since_start"] = s["timing"]["period_p50_us"];
    j["period_p99_us_since_start"] = s["timing"]["period_p99_us"];
    j["period_max_us"] = s["timing"].value("period_max_us", json());
    j["overruns"] = s["timing"]["overruns"];
  } else {
    j["status_http"] = status.status;
  }
  return j;
}
}  // namespace

int main(int argc, char** argv) {
  Options o;
  bool usage = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--no-input") {
      o.rate_hz = 0.0;
      continue;
    }
    if (i + 1 >= argc) {
      usage = true;
      break;
    }
    const std::string v = argv[++i];
    if (a == "--pid")
      o.pid = std::stoi(v);
    else if (a == "--minutes")
      o.duration_s = 60.0 * std::stod(v);
    else if (a == "--port")
      o.port = std::stoi(v);
    else if (a == "--domain")
      o.dds.domain = std::stoi(v);
    else if (a == "--profile-file")
      o.dds.profile_file = v;
    else if (a == "--profile")
      o.dds.profile = v;
    else if (a == "--duration")
      o.duration_s = std::stod(v);
    else if (a == "--rate")
      o.rate_hz = std::stod(v);
    else if (a == "--clients")
      o.clients = std::stoi(v);
    else if (a == "--http-period")
      o.http_period_s = std::stod(v);
    else {
      usage = true;
      break;
    }
  }
  if (!usage && o.pid <= 0) o.pid = listening_pid(o.port);
  if (usage || o.pid <= 0) {
    std::fprintf(
        stderr,
        "usage: otolith_soak [--pid SERVER_PID] [--port 8080] [--domain N] [--profile-file F --profile P]\n"
        "                    [--duration S | --minutes M] [--rate HZ | --no-input] [--clients M] [--http-period S]\n"
        "(without --pid: the process listening on --port, which must be in this network namespace)\n");
    return 2;
  }

  // The vehicle: 1 kHz gentle motion, well inside the limits (none with --no-input: someone else
  // drives the server, e.g. the latency probe).
  o.dds.participant_name = "otolith-soak";
  server::DdsParticipant participant(o.dds);
  if (o.rate_hz > 0) bench::advertise_vehicle_state(participant, "otolith/vehicle_state");
  std::atomic<bool> stop{false};
  std::thread vehicle([&] {
    if (o.rate_hz > 0)
      bench::publish_gentle_drive(participant, o.rate_hz, 1.0, [&](std::int64_t) { return stop.load(); });
  });
  // Let the server engage before the first snapshot.
  for (int i = 0; i < 100 && o.rate_hz > 0; ++i) {
    const json s = json::parse(request(o.port, http::verb::get, "/api/status").body, nullptr, false);
    if (s.is_object() && s.value("mode", "") == "ACTIVE") break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  const json start = snapshot(o, "start");
  const auto metrics_start = request(o.port, http::verb::get, "/metrics").body;

  // The WebSocket clients, on their own thread.
  net::io_context ioc;
  auto work = net::make_work_guard(ioc);
  std::vector<std::shared_ptr<WsClient>> clients;
  for (int i = 0; i < o.clients; ++i) {
    clients.push_back(std::make_shared<WsClient>(ioc, o.port));
    clients.back()->start();
  }
  std::thread io([&] { ioc.run(); });

  // Periodic HTTP.
  std::map<std::string, std::uint64_t> answers;
  std::uint64_t requests = 0;
  const auto t0 = std::chrono::steady_clock::now();
  auto next = t0;
  while (std::chrono::steady_clock::now() - t0 < std::chrono::duration<double>(o.duration_s)) {
    next +=
        std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(o.http_period_s));
    std::this_thread::sleep_until(next);
    const std::uint64_t n = requests++;
    Reply r;
    if (n % 10 == 0)
      r = request(o.port, http::verb::get, "/metrics");
    else if (n % 10 == 5)
      r = request(o.port, http::verb::get, "/");
    else if (n % 10 == 7)
      r = request(o.port, http::verb::head, "/app.js");
    else if (n % 10 == 9)
      r = request(o.port, http::verb::get, "/api/config");
    else
      r = request(o.port, http::verb::get, "/api/status");
    ++answers[std::to_string(r.status)];
  }
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  const json end = snapshot(o, "end");
  const auto metrics_end = request(o.port, http::verb::get, "/metrics").body;
  std::uint64_t frames = 0, min_frames = UINT64_MAX;
  int failed = 0;
  for (const auto& c : clients) {
    frames += c->frames();
    min_frames = std::min(min_frames, c->frames());
    failed += c->failed() ? 1 : 0;
  }
  work.reset();
  ioc.stop();
  io.join();
  for (const auto& c : clients) c->stop();  // the I/O thread is gone: close them here
  clients.clear();
  // The clients are gone: the server's descriptors and memory should be back near the start.
  std::this_thread::sleep_for(std::chrono::seconds(2));
  const json closed = snapshot(o, "after_clients_closed");
  stop = true;
  vehicle.join();

  const auto a = buckets(metrics_start, "otolith_loop_period_seconds");
  const auto b = buckets(metrics_end, "otolith_loop_period_seconds");
  json out;
  out["duration_s"] = elapsed;
  out["vehicle_rate_hz"] = o.rate_hz;
  out["websocket_clients"] = o.clients;
  out["websocket_frames_per_client_per_s"] = o.clients > 0 ? static_cast<double>(frames) / o.clients / elapsed : 0.0;
  out["websocket_min_frames_per_client_per_s"] = o.clients > 0 ? static_cast<double>(min_frames) / elapsed : 0.0;
  out["websocket_clients_dropped"] = failed;
  out["http_requests"] = requests;
  out["http_answers"] = answers;
  out["start"] = start;
  out["end"] = end;
  out["after_clients_closed"] = closed;
  const double p99 = window_quantile(a, b, 0.99);
  out["period_p99_us_during_soak_bucket_bound"] = std::isfinite(p99) ? json(p99 * 1e6) : json("above the top bucket");
  std::printf("%s\n", out.dump(2, ' ', false, json::error_handler_t::replace).c_str());
  return 0;
}

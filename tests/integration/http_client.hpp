// A small blocking HTTP client and a served `otolith serve` for the integration tests (real HTTP on
// loopback; every test has its own DDS domain and port).
#pragma once

#include <signal.h>

#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <nlohmann/json.hpp>

#include <string>

#include "dds_harness.hpp"

namespace otolith::testing {
namespace http_client_detail {
namespace beast = boost::beast;
namespace http = beast::http;
namespace net = boost::asio;
using tcp = net::ip::tcp;
using nlohmann::json;
}  // namespace http_client_detail
using namespace http_client_detail;

struct Reply {
  unsigned status = 0;
  std::string body;
  json js() const { return json::parse(body, nullptr, false); }
};

inline Reply request(int port, http::verb method, const std::string& target, const std::string& body = "",
                     const std::string& token = "") {
  net::io_context ioc;
  tcp::resolver resolver(ioc);
  beast::tcp_stream stream(ioc);
  stream.expires_after(std::chrono::seconds(10));
  stream.connect(resolver.resolve("127.0.0.1", std::to_string(port)));
  http::request<http::string_body> req{method, target, 11};
  req.set(http::field::host, "127.0.0.1:" + std::to_string(port));
  if (!token.empty()) req.set(http::field::authorization, "Bearer " + token);
  if (!body.empty()) {
    req.set(http::field::content_type, "application/json");
    req.body() = body;
    req.prepare_payload();
  }
  http::write(stream, req);
  beast::flat_buffer buffer;
  http::response<http::string_body> res;
  beast::error_code ec;
  http::read(stream, buffer, res, ec);
  beast::error_code ignored;
  stream.socket().shutdown(tcp::socket::shutdown_both, ignored);
  return {static_cast<unsigned>(res.result_int()), res.body()};
}
inline Reply get(int port, const std::string& target) {
  return request(port, http::verb::get, target);
}
inline Reply post(int port, const std::string& target, const std::string& body, const std::string& token = "") {
  return request(port, http::verb::post, target, body, token);
}

inline std::string active(int port) {
  return get(port, "/api/algorithms").js()["active"];
}
/// The running value of an algorithm's parameter, from GET /api/config (null when it has none).
inline nlohmann::json parameter_value(int port, const std::string& algorithm, const std::string& name) {
  const nlohmann::json config = get(port, "/api/config").js();
  for (const auto& p : config["parameters"][algorithm])
    if (p["name"] == name) return p["value"];
  return nlohmann::json();
}

struct Server {
  Server(int domain, int port, const std::string& extra = "")
      : config(test_config(domain, "http:\n  listen: 127.0.0.1:" + std::to_string(port) + "\n  sessions_dir: " +
                                       temp_path("sessions-" + std::to_string(domain)) + "\n" + extra)),
        process(OTOLITH_BINARY, serve_args(config), temp_path("http-serve-" + std::to_string(domain) + ".log")),
        port_(port) {
    wait_until(
        [&] {
          try {
            return get(port_, "/api/status").status == 200;
          } catch (...) {
            return false;
          }
        },
        20.0);
  }
  ~Server() {
    process.signal(SIGTERM);
    process.wait(40.0);
  }
  std::string config;
  ChildProcess process;
  int port_;
};

}  // namespace otolith::testing

#include "server/http/admission.hpp"

#include <boost/asio/ip/address.hpp>
#include <boost/beast/websocket/rfc6455.hpp>
#include <cctype>

namespace otolith::server::api {
namespace http = boost::beast::http;

namespace {
std::string lower(const std::string& s) {
  std::string out = s;
  for (auto& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

// "host[:port]" or "[v6]:port" split; port "" when absent. False when it is not of that shape.
bool split_host(const std::string& hostport, std::string& host, std::string& port) {
  if (!hostport.empty() && hostport.front() == '[') {
    const auto close = hostport.find(']');
    if (close == std::string::npos) return false;
    host = hostport.substr(1, close - 1);
    const std::string rest = hostport.substr(close + 1);
    if (!rest.empty() && rest.front() != ':') return false;
    port = rest.empty() ? "" : rest.substr(1);
  } else {
    const auto colon = hostport.find(':');
    if (colon != std::string::npos && hostport.find(':', colon + 1) != std::string::npos) return false;
    host = hostport.substr(0, colon);
    port = colon == std::string::npos ? "" : hostport.substr(colon + 1);
  }
  return !host.empty();
}

bool ip_literal(const std::string& host) {
  boost::system::error_code ec;
  boost::asio::ip::make_address(host, ec);
  return !ec;
}

bool host_allowed(const HttpSettings& settings, const std::string& listen, const std::string& host_header) {
  const std::string value = lower(host_header);
  std::string host, port, listen_host, listen_port;
  if (!split_host(value, host, port) || !split_host(lower(listen), listen_host, listen_port)) return false;
  for (const auto& allowed : settings.allowed_hosts) {
    std::string h, p;
    if (!split_host(allowed, h, p)) continue;
    if (h == host && (p.empty() ? (port.empty() || port == listen_port) : p == port)) return true;
  }
  if (port.empty() ? listen_port != "80" : port != listen_port) return false;
  if (host == listen_host) return true;
  const bool loopback_name = host == "localhost" || host == "127.0.0.1" || host == "::1";
  if (loopback_listen(listen) && loopback_name) return true;
  const bool wildcard = listen_host == "0.0.0.0" || listen_host == "::";
  return wildcard && ip_literal(host);  // a browser sends an IP literal only when it was asked for it
}

}  // namespace

bool bearer_matches(const std::string& authorization, const std::string& token) {
  const auto space = authorization.find(' ');
  if (space == std::string::npos || lower(authorization.substr(0, space)) != "bearer" || token.empty()) return false;
  const auto start = authorization.find_first_not_of(' ', space);
  const std::string given = start == std::string::npos ? "" : authorization.substr(start);
  // Constant time in the token's content: every byte of the expected token is compared.
  unsigned char diff = given.size() == token.size() ? 0 : 1;
  for (std::size_t i = 0; i < token.size(); ++i) {
    const auto a = static_cast<unsigned char>(given.empty() ? 0 : given[i % given.size()]);
    diff = static_cast<unsigned char>(diff | (a ^ static_cast<unsigned char>(token[i])));
  }
  return diff == 0;
}

std::optional<Response> admission(const HttpSettings& settings, const std::string& listen, const Request& req) {
  const auto host = req.find(http::field::host);
  const std::string host_value = host == req.end() ? "" : std::string(host->value());
  if (!host_allowed(settings, listen, host_value))
    return error_response(421, "the Host '" + host_value + "' is not this server's address (see http.allowed_hosts)",
                          req.version(), false, "Host");
  const auto method = req.method();
  const bool safe = method == http::verb::get || method == http::verb::head || method == http::verb::options;
  const bool upgrade = boost::beast::websocket::is_upgrade(req);
  const auto origin = req.find(http::field::origin);
  if ((safe && !upgrade) || origin == req.end()) return std::nullopt;  // no Origin: not a browser's cross-site request
  const std::string value = lower(std::string(origin->value()));
  if (value == "http://" + lower(host_value)) return std::nullopt;
  for (const auto& allowed : settings.allowed_origins)
    if (value == allowed) return std::nullopt;
  return error_response(403,
                        "cross-origin request refused: Origin '" + std::string(origin->value()) +
                            "' is not this dashboard's (see http.allowed_origins)",
                        req.version(), false, "Origin");
}

}  // namespace otolith::server::api

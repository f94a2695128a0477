#include "server/http/response.hpp"

namespace otolith::server::api {
namespace http = boost::beast::http;
using nlohmann::json;

// A string that is not UTF-8 (a path, a field name) has its bad bytes replaced by U+FFFD instead of
// dump() throwing type_error 316 out of a route.
std::string json_text(const json& value) {
  return value.dump(-1, ' ', false, json::error_handler_t::replace);
}

Response text_response(unsigned status, std::string body, const char* type, const Request& req) {
  Response res{static_cast<http::status>(status), req.version()};
  res.set(http::field::server, "otolith");
  res.set(http::field::content_type, type);
  res.set(http::field::cache_control, "no-store");
  res.keep_alive(req.keep_alive());
  res.body() = std::move(body);
  res.prepare_payload();
  return res;
}

Response json_response(unsigned status, const json& body, const Request& req) {
  return text_response(status, json_text(body), "application/json", req);
}

Response error_response(unsigned status, const std::string& message, unsigned version, bool keep_alive,
                        const std::string& field) {
  Response res{static_cast<http::status>(status), version};
  res.set(http::field::server, "otolith");
  res.set(http::field::content_type, "application/json");
  res.keep_alive(keep_alive);
  json body = {{"error", message}};
  if (!field.empty()) body["field"] = field;
  res.body() = json_text(body);
  res.prepare_payload();
  return res;
}

}  // namespace otolith::server::api

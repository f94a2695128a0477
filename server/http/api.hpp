// The HTTP API's routes (interfaces.md §5): plain functions from a request to a response, run on
// the HTTP thread. State changes go through CueingServer's thread-safe requests only.
#pragma once

#include <boost/beast/http.hpp>
#include <nlohmann/json.hpp>

namespace otolith::server {
class CueingServer;
}

namespace otolith::server::api {

using Request = boost::beast::http::request<boost::beast::http::string_body>;
using Response = boost::beast::http::response<boost::beast::http::string_body>;

Response handle(CueingServer& server, const Request& request);
Response error_response(unsigned status, const std::string& message, unsigned version, bool keep_alive,
                        const std::string& field = "");
/// The stream frame and GET /api/status.
nlohmann::json status_json(CueingServer& server);
nlohmann::json config_json(CueingServer& server);
/// Validates a PUT /api/config body and applies it; "" or the error (and `field`).
std::string apply_config(CueingServer& server, const nlohmann::json& body, std::string& field);
std::string metrics_text(CueingServer& server);

}  // namespace otolith::server::api

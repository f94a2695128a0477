// HTTP responses as every route and the server build them: JSON everywhere (docs/reference/http-api.md),
// serialised so that bytes that are not UTF-8 (user input echoed back) become U+FFFD instead of
// throwing.
#pragma once

#include <boost/beast/http.hpp>
#include <nlohmann/json.hpp>
#include <string>

namespace otolith::server::api {

using Request = boost::beast::http::request<boost::beast::http::string_body>;
using Response = boost::beast::http::response<boost::beast::http::string_body>;

/// JSON text that never throws: invalid UTF-8 (user bytes) becomes U+FFFD. Every response body and
/// stream frame is serialised with it.
std::string json_text(const nlohmann::json& value);
/// A body of `type` (no-store), for `req`'s version and keep-alive.
Response text_response(unsigned status, std::string body, const char* type, const Request& req);
Response json_response(unsigned status, const nlohmann::json& body, const Request& req);
/// {"error": message[, "field": field]}.
Response error_response(unsigned status, const std::string& message, unsigned version, bool keep_alive,
                        const std::string& field = "");

}  // namespace otolith::server::api

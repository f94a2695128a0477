// The web-security rules every request passes before it is routed (docs/reference/http-api.md):
// the Host must be the listen address (for a loopback listen also localhost / 127.0.0.1 / [::1]
// with its port; for a wildcard listen any IP literal with its port) or one of
// http.allowed_hosts, else 421 (DNS rebinding); a state-changing request (any method but
// GET/HEAD/OPTIONS) or a WebSocket upgrade carrying an Origin must come from http://<that Host>
// or one of http.allowed_origins, else 403.
#pragma once

#include <optional>
#include <string>

#include "server/config/server_config.hpp"
#include "server/http/response.hpp"

namespace otolith::server::api {

/// nullopt = admitted; else the 421 or 403 to send.
std::optional<Response> admission(const HttpSettings& settings, const std::string& listen, const Request& request);
/// "Bearer <token>" with a case-insensitive scheme, compared in constant time for the token.
bool bearer_matches(const std::string& authorization, const std::string& token);

}  // namespace otolith::server::api

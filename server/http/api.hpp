// The HTTP API (docs/reference/http-api.md) as a route table: each route is a method, a path
// pattern, who may call it, the largest body it takes and a handler — plain functions from a
// request to a response, run on the HTTP thread. State changes go through CueingServer's
// thread-safe requests and the one typed configuration change (serve/config_change.hpp) only.
// Admission (admission.hpp), the JSON views (views.hpp) and /metrics (metrics.hpp) live apart.
#pragma once

#include <boost/beast/http.hpp>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "server/http/admission.hpp"
#include "server/http/metrics.hpp"
#include "server/http/response.hpp"
#include "server/http/views.hpp"

namespace otolith::server::api {

/// Who may call a route: anyone the admission rules let in, or (kChange) only with the bearer
/// token when http.token is set.
enum class Access { kRead, kChange };

/// A file a route answers with (a session's CSV or MCAP): the HTTP server opens it (a regular file,
/// never through a symbolic link) and streams it in chunks from a thread of its own, the next chunk
/// read only when the last one is written (http_server.hpp).
struct FileDownload {
  std::string path;
  std::string content_type;
  std::string filename;  ///< for Content-Disposition: attachment
};

/// What a route answers: a response now; or a file to stream (`file`; `response` is then only its
/// status line and headers); or work that may block on a file (`later`, run on the HTTP server's
/// file thread, never on the thread that serves the API; its response is sent when it is done).
struct Reply {
  Reply(Response r) : response(std::move(r)) {}  // NOLINT: every plain response is a reply
  Response response;
  std::optional<FileDownload> file;
  std::function<Response()> later;
};

/// What a route's pattern captured: the `{id}` segment, if it has one.
struct RouteMatch {
  std::string id;
};

struct Route {
  boost::beast::http::verb method;  ///< GET routes answer HEAD too
  std::string_view pattern;         ///< literal segments and at most one {id}, e.g. /api/sessions/{id}/notes
  Access access;
  std::size_t body_limit;  ///< bytes; a larger body is answered 413 (the parser's own cap is 64 KiB)
  Reply (*handler)(CueingServer& server, const Request& request, const RouteMatch& match);
};

/// Every route of /api/, in the order they are matched.
const std::vector<Route>& routes();

/// Routes `request`: the embedded dashboard files, /metrics, then the table (404 for a path no
/// route has, 405 for a method it does not take, 401 for a change without the token, 413 for a
/// body beyond the route's limit). Never throws for any request (a handler's exception is the
/// caller's to answer 500).
Reply handle(CueingServer& server, const Request& request);

/// What a PUT /api/config body did: status 200 (`changed` lists the algorithms whose parameters
/// changed; empty when the request changed nothing), 400 (`error`, `field`; nothing changed),
/// 429 (a switch is in progress; nothing changed) or 503 (the loop did not answer).
struct ConfigChange {
  unsigned status = 200;
  std::string error, field;
  std::vector<std::string> changed;
};
/// A PUT /api/config body read into the typed change (every value by its parameter's type) and
/// applied as a whole or not at all (apply_parameter_change).
ConfigChange apply_config(CueingServer& server, const nlohmann::json& body, bool switch_active = true,
                          bool record_undo = true);
/// 429 with Retry-After: a switch is in progress or just happened.
Response busy_response(CueingServer& server, const Request& request);

}  // namespace otolith::server::api

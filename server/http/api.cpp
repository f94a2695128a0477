#include "server/http/api.hpp"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <map>
#include <optional>

#include "controllers/registry/algorithm_registry.hpp"
#include "server/config/config_file.hpp"
#include "server/http/assets.hpp"
#include "server/serve/config_change.hpp"
#include "server/serve/cueing_server.hpp"

namespace otolith::server::api {
namespace http = boost::beast::http;
using nlohmann::json;

namespace {

constexpr std::size_t kNoBody = 0;
constexpr std::size_t kSmallBody = 4 * 1024;  // a name, a note, a backup's name
constexpr std::size_t kConfigBody = 64 * 1024;

// Whether `accept` (an Accept-Encoding value) takes `coding` ("br", "gzip"): named, or "*", with a
// q-value above 0.
bool accepts(std::string_view accept, std::string_view coding) {
  bool star = false, named = false, named_zero = false;
  while (!accept.empty()) {
    const auto comma = accept.find(',');
    std::string_view item = accept.substr(0, comma);
    accept.remove_prefix(comma == std::string_view::npos ? accept.size() : comma + 1);
    const auto semi = item.find(';');
    std::string_view name = item.substr(0, semi);
    while (!name.empty() && (name.front() == ' ' || name.front() == '\t')) name.remove_prefix(1);
    while (!name.empty() && (name.back() == ' ' || name.back() == '\t')) name.remove_suffix(1);
    bool zero = false;
    if (semi != std::string_view::npos) {
      std::string_view q = item.substr(semi + 1);
      const auto at = q.find("q=");
      if (at != std::string_view::npos) {
        q.remove_prefix(at + 2);
        zero = !q.empty() && q.front() == '0' && q.find_first_of("123456789") == std::string_view::npos;
      }
    }
    if (name.size() == coding.size() && std::equal(name.begin(), name.end(), coding.begin(), coding.end(),
                                                   [](char a, char b) { return std::tolower(a) == b; })) {
      named = !zero;
      named_zero = zero;
    } else if (name == "*") {
      star = !zero;
    }
  }
  return named || (star && !named_zero);
}

// One embedded dashboard file: brotli or gzip as the client accepts (else identity), with its
// ETag per encoding; 304 when If-None-Match names it. Revalidated on every load (no-cache): the
// names do not change between releases, the ETags do.
Response asset_response(const assets::DashboardAsset& asset, const Request& req) {
  const auto ae = req.find(http::field::accept_encoding);
  const std::string_view accept =
      ae == req.end() ? std::string_view() : std::string_view(ae->value().data(), ae->value().size());
  const char* coding = accepts(accept, "br") ? "br" : accepts(accept, "gzip") ? "gzip" : nullptr;
  const assets::Bytes& bytes = coding == nullptr ? asset.identity : coding[0] == 'b' ? asset.brotli : asset.gzip;
  const std::string etag = std::string("\"") + asset.etag + (coding ? std::string("-") + coding : "") + "\"";
  Response res{http::status::ok, req.version()};
  const auto inm = req.find(http::field::if_none_match);
  if (inm != req.end() &&
      std::string_view(inm->value().data(), inm->value().size()).find(etag) != std::string_view::npos)
    res.result(http::status::not_modified);
  res.set(http::field::server, "otolith");
  res.set(http::field::content_type, asset.type);
  res.set(http::field::cache_control, "no-cache");
  res.set(http::field::etag, etag);
  res.set(http::field::vary, "Accept-Encoding");
  if (coding != nullptr) res.set(http::field::content_encoding, coding);
  res.keep_alive(req.keep_alive());
  if (res.result() == http::status::ok) res.body().assign(bytes.data, bytes.size);
  res.prepare_payload();
  return res;
}

const assets::DashboardAsset* find_asset(std::string_view path) {
  if (path == "/index.html") path = "/";
  for (std::size_t i = 0; i < assets::kDashboardAssetCount; ++i)
    if (assets::kDashboardAssets[i].path == path) return &assets::kDashboardAssets[i];
  return nullptr;
}

bool authorized(CueingServer& server, const Request& req) {
  const std::string& token = server.config().http.token;
  if (token.empty()) return true;
  const auto it = req.find(http::field::authorization);
  return it != req.end() && bearer_matches(std::string(it->value()), token);
}

std::string utc_now() {
  const auto now = std::chrono::system_clock::now();
  const std::time_t secs = std::chrono::system_clock::to_time_t(now);
  std::tm tm{};
  gmtime_r(&secs, &tm);
  char buffer[40];
  std::strftime(buffer, sizeof buffer, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buffer;
}

// A code point that changes how text around it is displayed without being seen itself: C0 and C1
// controls, DEL, line and paragraph separators, bidirectional overrides, embeddings, isolates and
// marks (a note "\u202Eevil" shows as "live"), invisible zero-width characters, the BOM, tags.
// (ZWJ and ZWNJ are kept: scripts and emoji sequences need them.)
bool display_control(char32_t c) {
  return c < 0x20 || (c >= 0x7f && c <= 0x9f) || c == 0x061c || c == 0x180e || c == 0x200b || c == 0x200e ||
         c == 0x200f || (c >= 0x2028 && c <= 0x202e) || (c >= 0x2060 && c <= 0x2064) || (c >= 0x2066 && c <= 0x206f) ||
         c == 0xfeff || (c >= 0xfff9 && c <= 0xfffb) || (c >= 0xe0000 && c <= 0xe007f);
}

// The first display control in UTF-8 `text` (json::parse has already refused invalid UTF-8), or
// nullopt; an undecodable byte counts as one.
std::optional<char32_t> first_display_control(const std::string& text) {
  for (std::size_t i = 0; i < text.size();) {
    const auto b = static_cast<unsigned char>(text[i]);
    const int n = b < 0x80 ? 1 : (b >> 5) == 0x6 ? 2 : (b >> 4) == 0xe ? 3 : (b >> 3) == 0x1e ? 4 : 0;
    if (n == 0 || i + static_cast<std::size_t>(n) > text.size()) return char32_t{b};
    char32_t c = n == 1 ? b : n == 2 ? (b & 0x1f) : n == 3 ? (b & 0x0f) : (b & 0x07);
    for (int k = 1; k < n; ++k)
      c = (c << 6) | (static_cast<unsigned char>(text[i + static_cast<std::size_t>(k)]) & 0x3f);
    if (display_control(c)) return c;
    i += static_cast<std::size_t>(n);
  }
  return std::nullopt;
}

// A note's text from a request body: a non-empty single line of at most kMaxNoteBytes bytes of
// printable text (no display control). "" and `note` filled, or the reason.
std::string note_from_body(const json& body, SessionNote& note) {
  if (!body.is_object() || !body.contains("text") || !body["text"].is_string())
    return "expected {\"text\": \"…\"} (and, for a recorded session, optionally \"t_s\": seconds)";
  std::string text = body["text"].get<std::string>();
  const auto first = text.find_first_not_of(" \t");
  const auto last = text.find_last_not_of(" \t");
  text = first == std::string::npos ? "" : text.substr(first, last - first + 1);
  if (text.empty()) return "the note is empty";
  if (text.size() > kMaxNoteBytes)
    return "the note is " + std::to_string(text.size()) + " bytes: at most " + std::to_string(kMaxNoteBytes);
  if (const auto c = first_display_control(text)) {
    char code[16];
    std::snprintf(code, sizeof code, "U+%04X", static_cast<unsigned>(*c));
    return std::string("the note must be one line of printable text: it contains ") + code +
           ", a control or formatting character that changes how text is displayed";
  }
  note.text = std::move(text);
  note.utc = utc_now();
  return "";
}

json note_json(const SessionNote& n) {
  return session_notes_json({n}).at(0);
}

Response note_outcome(const SessionRecorder::NoteResult& r, const SessionNote& note, bool live, const Request& req) {
  using Outcome = SessionRecorder::NoteResult::Outcome;
  switch (r.outcome) {
    case Outcome::kAdded:
      return json_response(200, {{"session", r.session}, {"note", note_json(note)}}, req);
    case Outcome::kNoSession:
      return error_response(live ? 409 : 404, r.error, req.version(), req.keep_alive());
    case Outcome::kFull:
      return error_response(409, r.error, req.version(), req.keep_alive(), "text");
    case Outcome::kWriteFailed:
      break;
  }
  return error_response(500, r.error, req.version(), req.keep_alive());
}

// A note's durable write (its session's sidecar, fsynced: a marker posted just before kill -9 is
// kept) runs later, on the HTTP server's file thread, and the answer follows it: a slow disk delays
// that answer only, never the API (issue 26).
Reply note_later(CueingServer& server, std::string id, SessionNote note, bool live, const Request& req) {
  Reply reply(error_response(500, "not run", req.version(), req.keep_alive()));
  reply.later = [&server, id = std::move(id), note = std::move(note), live, req]() -> Response {
    return note_outcome(server.add_session_note(id, note), note, live, req);
  };
  return reply;
}

// A request body as JSON (discarded, not thrown, when it is not JSON).
json body_json(const Request& req) {
  return json::parse(req.body(), nullptr, false);
}

// ---- the routes' handlers, in the table's order

Reply get_status(CueingServer& server, const Request& req, const RouteMatch&) {
  return json_response(200, status_json(server), req);
}

Reply get_algorithms(CueingServer& server, const Request& req, const RouteMatch&) {
  json list = json::array();
  for (const auto& n : server.algorithm_names())
    list.push_back({{"name", n}, {"description", std::string(cueing::algorithm_description(n))}});
  return json_response(200, {{"active", std::string(server.telemetry().algorithm.data())}, {"algorithms", list}}, req);
}

Reply post_algorithm(CueingServer& server, const Request& req, const RouteMatch&) {
  const json body = body_json(req);
  if (body.is_discarded() || !body.is_object() || !body.contains("name") || !body["name"].is_string())
    return error_response(400, "expected {\"name\": \"ALGORITHM\"}", req.version(), req.keep_alive(), "name");
  const std::string name = body["name"];
  const auto& names = server.algorithm_names();
  if (std::find(names.begin(), names.end(), name) == names.end())
    return error_response(400, "unknown algorithm '" + name + "'", req.version(), req.keep_alive(), "name");
  // Asking for the active algorithm changes nothing: no new instance, no blend.
  if (name == std::string(server.telemetry().algorithm.data()))
    return json_response(200, {{"active", name}, {"changed", false}}, req);
  std::unique_ptr<cueing::MotionCueingAlgorithm> algorithm;
  try {
    algorithm = make_configured_algorithm(server.config(), name);
  } catch (const std::exception& e) {
    return error_response(500, std::string("cannot configure '") + name + "': " + e.what(), req.version(),
                          req.keep_alive());
  }
  switch (server.switch_algorithm(std::move(algorithm))) {
    case CueingServer::SwitchOutcome::kSwitched:
      break;
    case CueingServer::SwitchOutcome::kBusy:
      return busy_response(server, req);
    case CueingServer::SwitchOutcome::kTimeout:
      return error_response(503, "the control loop did not confirm the switch in time", req.version(),
                            req.keep_alive());
  }
  return json_response(200, {{"active", name}, {"changed", true}}, req);
}

Reply get_config(CueingServer& server, const Request& req, const RouteMatch&) {
  return json_response(200, config_json(server), req);
}

Reply put_config(CueingServer& server, const Request& req, const RouteMatch&) {
  const json body = body_json(req);
  if (body.is_discarded()) return error_response(400, "the body is not valid JSON", req.version(), req.keep_alive());
  const ConfigChange change = apply_config(server, body);
  if (change.status == 429) return busy_response(server, req);
  if (change.status != 200)
    return error_response(change.status, change.error, req.version(), req.keep_alive(), change.field);
  return json_response(200, config_json(server), req);
}

// Saving to the configuration file, its backups, undo and presets (docs/guide/configuration.md).
// Save and restore read and write files (fsync, a file on a slow disk, whatever an attacker put in
// the file's place): they run later, on the HTTP server's file thread, on a copy of what they need.
Reply post_config_save(CueingServer& server, const Request& req, const RouteMatch&) {
  Reply reply(error_response(500, "not run", req.version(), req.keep_alive()));
  reply.later = [config = std::make_shared<const ServerConfig>(server.config()), req]() -> Response {
    try {
      const ConfigSaveResult saved = save_parameters_to_file(config->source_file, *config);
      json out = backups_json(saved.file);
      out["changed"] = saved.changed;
      out["backup"] = saved.backup;
      return json_response(200, out, req);
    } catch (const ConfigError& e) {
      return error_response(400, std::string("not saved: ") + e.what(), req.version(), req.keep_alive(), e.field());
    } catch (const ConfigFileError& e) {
      return error_response(409, e.what(), req.version(), req.keep_alive());
    }
  };
  return reply;
}

Reply get_config_backups(CueingServer& server, const Request& req, const RouteMatch&) {
  return json_response(200, backups_json(server.config().source_file), req);
}

Reply post_config_restore(CueingServer& server, const Request& req, const RouteMatch&) {
  const json body = req.body().empty() ? json::object() : body_json(req);
  if (!body.is_object() || (body.contains("backup") && !body["backup"].is_string()))
    return error_response(400, "expected {} or {\"backup\": \"NAME\"}", req.version(), req.keep_alive(), "backup");
  const std::string name = body.value("backup", std::string());
  Reply reply(error_response(500, "not run", req.version(), req.keep_alive()));
  reply.later = [file = server.config().source_file, name, req]() -> Response {
    try {
      const auto backups = config_backups(file);
      const std::string restored = name.empty() && !backups.empty() ? backups.front().name : name;
      const std::string kept = restore_config_backup(file, restored);
      json out = backups_json(file);
      out["restored"] = restored;
      out["backup"] = kept;
      return json_response(200, out, req);
    } catch (const ConfigError& e) {
      return error_response(400, std::string("not restored: the backup does not load: ") + e.what(), req.version(),
                            req.keep_alive(), e.field());
    } catch (const ConfigFileError& e) {
      return error_response(409, e.what(), req.version(), req.keep_alive());
    }
  };
  return reply;
}

Reply post_config_undo(CueingServer& server, const Request& req, const RouteMatch&) {
  auto& undo = server.config_undo();
  if (undo.empty()) return error_response(409, "there is no run-time change to undo", req.version(), req.keep_alive());
  const ParameterChangeResult change = apply_parameter_change(server, parameter_change_to(undo.back()), true, false);
  using Outcome = ParameterChangeResult::Outcome;
  if (change.outcome == Outcome::kBusy) return busy_response(server, req);
  if (change.outcome != Outcome::kApplied)
    return error_response(change.outcome == Outcome::kTimeout ? 503 : 400, change.error, req.version(),
                          req.keep_alive(), change.field);
  undo.pop_back();
  json out = config_json(server);
  out["undone"] = change.changed;
  out["undo_depth"] = undo.size();
  return json_response(200, out, req);
}

Reply get_config_presets(CueingServer& server, const Request& req, const RouteMatch&) {
  return json_response(200, presets_json(server), req);
}

// Operator markers on the session recording now (docs/guide/dashboard.md "Markers and notes").
Reply get_markers(CueingServer& server, const Request& req, const RouteMatch&) {
  json out = {{"revision", server.notes_revision()},
              {"session", nullptr},
              {"markers", json::array()},
              {"events", json::array()}};
  const auto sessions = server.sessions();
  if (!sessions.empty() && sessions.back().open) {
    out["session"] = sessions.back().id;
    out["markers"] = session_notes_json(sessions.back().notes);
    out["events"] = session_notes_json(sessions.back().events);  // mode changes and switches, with their reasons
  }
  return json_response(200, out, req);
}

Reply post_marker(CueingServer& server, const Request& req, const RouteMatch&) {
  const json body = body_json(req);
  SessionNote note;
  if (const std::string why = note_from_body(body, note); !why.empty())
    return error_response(400, why, req.version(), req.keep_alive(), "text");
  note.t_s = server.telemetry().t_s;
  return note_later(server, "", std::move(note), true, req);
}

Reply post_engage(CueingServer& server, const Request& req, const RouteMatch&) {
  server.request_engage();
  return json_response(200, {{"requested", "engage"}}, req);
}

Reply post_park(CueingServer& server, const Request& req, const RouteMatch&) {
  server.request_park();
  return json_response(200, {{"requested", "park"}}, req);
}

// The operator's choice of input publisher (docs/guide/dashboard.md "Input"): {"publisher": "HEX16"},
// one of the ids the status shows (input.last_foreign_publisher).
Reply post_input_follow(CueingServer& server, const Request& req, const RouteMatch&) {
  const json body = body_json(req);
  const std::string usage =
      "expected {\"publisher\": \"ID\"}, the 16 hex digits the status shows as input.last_foreign_publisher";
  if (body.is_discarded() || !body.is_object() || !body.contains("publisher") || !body["publisher"].is_string())
    return error_response(400, usage, req.version(), req.keep_alive(), "publisher");
  const std::string id = body["publisher"];
  if (id.size() != 16 || id.find_first_not_of("0123456789abcdefABCDEF") != std::string::npos)
    return error_response(400, usage, req.version(), req.keep_alive(), "publisher");
  const std::uint64_t publication = std::stoull(id, nullptr, 16);
  std::string why;
  if (publication == 0 || !server.choose_publisher(publication, why))
    return error_response(409, publication == 0 ? usage : why, req.version(), req.keep_alive(), "publisher");
  return json_response(
      202, {{"requested", id}, {"note", "followed at its next sample within 2 s: see input.publisher"}}, req);
}

Reply get_sessions(CueingServer& server, const Request& req, const RouteMatch&) {
  json list = json::array();
  for (const auto& s : server.sessions()) list.push_back(session_json(s));
  return json_response(200, list, req);
}

Reply post_session_note(CueingServer& server, const Request& req, const RouteMatch& match) {
  const json body = body_json(req);
  SessionNote note;
  if (const std::string why = note_from_body(body, note); !why.empty())
    return error_response(400, why, req.version(), req.keep_alive(), "text");
  if (body.contains("t_s") && !body["t_s"].is_null()) {
    if (!body["t_s"].is_number() || !std::isfinite(body["t_s"].get<double>()))
      return error_response(400, "t_s must be a number of seconds (the session's time axis) or null", req.version(),
                            req.keep_alive(), "t_s");
    note.t_s = body["t_s"].get<double>();
    // On the session's time axis: between its first row and its last (the CSV's t has 1 ms).
    double from = 0.0, to = 1e9;
    for (const auto& s : server.sessions())
      if (s.id == match.id && std::isfinite(s.t_start_s)) from = s.t_start_s, to = s.t_start_s + s.duration_s;
    if (!(note.t_s >= from - 1e-3 && note.t_s <= to + 1e-3)) {
      char range[96];
      std::snprintf(range, sizeof range, "%.3f to %.3f", from, to);
      return error_response(400, std::string("t_s must lie within the session, ") + range + " s on its time axis",
                            req.version(), req.keep_alive(), "t_s");
    }
  }
  return note_later(server, match.id, std::move(note), false, req);
}

// A session's file as an attachment (the CSV, or the MCAP once the session is closed).
enum class SessionFile { kCsv, kMcap };
Reply session_file(CueingServer& server, const Request& req, const std::string& id, SessionFile file) {
  for (const auto& s : server.sessions()) {
    if (s.id != id) continue;
    if (file == SessionFile::kMcap) {
      // An open session's MCAP has no summary yet: it is complete (and readable) once closed.
      if (s.open)
        return error_response(409, "the session is still recording: its MCAP is complete when it closes", req.version(),
                              req.keep_alive());
      if (s.mcap_path.empty())
        return error_response(404, "the session has no MCAP file", req.version(), req.keep_alive());
    }
    // Streamed by the HTTP server (opened there: a file gone by then is a 404 too).
    Reply reply(text_response(200, "", file == SessionFile::kCsv ? "text/csv" : "application/octet-stream", req));
    reply.file = FileDownload{file == SessionFile::kCsv ? s.csv_path : s.mcap_path,
                              file == SessionFile::kCsv ? "text/csv" : "application/octet-stream",
                              s.id + (file == SessionFile::kCsv ? ".csv" : ".mcap")};
    reply.response.set(http::field::content_disposition, "attachment; filename=\"" + reply.file->filename + "\"");
    return reply;
  }
  return error_response(404, "no session '" + id + "'", req.version(), req.keep_alive());
}

Reply get_session(CueingServer& server, const Request& req, const RouteMatch& match) {
  for (const auto& s : server.sessions()) {
    if (s.id != match.id) continue;
    json one = session_json(s);
    one["notes"] = session_notes_json(s.notes);
    one["events"] = session_notes_json(s.events);
    // Its algorithm segments with their metrics, and its false cues per channel (once closed).
    if (!s.open) one.update(session_timeline_json(s.segments, s.false_cues, s.false_cues_truncated));
    return json_response(200, one, req);
  }
  return error_response(404, "no session '" + match.id + "'", req.version(), req.keep_alive());
}

Reply get_session_csv(CueingServer& server, const Request& req, const RouteMatch& match) {
  return session_file(server, req, match.id, SessionFile::kCsv);
}

Reply get_session_mcap(CueingServer& server, const Request& req, const RouteMatch& match) {
  return session_file(server, req, match.id, SessionFile::kMcap);
}

// `path` against `pattern` (segments separated by '/', one {id} matching any non-empty segment
// without a '/'); fills `match`.
bool matches(std::string_view pattern, std::string_view path, RouteMatch& match) {
  while (!pattern.empty() || !path.empty()) {
    if (pattern.empty() || path.empty() || pattern.front() != '/' || path.front() != '/') return false;
    pattern.remove_prefix(1);
    path.remove_prefix(1);
    const std::string_view p = pattern.substr(0, pattern.find('/'));
    const std::string_view s = path.substr(0, path.find('/'));
    if (p == "{id}") {
      if (s.empty()) return false;
      match.id = std::string(s);
    } else if (p != s) {
      return false;
    }
    pattern.remove_prefix(p.size());
    path.remove_prefix(s.size());
  }
  return true;
}

}  // namespace

const std::vector<Route>& routes() {
  using V = http::verb;
  static const std::vector<Route> kRoutes = {
      {V::get, "/api/status", Access::kRead, kNoBody, get_status},
      {V::get, "/api/algorithms", Access::kRead, kNoBody, get_algorithms},
      {V::post, "/api/algorithm", Access::kChange, kSmallBody, post_algorithm},
      {V::get, "/api/config", Access::kRead, kNoBody, get_config},
      {V::put, "/api/config", Access::kChange, kConfigBody, put_config},
      {V::post, "/api/config/save", Access::kChange, kSmallBody, post_config_save},
      {V::get, "/api/config/backups", Access::kRead, kNoBody, get_config_backups},
      {V::post, "/api/config/restore", Access::kChange, kSmallBody, post_config_restore},
      {V::post, "/api/config/undo", Access::kChange, kSmallBody, post_config_undo},
      {V::get, "/api/config/presets", Access::kRead, kNoBody, get_config_presets},
      {V::get, "/api/markers", Access::kRead, kNoBody, get_markers},
      {V::post, "/api/markers", Access::kChange, kSmallBody, post_marker},
      {V::post, "/api/engage", Access::kChange, kSmallBody, post_engage},
      {V::post, "/api/park", Access::kChange, kSmallBody, post_park},
      {V::post, "/api/input/follow", Access::kChange, kSmallBody, post_input_follow},
      {V::get, "/api/sessions", Access::kRead, kNoBody, get_sessions},
      {V::get, "/api/sessions/{id}", Access::kRead, kNoBody, get_session},
      {V::get, "/api/sessions/{id}/samples.csv", Access::kRead, kNoBody, get_session_csv},
      {V::get, "/api/sessions/{id}/session.mcap", Access::kRead, kNoBody, get_session_mcap},
      {V::post, "/api/sessions/{id}/notes", Access::kChange, kSmallBody, post_session_note},
  };
  return kRoutes;
}

Reply handle(CueingServer& server, const Request& req) {
  const std::string target(req.target());
  const std::string path = target.substr(0, target.find('?'));
  const auto method = req.method();
  const bool get = method == http::verb::get || method == http::verb::head;
  auto not_allowed = [&] { return error_response(405, "method not allowed", req.version(), req.keep_alive()); };

  if (path.find("..") != std::string::npos || path.find('\\') != std::string::npos ||
      path.find("//") != std::string::npos)
    return error_response(400, "bad path", req.version(), req.keep_alive());
  if (const assets::DashboardAsset* asset = find_asset(path)) {
    if (!get) return not_allowed();
    return asset_response(*asset, req);
  }
  if (path == "/metrics") {
    if (!get) return not_allowed();
    return text_response(200, metrics_text(server), "text/plain; version=0.0.4", req);
  }
  if (path.rfind("/api/", 0) != 0) return error_response(404, "not found: " + path, req.version(), req.keep_alive());
  // A change without the token is refused before anything about the path is said.
  const bool mutating = method == http::verb::post || method == http::verb::put;
  if (mutating && !authorized(server, req))
    return error_response(401, "a bearer token is required for this request", req.version(), req.keep_alive());

  bool path_known = false;
  for (const Route& route : routes()) {
    RouteMatch match;
    if (!matches(route.pattern, path, match)) continue;
    path_known = true;
    if (route.method != method && !(route.method == http::verb::get && method == http::verb::head)) continue;
    if (route.access == Access::kChange && !authorized(server, req))
      return error_response(401, "a bearer token is required for this request", req.version(), req.keep_alive());
    if (req.body().size() > route.body_limit)
      return error_response(413,
                            route.body_limit == 0
                                ? "this request takes no body"
                                : "request body larger than " + std::to_string(route.body_limit) + " bytes",
                            req.version(), req.keep_alive());
    return route.handler(server, req, match);
  }
  if (path_known) return not_allowed();
  return error_response(404, "not found: " + path, req.version(), req.keep_alive());
}

ConfigChange apply_config(CueingServer& server, const json& body, bool switch_active, bool record_undo) {
  ConfigChange change;
  auto reject = [&](std::string field, std::string error) {
    change.status = 400;
    change.field = std::move(field);
    change.error = std::move(error);
    return change;
  };
  if (!body.is_object() || !body.contains("algorithms") || !body["algorithms"].is_object())
    return reject("algorithms", "expected {\"algorithms\": {\"NAME\": {\"parameter\": value, ...}}}");
  for (const auto& [key, unused] : body.items())
    if (key != "algorithms")
      return reject(key, "only algorithm parameters can be changed at run time (others need a restart)");
  // The body as a typed change (each value read by its parameter's type), then applied as a whole.
  ParameterChange typed;
  for (const auto& [name, changes] : body["algorithms"].items()) {
    auto algorithm = cueing::make_algorithm(name);
    if (!algorithm) return reject("algorithms." + name, "unknown algorithm '" + name + "'");
    if (!changes.is_object()) return reject("algorithms." + name, "must be an object of parameter: value");
    auto& values = typed.algorithms[name];
    try {
      for (const auto& [param, v] : changes.items()) {
        const ParameterSpec* spec = nullptr;
        for (const auto& s : algorithm->parameter_specs())
          if (s.name == param) spec = &s;
        if (spec == nullptr) throw ParameterError(param, "unknown parameter");
        values[param] = parameter_from_json(*spec, v);
      }
    } catch (const ParameterError& e) {
      return reject("algorithms." + name + "." + e.name(), e.reason());
    }
  }
  const ParameterChangeResult result = apply_parameter_change(server, typed, switch_active, record_undo);
  change.error = result.error;
  change.field = result.field;
  change.changed = result.changed;
  switch (result.outcome) {
    case ParameterChangeResult::Outcome::kApplied:
      change.status = 200;
      break;
    case ParameterChangeResult::Outcome::kRejected:
      change.status = 400;
      break;
    case ParameterChangeResult::Outcome::kBusy:
      change.status = 429;
      break;
    case ParameterChangeResult::Outcome::kTimeout:
      change.status = 503;
      break;
  }
  return change;
}

Response busy_response(CueingServer& server, const Request& req) {
  Response res = error_response(429, "an algorithm switch is in progress or just happened; nothing changed",
                                req.version(), req.keep_alive());
  res.set(http::field::retry_after, std::to_string(static_cast<int>(std::ceil(server.min_switch_interval_s()))));
  return res;
}

}  // namespace otolith::server::api

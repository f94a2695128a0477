#include "server/http/api.hpp"

#include <boost/asio/ip/address.hpp>
#include <boost/beast/websocket/rfc6455.hpp>
#include <cctype>
#include <chrono>
#include <ctime>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "controllers/evaluation/evaluation.hpp"
#include "server/app/cueing_server.hpp"
#include "server/app/clock.hpp"
#include "server/config/config_file.hpp"
#include "server/http/http_server.hpp"

namespace otolith::server {
namespace assets {
extern const char kDashboardHtml[];
extern const char kDashboardJs[];
extern const char kDashboardCss[];
extern const char kUplotJs[];
extern const char kUplotCss[];
extern const char kDashboardView3dJs[];
extern const char kDashboardConfigFileJs[];
extern const char kDashboardNotesJs[];
extern const char kDashboardCompareJs[];
extern const char kThreeModuleJs[];
extern const char kThreeCoreJs[];
}  // namespace assets
}  // namespace otolith::server

namespace otolith::server::api {
namespace http = boost::beast::http;
using nlohmann::json;

namespace {
json vec(const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }
json vec6(const PlatformState::Vec6& v) { return json::array({v(0), v(1), v(2), v(3), v(4), v(5)}); }
json arr6(const std::array<double, 6>& a) { return json(a); }
json leg_usage_json(const kinematics::LegUsage& u) {
  return {{"length", arr6(u.length)}, {"velocity", arr6(u.velocity)}, {"acceleration", arr6(u.acceleration)}};
}
json usage_json(const platform::Usage& u) {
  return {{"position", arr6(u.position)}, {"velocity", arr6(u.velocity)}, {"acceleration", arr6(u.acceleration)}};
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
// JSON text that cannot throw on user bytes: a string that is not UTF-8 (a path, a field name)
// has its bad bytes replaced by U+FFFD instead of dump() throwing type_error 316 out of handle().


Response json_response(unsigned status, const json& body, const Request& req) {
  return text_response(status, json_text(body), "application/json", req);
}

json parameter_json(const ParameterSpec& spec, const ParameterValue& value) {
  json p;
  p["name"] = spec.name;
  switch (spec.type) {
    case ParameterType::kNumber: p["type"] = "number"; break;
    case ParameterType::kInteger: p["type"] = "integer"; break;
    case ParameterType::kBoolean: p["type"] = "boolean"; break;
    case ParameterType::kVector: p["type"] = "vector"; break;
    case ParameterType::kChoice: p["type"] = "choice"; break;
  }
  if (spec.type == ParameterType::kChoice) {
    p["value"] = value.choice;
    p["default"] = spec.default_choice;
    p["choices"] = spec.choices;
  } else if (spec.type == ParameterType::kVector) {
    p["value"] = value.numbers;
    p["default"] = spec.default_value;
  } else if (spec.type == ParameterType::kBoolean) {
    p["value"] = value.numbers.at(0) != 0.0;
    p["default"] = spec.default_value.at(0) != 0.0;
  } else {
    p["value"] = value.numbers.at(0);
    p["default"] = spec.default_value.at(0);
  }
  if (spec.type != ParameterType::kChoice && spec.type != ParameterType::kBoolean) {
    p["min"] = spec.min;
    p["max"] = spec.max;
  }
  p["unit"] = spec.unit;
  p["description"] = spec.description;
  return p;
}

// A JSON value into a ParameterValue for `spec`; throws ParameterError.
ParameterValue from_json(const ParameterSpec& spec, const json& v) {
  ParameterValue out;
  auto number = [&](const json& x) {
    if (x.is_boolean() && spec.type == ParameterType::kBoolean) return x.get<bool>() ? 1.0 : 0.0;
    if (!x.is_number()) throw ParameterError(spec.name, "must be a number");
    return x.get<double>();
  };
  if (spec.type == ParameterType::kChoice) {
    // A choice that reads as a number (mpc reference_method 1, 2, 3) may come as a JSON integer,
    // as it does from YAML and the command line; its text is the choice.
    if (v.is_number_integer()) {
      out.choice = v.dump();
      return out;
    }
    if (!v.is_string()) throw ParameterError(spec.name, "must be a string (or, for a choice that is a number, an integer)");
    out.choice = v.get<std::string>();
  } else if (spec.type == ParameterType::kVector) {
    if (!v.is_array()) throw ParameterError(spec.name, "must be a list of numbers");
    for (const auto& x : v) out.numbers.push_back(number(x));
  } else {
    out.numbers.push_back(number(v));
  }
  return out;
}

bool same_values(const ParameterValues& a, const ParameterValues& b) {
  if (a.all().size() != b.all().size()) return false;
  for (const auto& [name, v] : a.all()) {
    const auto it = b.all().find(name);
    if (it == b.all().end() || it->second.numbers != v.numbers || it->second.choice != v.choice) return false;
  }
  return true;
}

bool authorized(CueingServer& server, const Request& req) {
  const std::string& token = server.config().http.token;
  if (token.empty()) return true;
  const auto it = req.find(http::field::authorization);
  return it != req.end() && bearer_matches(std::string(it->value()), token);
}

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

json session_json(const CueingServer::SessionInfo& s) {
  json j;
  j["id"] = s.id;
  j["start"] = s.start_utc;
  j["duration_s"] = s.duration_s;
  j["algorithms"] = s.algorithms;
  j["samples"] = s.samples;
  j["recording"] = s.open;
  j["truncated"] = s.truncated;
  if (s.truncated) j["truncated_reason"] = s.truncated_reason;
  j["rows"] = s.rows;
  j["recovered"] = s.recovered;
  j["mcap"] = !s.mcap_path.empty();
  if (!s.mcap_truncated_reason.empty()) j["mcap_truncated_reason"] = s.mcap_truncated_reason;
  if (!s.open) j["metrics"] = session_metrics_json(s);
  j["notes_count"] = s.notes.size();
  return j;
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

// A note's text from a request body: a non-empty single line of at most kMaxNoteBytes bytes.
// "" and `note` filled, or the reason.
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
  for (unsigned char c : text)
    if (c < 0x20 || c == 0x7f) return "the note must be one line of printable text (no control characters)";
  note.text = std::move(text);
  note.utc = utc_now();
  return "";
}

json note_json(const SessionNote& n) { return session_notes_json({n}).at(0); }

Response note_outcome(const SessionRecorder::NoteResult& r, const SessionNote& note, bool live, const Request& req) {
  using Outcome = SessionRecorder::NoteResult::Outcome;
  switch (r.outcome) {
    case Outcome::kAdded: return json_response(200, {{"session", r.session}, {"note", note_json(note)}}, req);
    case Outcome::kNoSession: return error_response(live ? 409 : 404, r.error, req.version(), req.keep_alive());
    case Outcome::kFull: return error_response(409, r.error, req.version(), req.keep_alive(), "text");
    case Outcome::kWriteFailed: break;
  }
  return error_response(500, r.error, req.version(), req.keep_alive());
}

json backups_json(const std::string& file) {
  json list = json::array();
  for (const auto& b : config_backups(file)) list.push_back({{"name", b.name}, {"time", b.time_utc}, {"bytes", b.bytes}});
  return {{"file", file}, {"backups", list}, {"kept", kConfigBackupsKept}};
}
}  // namespace

std::string json_text(const json& value) { return value.dump(-1, ' ', false, json::error_handler_t::replace); }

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
  return error_response(403, "cross-origin request refused: Origin '" + std::string(origin->value()) +
                                 "' is not this dashboard's (see http.allowed_origins)",
                        req.version(), false, "Origin");
}

Response busy_response(CueingServer& server, const Request& req) {
  Response res = error_response(429, "an algorithm switch is in progress or just happened; nothing changed",
                                req.version(), req.keep_alive());
  res.set(http::field::retry_after, std::to_string(static_cast<int>(std::ceil(server.min_switch_interval_s()))));
  return res;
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

json status_json(CueingServer& server) {
  const Telemetry& t = server.telemetry();
  static std::uint64_t last_accepted = 0;
  static std::int64_t last_ns = 0;
  static double rate_hz = 0.0;
  const std::uint64_t accepted = server.counters().accepted_samples.load();
  const std::int64_t now = monotonic_ns();
  if (last_ns != 0 && now - last_ns > 200'000'000) {
    rate_hz = static_cast<double>(accepted - last_accepted) / (static_cast<double>(now - last_ns) * 1e-9);
    last_accepted = accepted;
    last_ns = now;
  } else if (last_ns == 0) {
    last_accepted = accepted;
    last_ns = now;
  }
  const auto& period = server.period_histogram();
  json j;
  j["seq"] = t.tick;
  j["t"] = t.t_s;
  j["mode"] = cueing::mode_name(t.mode);
  j["algorithm"] = std::string(t.algorithm.data());
  j["fault"] = t.fault ? t.fault : "";
  j["felt"] = {{"vehicle", {{"f", vec(t.felt_vehicle_f)}, {"w", vec(t.felt_vehicle_w)}}},
               {"platform", {{"f", vec(t.felt_platform_f)}, {"w", vec(t.felt_platform_w)}}}};
  j["command"] = {{"pose", vec6(t.command.pose)}, {"velocity", vec6(t.command.velocity)},
                  {"acceleration", vec6(t.command.acceleration)}};
  j["usage"] = usage_json(t.usage);
  j["peak_usage"] = usage_json(t.peak_usage);
  // Legs (interfaces.md §6): the command per leg [m, m/s, m/s^2] and its usage (1 = at the limit;
  // length: |l − l_mid| / half stroke).
  j["legs"] = {{"length", vec6(t.legs.length)}, {"velocity", vec6(t.legs.velocity)},
               {"acceleration", vec6(t.legs.acceleration)}, {"usage", leg_usage_json(t.leg_usage)},
               {"peak_usage", leg_usage_json(t.peak_leg_usage)}};
  j["limiter_active"] = t.limiter_active;
  j["switching"] = t.blending;
  j["input"] = {{"age_s", t.input_age_s}, {"rate_hz", rate_hz},
                {"rejected", server.counters().rejected_samples.load()}};
  {  // one vehicle, followed: another live publisher is ignored and shown
    const auto& c = server.counters();
    auto hex = [](std::uint64_t v) {
      char text[17];
      std::snprintf(text, sizeof text, "%016llx", static_cast<unsigned long long>(v));
      return std::string(text);
    };
    const std::int64_t foreign_ns = c.foreign_heard_ns.load();
    const bool foreign_live =
        foreign_ns != 0 && static_cast<double>(now - foreign_ns) * 1e-9 <= server.config().loop.input_timeout_s;
    json& in = j["input"];
    in["publisher"] = c.publisher_takeovers.load() > 0 ? json(hex(c.followed_publication.load())) : json(nullptr);
    in["publisher_takeovers"] = c.publisher_takeovers.load();
    in["foreign_publisher"] = foreign_live;
    in["foreign_publishers"] = foreign_live ? c.foreign_publishers.load() : 0;
    in["foreign_samples"] = c.foreign_samples.load();
    in["last_foreign_publisher"] = foreign_ns != 0 ? json(hex(c.foreign_publication.load())) : json(nullptr);
    in["stale_sequence"] = c.stale_sequence.load();
    in["stale_stamp"] = c.stale_stamp.load();
    in["sequence_jumps"] = c.sequence_jumps.load();
    // The newest sample used, as the engine received it: our frame (x forward, y right, z down)
    // after any ROS 2 conversion, so a frame mistake upstream is visible here.
    in["source"] = input_source_name(server.config().dds.input);
    in["vehicle"] = {{"specific_force", vec(t.input.specific_force)},
                     {"angular_velocity", vec(t.input.angular_velocity)},
                     {"angular_acceleration", vec(t.input.angular_acceleration)},
                     {"euler", vec(t.input.euler)},
                     {"velocity", vec(t.input.velocity)}};
    if (server.config().dds.input == InputSource::kRos2Imu && !server.config().dds.ros2.odometry_topic.empty())
      in["odometry"] = {{"accepted", c.odometry_accepted.load()},
                        {"refused", c.odometry_refused.load()},
                        {"imu_without_odometry", c.imu_without_odometry.load()}};
  }
  const double nominal_us = 1e6 / server.config().loop.rate_hz;
  j["timing"] = {{"step_us", t.step_us},
                 {"step_p99_us", server.step_histogram().quantile(0.99)},
                 {"period_p50_us", period.quantile(0.5)},
                 {"period_p99_us", period.quantile(0.99)},
                 {"period_jitter_p99_us", std::max(std::abs(period.quantile(0.99) - nominal_us),
                                                   std::abs(period.quantile(0.01) - nominal_us))},
                 {"period_max_us", period.max()},
                 {"period_over_1s", period.overflow()},
                 {"step_max_us", server.step_histogram().max()},
                 {"overruns", server.counters().overruns.load()}};
  j["loop_rate_hz"] = server.config().loop.rate_hz;
  j["notes_revision"] = server.notes_revision();  // grows with every marker or note: refetch them
  return j;
}

json config_json(CueingServer& server) {
  const ServerConfig& c = server.config();
  json j;
  j["source_file"] = c.source_file;
  j["undo_depth"] = server.config_undo().size();  // run-time changes POST /api/config/undo can take back
  j["algorithm"] = std::string(server.telemetry().algorithm.data());
  j["loop"] = {{"rate_hz", c.loop.rate_hz}, {"input_timeout_s", c.loop.input_timeout_s},
               {"park_timeout_s", c.loop.park_timeout_s}};
  j["engage"] = {{"auto_engage", c.engine.auto_engage}, {"engage_time_s", c.engine.engage_time_s},
                 {"switch_blend_s", c.switch_blend_s}};
  for (std::size_t i = 0; i < kDofCount; ++i) {
    const auto& l = c.context.limits.dof[i];
    j["limits"][kDofNames[i]] = {{"min", l.position_min}, {"max", l.position_max}, {"velocity", l.velocity},
                                 {"acceleration", l.acceleration}};
  }
  {  // the hexapod of platform.kinematics (interfaces.md §6), for the dashboard's 3-D view
    const auto& h = c.context.hexapod;
    json base = json::array(), top = json::array();
    for (std::size_t i = 0; i < kinematics::kLegCount; ++i) {
      base.push_back(vec(h.base_joints_m[i]));
      top.push_back(vec(h.platform_joints_m[i]));
    }
    j["kinematics"] = {{"base_joints_m", base},
                       {"platform_joints_m", top},
                       {"base_to_platform_m", vec(h.base_to_platform_m)},
                       {"actuator", {{"min_length_m", h.actuator.min_length_m},
                                     {"max_length_m", h.actuator.max_length_m},
                                     {"velocity_m_s", h.actuator.velocity_m_s},
                                     {"acceleration_m_s2", h.actuator.acceleration_m_s2}}}};
  }
  for (const auto& name : server.algorithm_names()) {
    auto algorithm = cueing::make_algorithm(name);
    const auto& values = c.algorithm_parameters.at(name).all();
    json list = json::array();
    for (const auto& spec : algorithm->parameter_specs()) list.push_back(parameter_json(spec, values.at(spec.name)));
    j["parameters"][name] = list;
  }
  return j;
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
    if (key != "algorithms") return reject(key, "only algorithm parameters can be changed at run time (others need a restart)");
  ServerConfig& config = server.mutable_config();
  // Validate everything first: nothing changes unless all of it is valid.
  std::map<std::string, std::pair<ParameterValues, std::unique_ptr<cueing::MotionCueingAlgorithm>>> staged;
  for (const auto& [name, changes] : body["algorithms"].items()) {
    auto algorithm = cueing::make_algorithm(name);
    if (!algorithm) return reject("algorithms." + name, "unknown algorithm '" + name + "'");
    if (!changes.is_object()) return reject("algorithms." + name, "must be an object of parameter: value");
    std::map<std::string, ParameterValue> values = config.algorithm_parameters.at(name).all();
    try {
      for (const auto& [param, v] : changes.items()) {
        const ParameterSpec* spec = nullptr;
        for (const auto& s : algorithm->parameter_specs())
          if (s.name == param) spec = &s;
        if (spec == nullptr) throw ParameterError(param, "unknown parameter");
        values[param] = from_json(*spec, v);
      }
      ParameterValues resolved = ParameterValues::resolve(algorithm->parameter_specs(), values);
      // A request that changes nothing changes nothing: no new instance, no switch.
      if (same_values(resolved, config.algorithm_parameters.at(name))) continue;
      algorithm->configure(config.context, resolved);
      staged.emplace(name, std::make_pair(std::move(resolved), std::move(algorithm)));
    } catch (const ParameterError& e) {
      return reject("algorithms." + name + "." + e.name(), e.reason());
    } catch (const std::exception& e) {
      return reject("algorithms." + name, e.what());
    }
  }
  // The active algorithm's new parameters take effect by a bumpless switch; if the loop cannot take
  // one now (a blend is running), nothing is stored either.
  const std::string active = server.telemetry().algorithm.data();
  if (const auto it = staged.find(active); switch_active && it != staged.end()) {
    switch (server.switch_algorithm(std::move(it->second.second))) {
      case CueingServer::SwitchOutcome::kSwitched: break;
      case CueingServer::SwitchOutcome::kBusy:
        change.status = 429;
        change.error = "an algorithm switch is in progress; try again later";
        return change;
      case CueingServer::SwitchOutcome::kTimeout:
        change.status = 503;
        change.error = "the control loop did not confirm the switch in time";
        return change;
    }
  }
  std::map<std::string, ParameterValues> before;
  for (auto& [name, entry] : staged) {
    before.emplace(name, config.algorithm_parameters.at(name));
    config.algorithm_parameters.insert_or_assign(name, std::move(entry.first));
    change.changed.push_back(name);
  }
  if (record_undo && !before.empty()) {
    auto& undo = server.config_undo();
    undo.push_back(std::move(before));
    if (undo.size() > CueingServer::kConfigUndoDepth) undo.erase(undo.begin());
  }
  return change;
}

json presets_json(CueingServer& server) {
  const ServerConfig& c = server.config();
  std::optional<ServerConfig> in_file;
  std::string file_error;
  if (!c.source_file.empty()) {
    try {
      in_file = load_config(c.source_file);
    } catch (const std::exception& e) {
      file_error = e.what();
    }
  }
  json out = json::object();
  for (const auto& name : server.algorithm_names()) {
    auto algorithm = cueing::make_algorithm(name);
    json list = json::array();
    json defaults = json::object();
    for (const auto& spec : algorithm->parameter_specs()) {
      ParameterValue v;
      v.numbers = spec.default_value;
      v.choice = spec.default_choice.empty() && !spec.choices.empty() ? spec.choices.front() : spec.default_choice;
      defaults[spec.name] = parameter_json(spec, v)["value"];
    }
    list.push_back({{"name", "defaults"}, {"description", "every parameter at its built-in default"}, {"values", defaults}});
    if (in_file) {
      json values = json::object();
      const auto& file_values = in_file->algorithm_parameters.at(name).all();
      for (const auto& spec : algorithm->parameter_specs())
        values[spec.name] = parameter_json(spec, file_values.at(spec.name))["value"];
      list.push_back({{"name", "file"}, {"description", "the values of " + c.source_file + " as it is on disk now"},
                      {"values", values}});
    } else if (!file_error.empty()) {
      list.push_back({{"name", "file"}, {"description", "the configuration file does not load: " + file_error},
                      {"values", json::object()}, {"error", file_error}});
    }
    for (const auto& spec : algorithm->parameter_specs()) {
      const std::string suffix = "_preset";
      if (spec.type != ParameterType::kChoice || spec.name.size() <= suffix.size() ||
          spec.name.compare(spec.name.size() - suffix.size(), suffix.size(), suffix) != 0)
        continue;
      for (const auto& choice : spec.choices) {
        if (choice == "custom") continue;
        list.push_back({{"name", spec.name + ": " + choice},
                        {"description", spec.name + " = " + choice + " (" + spec.description + ")"},
                        {"values", {{spec.name, choice}}}});
      }
    }
    out[name] = list;
  }
  return out;
}

std::string metrics_text(CueingServer& server) {
  std::ostringstream m;
  const auto& c = server.counters();
  const Telemetry& t = server.telemetry();
  auto histogram = [&](const char* name, const char* help, const TimingHistogram<>& h,
                       const std::vector<double>& buckets_us) {
    m << "# HELP " << name << ' ' << help << "\n# TYPE " << name << " histogram\n";
    // Read the total first: a tick recorded meanwhile makes +Inf ≥ every bucket, never less.
    const std::uint64_t total = h.count();
    const double sum_s = h.sum() * 1e-6;
    std::uint64_t previous = 0;
    for (double b : buckets_us) {
      previous = std::min(total, std::max(previous, h.count_below(b)));  // cumulative and monotone
      m << name << "_bucket{le=\"" << b * 1e-6 << "\"} " << previous << '\n';
    }
    m << name << "_bucket{le=\"+Inf\"} " << total << '\n'
      << name << "_sum " << sum_s << '\n' << name << "_count " << total << '\n';
  };
  // Bucket bounds at the histogram's bin edges (whole µs up to 20 ms, whole ms up to 1 s).
  const double nominal_us = 1e6 / server.config().loop.rate_hz;
  std::vector<double> period_buckets;
  for (double f : {0.5, 0.9, 0.95, 0.99, 1.01, 1.05, 1.1, 1.2, 1.5, 2.0, 0.0}) {
    const double v = f == 0.0 ? 20000.0 : nominal_us * f;
    const double edge = v < 20000.0 ? std::round(v) : 1000.0 * std::round(v * 1e-3);
    if (period_buckets.empty() || edge > period_buckets.back()) period_buckets.push_back(edge);
  }
  for (double b : {50000.0, 100000.0, 250000.0, 1000000.0})
    if (b > period_buckets.back()) period_buckets.push_back(b);
  histogram("otolith_loop_period_seconds", "Control loop tick period.", server.period_histogram(), period_buckets);
  histogram("otolith_step_time_seconds", "Compute time of one control tick.", server.step_histogram(),
            {5, 10, 20, 50, 100, 200, 500, 1000, 2000, 5000, 10000, 20000, 100000, 1000000});
  m << "# HELP otolith_input_samples_total Vehicle samples by outcome.\n# TYPE otolith_input_samples_total counter\n"
    << "otolith_input_samples_total{outcome=\"accepted\"} " << c.accepted_samples.load() << '\n'
    << "otolith_input_samples_total{outcome=\"rejected\"} " << c.rejected_samples.load() << '\n'
    << "otolith_input_samples_total{outcome=\"stale_sequence\"} " << c.stale_sequence.load() << '\n'
    << "otolith_input_samples_total{outcome=\"stale_stamp\"} " << c.stale_stamp.load() << '\n'
    << "otolith_input_samples_total{outcome=\"sequence_jump\"} " << c.sequence_jumps.load() << '\n'
    << "otolith_input_samples_total{outcome=\"foreign_publisher\"} " << c.foreign_samples.load() << '\n';
  m << "# HELP otolith_input_foreign_publishers Other publishers than the followed one heard within the input timeout.\n"
       "# TYPE otolith_input_foreign_publishers gauge\notolith_input_foreign_publishers "
    << (c.foreign_heard_ns.load() != 0 &&
                static_cast<double>(monotonic_ns() - c.foreign_heard_ns.load()) * 1e-9 <= server.config().loop.input_timeout_s
            ? c.foreign_publishers.load()
            : 0)
    << '\n';
  m << "# HELP otolith_input_age_seconds Age of the newest vehicle sample.\n# TYPE otolith_input_age_seconds gauge\n"
    << "otolith_input_age_seconds " << t.input_age_s << '\n';
  m << "# HELP otolith_ticks_total Control loop ticks.\n# TYPE otolith_ticks_total counter\notolith_ticks_total "
    << c.ticks.load() << "\n# HELP otolith_overruns_total Ticks started a full period late.\n# TYPE otolith_overruns_total counter\n"
    << "otolith_overruns_total " << c.overruns.load() << '\n';
  m << "# HELP otolith_limiter_active_ticks_total Ticks in which the safety limiter changed the command.\n"
       "# TYPE otolith_limiter_active_ticks_total counter\notolith_limiter_active_ticks_total "
    << c.limiter_active_ticks.load() << '\n';
  m << "# HELP otolith_mode Cueing mode (1 for the current one).\n# TYPE otolith_mode gauge\n";
  for (auto mode : {cueing::CueingMode::kParked, cueing::CueingMode::kEngaging, cueing::CueingMode::kActive,
                    cueing::CueingMode::kParking, cueing::CueingMode::kFault})
    m << "otolith_mode{mode=\"" << cueing::mode_name(mode) << "\"} " << (mode == t.mode ? 1 : 0) << '\n';
  m << "# HELP otolith_active_algorithm The active algorithm (1).\n# TYPE otolith_active_algorithm gauge\n"
    << "otolith_active_algorithm{name=\"" << t.algorithm.data() << "\"} 1\n";
  m << "# HELP otolith_workspace_usage Current |q| / limit.\n# TYPE otolith_workspace_usage gauge\n";
  for (std::size_t i = 0; i < kDofCount; ++i) {
    m << "otolith_workspace_usage{dof=\"" << kDofNames[i] << "\",quantity=\"position\"} " << t.usage.position[i] << '\n'
      << "otolith_workspace_usage{dof=\"" << kDofNames[i] << "\",quantity=\"velocity\"} " << t.usage.velocity[i] << '\n'
      << "otolith_workspace_usage{dof=\"" << kDofNames[i] << "\",quantity=\"acceleration\"} " << t.usage.acceleration[i] << '\n';
  }
  m << "# HELP otolith_leg_usage Current leg usage: |l - l_mid| / half stroke, |v| / v_max, |a| / a_max.\n"
       "# TYPE otolith_leg_usage gauge\n";
  for (std::size_t i = 0; i < kinematics::kLegCount; ++i) {
    m << "otolith_leg_usage{leg=\"" << i + 1 << "\",quantity=\"length\"} " << t.leg_usage.length[i] << '\n'
      << "otolith_leg_usage{leg=\"" << i + 1 << "\",quantity=\"velocity\"} " << t.leg_usage.velocity[i] << '\n'
      << "otolith_leg_usage{leg=\"" << i + 1 << "\",quantity=\"acceleration\"} " << t.leg_usage.acceleration[i] << '\n';
  }
  return m.str();
}

Response handle(CueingServer& server, const Request& req) {
  const std::string target(req.target());
  const std::string path = target.substr(0, target.find('?'));
  const auto method = req.method();
  const bool get = method == http::verb::get || method == http::verb::head;
  auto not_allowed = [&] { return error_response(405, "method not allowed", req.version(), req.keep_alive()); };

  if (path.find("..") != std::string::npos || path.find('\\') != std::string::npos || path.find("//") != std::string::npos)
    return error_response(400, "bad path", req.version(), req.keep_alive());

  // Static files: only the embedded ones exist.
  if (path == "/" || path == "/index.html" || path == "/app.js" || path == "/style.css" || path == "/uPlot.iife.min.js" ||
      path == "/uPlot.min.css" || path == "/view3d.js" || path == "/three.module.js" || path == "/three.core.js" ||
      path == "/config_file.js" || path == "/notes.js" || path == "/compare.js") {
    if (!get) return not_allowed();
    // ES modules (the 3-D view and three.js, which imports ./three.core.js).
    if (path == "/view3d.js") return text_response(200, assets::kDashboardView3dJs, "text/javascript; charset=utf-8", req);
    if (path == "/config_file.js")
      return text_response(200, assets::kDashboardConfigFileJs, "text/javascript; charset=utf-8", req);
    if (path == "/notes.js") return text_response(200, assets::kDashboardNotesJs, "text/javascript; charset=utf-8", req);
    if (path == "/compare.js") return text_response(200, assets::kDashboardCompareJs, "text/javascript; charset=utf-8", req);
    if (path == "/three.module.js" || path == "/three.core.js") {
      // 2 MB that change only with the lock file: a browser may keep them for an hour.
      Response res = text_response(200, path == "/three.core.js" ? assets::kThreeCoreJs : assets::kThreeModuleJs,
                                   "text/javascript; charset=utf-8", req);
      res.set(http::field::cache_control, "max-age=3600");
      return res;
    }
    if (path == "/app.js") return text_response(200, assets::kDashboardJs, "text/javascript; charset=utf-8", req);
    if (path == "/style.css") return text_response(200, assets::kDashboardCss, "text/css; charset=utf-8", req);
    if (path == "/uPlot.iife.min.js") return text_response(200, assets::kUplotJs, "text/javascript; charset=utf-8", req);
    if (path == "/uPlot.min.css") return text_response(200, assets::kUplotCss, "text/css; charset=utf-8", req);
    return text_response(200, assets::kDashboardHtml, "text/html; charset=utf-8", req);
  }
  if (path == "/metrics") {
    if (!get) return not_allowed();
    return text_response(200, metrics_text(server), "text/plain; version=0.0.4", req);
  }
  if (path.rfind("/api/", 0) != 0) return error_response(404, "not found: " + path, req.version(), req.keep_alive());

  const bool mutating = method == http::verb::post || method == http::verb::put;
  if (mutating && !authorized(server, req))
    return error_response(401, "a bearer token is required for this request", req.version(), req.keep_alive());

  if (path == "/api/status") return get ? json_response(200, status_json(server), req) : not_allowed();
  if (path == "/api/algorithms") {
    if (!get) return not_allowed();
    json list = json::array();
    for (const auto& n : server.algorithm_names())
      list.push_back({{"name", n}, {"description", std::string(cueing::algorithm_description(n))}});
    return json_response(200, {{"active", std::string(server.telemetry().algorithm.data())}, {"algorithms", list}}, req);
  }
  if (path == "/api/algorithm") {
    if (method != http::verb::post) return not_allowed();
    const json body = json::parse(req.body(), nullptr, false);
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
      return error_response(500, std::string("cannot configure '") + name + "': " + e.what(), req.version(), req.keep_alive());
    }
    switch (server.switch_algorithm(std::move(algorithm))) {
      case CueingServer::SwitchOutcome::kSwitched: break;
      case CueingServer::SwitchOutcome::kBusy: return busy_response(server, req);
      case CueingServer::SwitchOutcome::kTimeout:
        return error_response(503, "the control loop did not confirm the switch in time", req.version(), req.keep_alive());
    }
    return json_response(200, {{"active", name}, {"changed", true}}, req);
  }
  // Saving to the configuration file, its backups, undo and presets (README "Saving the configuration").
  if (path == "/api/config/save") {
    if (method != http::verb::post) return not_allowed();
    try {
      const ConfigSaveResult saved = save_parameters_to_file(server.config().source_file, server.config());
      json out = backups_json(saved.file);
      out["changed"] = saved.changed;
      out["backup"] = saved.backup;
      return json_response(200, out, req);
    } catch (const ConfigError& e) {
      return error_response(400, std::string("not saved: ") + e.what(), req.version(), req.keep_alive(), e.field());
    } catch (const ConfigFileError& e) {
      return error_response(409, e.what(), req.version(), req.keep_alive());
    }
  }
  if (path == "/api/config/backups") {
    if (!get) return not_allowed();
    return json_response(200, backups_json(server.config().source_file), req);
  }
  if (path == "/api/config/restore") {
    if (method != http::verb::post) return not_allowed();
    const json body = req.body().empty() ? json::object() : json::parse(req.body(), nullptr, false);
    if (!body.is_object() || (body.contains("backup") && !body["backup"].is_string()))
      return error_response(400, "expected {} or {\"backup\": \"NAME\"}", req.version(), req.keep_alive(), "backup");
    const std::string name = body.value("backup", std::string());
    try {
      const auto backups = config_backups(server.config().source_file);
      const std::string restored = name.empty() && !backups.empty() ? backups.front().name : name;
      const std::string kept = restore_config_backup(server.config().source_file, restored);
      json out = backups_json(server.config().source_file);
      out["restored"] = restored;
      out["backup"] = kept;
      return json_response(200, out, req);
    } catch (const ConfigError& e) {
      return error_response(400, std::string("not restored: the backup does not load: ") + e.what(), req.version(),
                            req.keep_alive(), e.field());
    } catch (const ConfigFileError& e) {
      return error_response(409, e.what(), req.version(), req.keep_alive());
    }
  }
  if (path == "/api/config/undo") {
    if (method != http::verb::post) return not_allowed();
    auto& undo = server.config_undo();
    if (undo.empty()) return error_response(409, "there is no run-time change to undo", req.version(), req.keep_alive());
    json body = {{"algorithms", json::object()}};
    for (const auto& [name, values] : undo.back()) {
      auto algorithm = cueing::make_algorithm(name);
      json params = json::object();
      for (const auto& spec : algorithm->parameter_specs())
        params[spec.name] = parameter_json(spec, values.all().at(spec.name))["value"];
      body["algorithms"][name] = params;
    }
    const ConfigChange change = apply_config(server, body, true, false);
    if (change.status == 429) return busy_response(server, req);
    if (change.status != 200) return error_response(change.status, change.error, req.version(), req.keep_alive(), change.field);
    undo.pop_back();
    json out = config_json(server);
    out["undone"] = change.changed;
    out["undo_depth"] = undo.size();
    return json_response(200, out, req);
  }
  if (path == "/api/config/presets") {
    if (!get) return not_allowed();
    return json_response(200, presets_json(server), req);
  }
  // Operator markers on the session recording now (interfaces: README "Markers and notes").
  if (path == "/api/markers") {
    if (get) {
      json out = {{"revision", server.notes_revision()}, {"session", nullptr}, {"markers", json::array()}};
      const auto sessions = server.sessions();
      if (!sessions.empty() && sessions.back().open) {
        out["session"] = sessions.back().id;
        out["markers"] = session_notes_json(sessions.back().notes);
      }
      return json_response(200, out, req);
    }
    if (method != http::verb::post) return not_allowed();
    const json body = json::parse(req.body(), nullptr, false);
    SessionNote note;
    if (const std::string why = note_from_body(body, note); !why.empty())
      return error_response(400, why, req.version(), req.keep_alive(), "text");
    note.t_s = server.telemetry().t_s;
    return note_outcome(server.add_session_note("", note), note, true, req);
  }
  if (path == "/api/config") {
    if (get) return json_response(200, config_json(server), req);
    if (method != http::verb::put) return not_allowed();
    const json body = json::parse(req.body(), nullptr, false);
    if (body.is_discarded()) return error_response(400, "the body is not valid JSON", req.version(), req.keep_alive());
    const ConfigChange change = apply_config(server, body);
    if (change.status == 429) return busy_response(server, req);
    if (change.status != 200) return error_response(change.status, change.error, req.version(), req.keep_alive(), change.field);
    return json_response(200, config_json(server), req);
  }
  if (path == "/api/engage" || path == "/api/park") {
    if (method != http::verb::post) return not_allowed();
    const bool engage = path == "/api/engage";
    if (engage) server.request_engage();
    else server.request_park();
    return json_response(200, {{"requested", engage ? "engage" : "park"}}, req);
  }
  if (path == "/api/sessions") {
    if (!get) return not_allowed();
    json list = json::array();
    for (const auto& s : server.sessions()) list.push_back(session_json(s));
    return json_response(200, list, req);
  }
  if (path.rfind("/api/sessions/", 0) == 0) {
    std::string rest = path.substr(std::string("/api/sessions/").size());
    if (rest.size() > 6 && rest.compare(rest.size() - 6, 6, "/notes") == 0) {
      if (method != http::verb::post) return not_allowed();
      const json body = json::parse(req.body(), nullptr, false);
      SessionNote note;
      if (const std::string why = note_from_body(body, note); !why.empty())
        return error_response(400, why, req.version(), req.keep_alive(), "text");
      if (body.contains("t_s") && !body["t_s"].is_null()) {
        if (!body["t_s"].is_number() || !std::isfinite(body["t_s"].get<double>()))
          return error_response(400, "t_s must be a number of seconds (the session's time axis) or null",
                                req.version(), req.keep_alive(), "t_s");
        note.t_s = body["t_s"].get<double>();
      }
      return note_outcome(server.add_session_note(rest.substr(0, rest.size() - 6), note), note, false, req);
    }
    if (!get) return not_allowed();
    const bool csv = rest.size() > 12 && rest.compare(rest.size() - 12, 12, "/samples.csv") == 0;
    if (csv) rest = rest.substr(0, rest.size() - 12);
    const bool mcap = !csv && rest.size() > 13 && rest.compare(rest.size() - 13, 13, "/session.mcap") == 0;
    if (mcap) rest = rest.substr(0, rest.size() - 13);
    for (const auto& s : server.sessions()) {
      if (s.id != rest) continue;
      if (mcap) {
        // An open session's MCAP has no summary yet: it is complete (and readable) once closed.
        if (s.open) return error_response(409, "the session is still recording: its MCAP is complete when it closes",
                                          req.version(), req.keep_alive());
        std::ifstream in(s.mcap_path, std::ios::binary);
        if (s.mcap_path.empty() || !in)
          return error_response(404, "the session has no MCAP file", req.version(), req.keep_alive());
        std::stringstream data;
        data << in.rdbuf();
        Response res = text_response(200, data.str(), "application/octet-stream", req);
        res.set(http::field::content_disposition, "attachment; filename=\"" + s.id + ".mcap\"");
        return res;
      }
      if (!csv) {
        json one = session_json(s);
        one["notes"] = session_notes_json(s.notes);
        return json_response(200, one, req);
      }
      std::ifstream in(s.csv_path, std::ios::binary);
      if (!in) return error_response(404, "the session's samples file is gone", req.version(), req.keep_alive());
      std::stringstream data;
      data << in.rdbuf();
      Response res = text_response(200, data.str(), "text/csv", req);
      res.set(http::field::content_disposition, "attachment; filename=\"" + s.id + ".csv\"");
      return res;
    }
    return error_response(404, "no session '" + rest + "'", req.version(), req.keep_alive());
  }
  return error_response(404, "not found: " + path, req.version(), req.keep_alive());
}

}  // namespace otolith::server::api

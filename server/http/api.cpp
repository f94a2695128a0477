#include "server/http/api.hpp"

#include <cmath>
#include <fstream>
#include <sstream>

#include "controllers/evaluation/evaluation.hpp"
#include "server/app/cueing_server.hpp"
#include "server/app/clock.hpp"
#include "server/http/http_server.hpp"

namespace otolith::server {
namespace assets {
extern const char kDashboardHtml[];
extern const char kDashboardJs[];
extern const char kDashboardCss[];
extern const char kUplotJs[];
extern const char kUplotCss[];
}  // namespace assets
}  // namespace otolith::server

namespace otolith::server::api {
namespace http = boost::beast::http;
using nlohmann::json;

namespace {
json vec(const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }
json vec6(const PlatformState::Vec6& v) { return json::array({v(0), v(1), v(2), v(3), v(4), v(5)}); }
json arr6(const std::array<double, 6>& a) { return json(a); }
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
std::string dump(const json& body) { return body.dump(-1, ' ', false, json::error_handler_t::replace); }

Response json_response(unsigned status, const json& body, const Request& req) {
  return text_response(status, dump(body), "application/json", req);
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
    if (!v.is_string()) throw ParameterError(spec.name, "must be a string");
    out.choice = v.get<std::string>();
  } else if (spec.type == ParameterType::kVector) {
    if (!v.is_array()) throw ParameterError(spec.name, "must be a list of numbers");
    for (const auto& x : v) out.numbers.push_back(number(x));
  } else {
    out.numbers.push_back(number(v));
  }
  return out;
}

bool authorized(CueingServer& server, const Request& req) {
  const std::string& token = server.config().http.token;
  if (token.empty()) return true;
  const auto it = req.find(http::field::authorization);
  return it != req.end() && std::string(it->value()) == "Bearer " + token;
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
  if (!s.open)
    for (std::size_t c = 0; c < 6; ++c)
      j["metrics"][evaluation::kChannelNames[c]] = {{"rmse", s.metrics[c].rmse},
                                                    {"correlation", s.metrics[c].correlation},
                                                    {"delay_s", s.metrics[c].delay_s},
                                                    {"scale", s.metrics[c].scale}};
  return j;
}
}  // namespace

Response error_response(unsigned status, const std::string& message, unsigned version, bool keep_alive,
                        const std::string& field) {
  Response res{static_cast<http::status>(status), version};
  res.set(http::field::server, "otolith");
  res.set(http::field::content_type, "application/json");
  res.keep_alive(keep_alive);
  json body = {{"error", message}};
  if (!field.empty()) body["field"] = field;
  res.body() = dump(body);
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
  j["limiter_active"] = t.limiter_active;
  j["switching"] = t.blending;
  j["input"] = {{"age_s", t.input_age_s}, {"rate_hz", rate_hz},
                {"rejected", server.counters().rejected_samples.load()}};
  const double nominal_us = 1e6 / server.config().loop.rate_hz;
  j["timing"] = {{"step_us", t.step_us},
                 {"step_p99_us", server.step_histogram().quantile(0.99)},
                 {"period_p50_us", period.quantile(0.5)},
                 {"period_p99_us", period.quantile(0.99)},
                 {"period_jitter_p99_us", std::max(std::abs(period.quantile(0.99) - nominal_us),
                                                   std::abs(period.quantile(0.01) - nominal_us))},
                 {"overruns", server.counters().overruns.load()}};
  j["loop_rate_hz"] = server.config().loop.rate_hz;
  return j;
}

json config_json(CueingServer& server) {
  const ServerConfig& c = server.config();
  json j;
  j["source_file"] = c.source_file;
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
  for (const auto& name : server.algorithm_names()) {
    auto algorithm = cueing::make_algorithm(name);
    const auto& values = c.algorithm_parameters.at(name).all();
    json list = json::array();
    for (const auto& spec : algorithm->parameter_specs()) list.push_back(parameter_json(spec, values.at(spec.name)));
    j["parameters"][name] = list;
  }
  return j;
}

std::string apply_config(CueingServer& server, const json& body, std::string& field) {
  if (!body.is_object() || !body.contains("algorithms") || !body["algorithms"].is_object()) {
    field = "algorithms";
    return "expected {\"algorithms\": {\"NAME\": {\"parameter\": value, ...}}}";
  }
  for (const auto& [key, unused] : body.items()) {
    if (key != "algorithms") {
      field = key;
      return "only algorithm parameters can be changed at run time (others need a restart)";
    }
  }
  ServerConfig& config = server.mutable_config();
  // Validate everything first: nothing changes unless all of it is valid.
  std::map<std::string, std::pair<ParameterValues, std::unique_ptr<cueing::MotionCueingAlgorithm>>> staged;
  for (const auto& [name, changes] : body["algorithms"].items()) {
    auto algorithm = cueing::make_algorithm(name);
    if (!algorithm) {
      field = "algorithms." + name;
      return "unknown algorithm '" + name + "'";
    }
    if (!changes.is_object()) {
      field = "algorithms." + name;
      return "must be an object of parameter: value";
    }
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
      algorithm->configure(config.context, resolved);
      staged.emplace(name, std::make_pair(std::move(resolved), std::move(algorithm)));
    } catch (const ParameterError& e) {
      field = "algorithms." + name + "." + e.name();
      return e.reason();
    } catch (const std::exception& e) {
      field = "algorithms." + name;
      return e.what();
    }
  }
  const std::string active = server.telemetry().algorithm.data();
  for (auto& [name, entry] : staged) {
    config.algorithm_parameters.insert_or_assign(name, std::move(entry.first));
    if (name == active) server.switch_algorithm(std::move(entry.second));
  }
  return "";
}

std::string metrics_text(CueingServer& server) {
  std::ostringstream m;
  const auto& c = server.counters();
  const Telemetry& t = server.telemetry();
  auto histogram = [&](const char* name, const char* help, const TimingHistogram<>& h,
                       std::initializer_list<double> buckets_us) {
    m << "# HELP " << name << ' ' << help << "\n# TYPE " << name << " histogram\n";
    for (double b : buckets_us) m << name << "_bucket{le=\"" << b * 1e-6 << "\"} " << h.count_below(b) << '\n';
    m << name << "_bucket{le=\"+Inf\"} " << h.count() << '\n' << name << "_count " << h.count() << '\n';
  };
  histogram("otolith_loop_period_seconds", "Control loop tick period.", server.period_histogram(),
            {9000, 9500, 9900, 10100, 10500, 11000, 12000, 15000, 20000});
  histogram("otolith_step_time_seconds", "Compute time of one control tick.", server.step_histogram(),
            {5, 10, 20, 50, 100, 200, 500, 1000, 2000, 5000});
  m << "# HELP otolith_input_samples_total Vehicle samples by outcome.\n# TYPE otolith_input_samples_total counter\n"
    << "otolith_input_samples_total{outcome=\"accepted\"} " << c.accepted_samples.load() << '\n'
    << "otolith_input_samples_total{outcome=\"rejected\"} " << c.rejected_samples.load() << '\n'
    << "otolith_input_samples_total{outcome=\"stale_sequence\"} " << c.stale_sequence.load() << '\n';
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
      path == "/uPlot.min.css") {
    if (!get) return not_allowed();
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
    std::unique_ptr<cueing::MotionCueingAlgorithm> algorithm;
    try {
      algorithm = make_configured_algorithm(server.config(), name);
    } catch (const std::exception& e) {
      return error_response(500, std::string("cannot configure '") + name + "': " + e.what(), req.version(), req.keep_alive());
    }
    if (!server.switch_algorithm(std::move(algorithm)))
      return error_response(503, "the control loop did not confirm the switch in time", req.version(), req.keep_alive());
    return json_response(200, {{"active", name}}, req);
  }
  if (path == "/api/config") {
    if (get) return json_response(200, config_json(server), req);
    if (method != http::verb::put) return not_allowed();
    const json body = json::parse(req.body(), nullptr, false);
    if (body.is_discarded()) return error_response(400, "the body is not valid JSON", req.version(), req.keep_alive());
    std::string field;
    const std::string error = apply_config(server, body, field);
    if (!error.empty()) return error_response(400, error, req.version(), req.keep_alive(), field);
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
    if (!get) return not_allowed();
    std::string rest = path.substr(std::string("/api/sessions/").size());
    const bool csv = rest.size() > 12 && rest.compare(rest.size() - 12, 12, "/samples.csv") == 0;
    if (csv) rest = rest.substr(0, rest.size() - 12);
    for (const auto& s : server.sessions()) {
      if (s.id != rest) continue;
      if (!csv) return json_response(200, session_json(s), req);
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

namespace otolith::server {

std::string reload_configuration(CueingServer& server) {
  ServerConfig fresh;
  try {
    fresh = load_config(server.config().source_file);
  } catch (const std::exception& e) {
    return e.what();
  }
  nlohmann::json body;
  for (const auto& [name, values] : fresh.algorithm_parameters) {
    for (const auto& [param, v] : values.all()) {
      if (!v.choice.empty()) body["algorithms"][name][param] = v.choice;
      else if (v.numbers.size() == 1 && cueing::make_algorithm(name)->parameter_specs().size() > 0) {
        bool is_vector = false;
        for (const auto& s : cueing::make_algorithm(name)->parameter_specs())
          if (s.name == param) is_vector = s.type == ParameterType::kVector;
        body["algorithms"][name][param] = is_vector ? nlohmann::json(v.numbers) : nlohmann::json(v.numbers[0]);
      } else {
        body["algorithms"][name][param] = v.numbers;
      }
    }
  }
  std::string field;
  const std::string error = api::apply_config(server, body, field);
  if (!error.empty()) return field + ": " + error;
  if (fresh.active_algorithm != std::string(server.telemetry().algorithm.data()))
    server.switch_algorithm(make_configured_algorithm(server.config(), fresh.active_algorithm));
  return "";
}

}  // namespace otolith::server

#include "server/http/views.hpp"

#include <cmath>
#include <cstdio>
#include <cstring>

#include "controllers/evaluation/evaluation.hpp"
#include "controllers/registry/algorithm_registry.hpp"
#include "server/config/config_file.hpp"
#include "server/realtime/clock.hpp"

namespace otolith::server::api {
using nlohmann::json;

namespace {
json vec(const Eigen::Vector3d& v) {
  return json::array({v.x(), v.y(), v.z()});
}
json vec6(const PlatformState::Vec6& v) {
  return json::array({v(0), v(1), v(2), v(3), v(4), v(5)});
}
json arr6(const std::array<double, 6>& a) {
  return json(a);
}
json leg_usage_json(const kinematics::LegUsage& u) {
  return {{"length", arr6(u.length)}, {"velocity", arr6(u.velocity)}, {"acceleration", arr6(u.acceleration)}};
}
json usage_json(const platform::Usage& u) {
  return {{"position", arr6(u.position)}, {"velocity", arr6(u.velocity)}, {"acceleration", arr6(u.acceleration)}};
}

// `otolith drive`s heard on dds.topics.drive_status (docs/guide/drive.md), one per protocol and port,
// newest status each; one silent for a minute is left out, one silent for a second is `stale`.
json drives_json(CueingServer& server, std::int64_t now) {
  json out = json::array();
  for (const ReceivedDriveStatus& r : server.drive_statuses()) {
    const double age_s = static_cast<double>(now - r.receive_ns) * 1e-9;
    if (age_s > 60.0) continue;
    const DriveStatusMessage& m = r.message;
    auto text = [](const auto& chars) { return std::string(chars.data(), strnlen(chars.data(), chars.size())); };
    out.push_back({{"protocol", text(m.protocol)},
                   {"port", text(m.port)},
                   {"state", text(m.state)},
                   {"rate_hz", m.rate_hz},
                   {"measured_rate_hz", m.measured_rate_hz},
                   {"frames_sent", m.frames_sent},
                   {"frames_dropped", m.frames_dropped},
                   {"write_errors", m.write_errors},
                   {"holds", m.holds},
                   {"parks", m.parks},
                   {"last_hold_reason", text(m.last_hold_reason)},
                   {"last_error", text(m.last_error)},
                   {"link_up", m.link_up},
                   {"values", std::vector<double>(m.values.begin(), m.values.end())},
                   {"latency_p50_us", m.latency_p50_us},
                   {"latency_p99_us", m.latency_p99_us},
                   {"age_s", age_s},
                   {"stale", age_s > 1.0}});
  }
  return out;
}
}  // namespace

json parameter_json(const ParameterSpec& spec, const ParameterValue& value) {
  json p;
  p["name"] = spec.name;
  switch (spec.type) {
    case ParameterType::kNumber:
      p["type"] = "number";
      break;
    case ParameterType::kInteger:
      p["type"] = "integer";
      break;
    case ParameterType::kBoolean:
      p["type"] = "boolean";
      break;
    case ParameterType::kVector:
      p["type"] = "vector";
      break;
    case ParameterType::kChoice:
      p["type"] = "choice";
      break;
  }
  if (spec.type == ParameterType::kChoice) {
    p["value"] = value.choice;
    p["default"] = spec.default_choice;
    p["choices"] = spec.choices;
  } else if (spec.type == ParameterType::kVector) {
    p["value"] = value.numbers;
    p["default"] = spec.default_value;
    p["elements"] = spec.elements;
    if (!spec.old_order.empty()) p["old_order"] = spec.old_order;  // written by name in YAML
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
ParameterValue parameter_from_json(const ParameterSpec& spec, const json& v) {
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
    if (!v.is_string())
      throw ParameterError(spec.name, "must be a string (or, for a choice that is a number, an integer)");
    out.choice = v.get<std::string>();
  } else if (spec.type == ParameterType::kVector) {
    if (!v.is_array()) throw ParameterError(spec.name, "must be a list of numbers");
    for (const auto& x : v) out.numbers.push_back(number(x));
  } else {
    out.numbers.push_back(number(v));
  }
  return out;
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

json backups_json(const std::string& file) {
  json list = json::array();
  for (const auto& b : config_backups(file))
    list.push_back({{"name", b.name}, {"time", b.time_utc}, {"bytes", b.bytes}});
  return {{"file", file}, {"backups", list}, {"kept", kConfigBackupsKept}};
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
  j["command"] = {{"pose", vec6(t.command.pose)},
                  {"velocity", vec6(t.command.velocity)},
                  {"acceleration", vec6(t.command.acceleration)}};
  j["usage"] = usage_json(t.usage);
  j["peak_usage"] = usage_json(t.peak_usage);
  // Legs (docs/reference/kinematics.md#usage-figures): the command per leg [m, m/s, m/s^2] and its usage (1 = at the
  // limit; length: |l − l_mid| / half stroke).
  j["legs"] = {{"length", vec6(t.legs.length)},
               {"velocity", vec6(t.legs.velocity)},
               {"acceleration", vec6(t.legs.acceleration)},
               {"usage", leg_usage_json(t.leg_usage)},
               {"peak_usage", leg_usage_json(t.peak_leg_usage)}};
  j["limiter_active"] = t.limiter_active;
  j["switching"] = t.blending;
  j["input"] = {
      {"age_s", t.input_age_s}, {"rate_hz", rate_hz}, {"rejected", server.counters().rejected_samples.load()}};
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
    // Who may replace the followed publisher, whether it is live, and the last time one did
    // (dds.publisher_takeover, docs/guide/dashboard.md "Input"): a takeover is never silent.
    in["takeover_policy"] = publisher_takeover_name(server.config().dds.publisher_takeover);
    in["followed_live"] =
        c.publisher_takeovers.load() > 0 &&
        static_cast<double>(now - c.followed_heard_ns.load()) * 1e-9 <= server.config().loop.input_timeout_s;
    if (const std::int64_t at = c.takeover_ns.load(); at != 0)
      in["last_takeover"] = {{"from", hex(c.takeover_from.load())},
                             {"to", hex(c.followed_publication.load())},
                             {"by", c.takeover_by_operator.load() ? "operator" : "policy"},
                             {"age_s", static_cast<double>(now - at) * 1e-9}};
    else
      in["last_takeover"] = nullptr;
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
                 {"period_jitter_p99_us",
                  std::max(std::abs(period.quantile(0.99) - nominal_us), std::abs(period.quantile(0.01) - nominal_us))},
                 {"period_max_us", period.max()},
                 {"period_over_1s", period.overflow()},
                 {"step_max_us", server.step_histogram().max()},
                 {"overruns", server.counters().overruns.load()}};
  j["loop_rate_hz"] = server.config().loop.rate_hz;
  j["drives"] = drives_json(server, now);
  {  // what the reference follows (docs/design/prediction.md); null for an algorithm that does not predict
    const auto& c = server.counters();
    json p;
    if (t.predicts) {
      p["source"] = prediction::predictor_name(t.predictor);
      p["weights"] = {{"preview", t.preview_weight}, {"route", t.route_weight}, {"pedals", t.pedal_weight}};
      p["route_confidence"] = t.route_confidence;
      p["preview"] = prediction::preview_verdict_name(t.preview);
    }
    p["driver_input"] = t.driver_input_fresh;
    p["route_laps"] = server.config().context.route ? server.config().context.route->laps.size() : 0;
    p["received"] = {{"previews", c.previews_accepted.load()},
                     {"previews_refused", c.previews_refused.load()},
                     {"driver_inputs", c.driver_inputs_accepted.load()},
                     {"driver_inputs_refused", c.driver_inputs_refused.load()}};
    j["prediction"] = p;
  }
  j["notes_revision"] = server.notes_revision();    // grows with every marker or note: refetch them
  j["config_revision"] = server.config_revision();  // grows with every parameter change: refetch GET /api/config
  j["stopping"] = server.shutdown_requested();      // parking to exit (SIGTERM): not stale input
  return j;
}

json config_json(CueingServer& server) {
  const ServerConfig& c = server.config();
  json j;
  j["source_file"] = c.source_file;
  j["undo_depth"] = server.config_undo().size();  // run-time changes POST /api/config/undo can take back
  j["revision"] = server.config_revision();       // the stream's config_revision when this was read
  {  // the perception thresholds of the felt channels (the false-cue rule, the felt score)
    json f = json::array(), w = json::array();
    for (std::size_t ch = 0; ch < 3; ++ch) f.push_back(evaluation::channel_threshold(c.context.vestibular, ch));
    for (std::size_t ch = 3; ch < 6; ++ch) w.push_back(evaluation::channel_threshold(c.context.vestibular, ch));
    j["perception"] = {{"specific_force_m_s2", f}, {"angular_velocity_rad_s", w}};
  }
  j["algorithm"] = std::string(server.telemetry().algorithm.data());
  j["loop"] = {{"rate_hz", c.loop.rate_hz},
               {"input_timeout_s", c.loop.input_timeout_s},
               {"park_timeout_s", c.loop.park_timeout_s}};
  {  // dashboard.alerts: the rules every page evaluates on the stream
    json alerts = json::array();
    for (const auto& a : c.dashboard_alerts) {
      json rule = {{"name", a.name}, {"signal", a.signal}, {"for_s", a.for_s}};
      rule[a.above ? "above" : "below"] = a.value;
      alerts.push_back(rule);
    }
    j["alerts"] = alerts;
  }
  j["engage"] = {{"auto_engage", c.engine.auto_engage},
                 {"engage_time_s", c.engine.engage_time_s},
                 {"switch_blend_s", c.switch_blend_s}};
  for (std::size_t i = 0; i < kDofCount; ++i) {
    const auto& l = c.context.limits.dof[i];
    j["limits"][kDofNames[i]] = {
        {"min", l.position_min}, {"max", l.position_max}, {"velocity", l.velocity}, {"acceleration", l.acceleration}};
  }
  {  // the hexapod of platform.kinematics (docs/reference/kinematics.md), for the dashboard's 3-D view
    const auto& h = c.context.hexapod;
    json base = json::array(), top = json::array();
    for (std::size_t i = 0; i < kinematics::kLegCount; ++i) {
      base.push_back(vec(h.base_joints_m[i]));
      top.push_back(vec(h.platform_joints_m[i]));
    }
    j["kinematics"] = {{"base_joints_m", base},
                       {"platform_joints_m", top},
                       {"base_to_platform_m", vec(h.base_to_platform_m)},
                       {"actuator",
                        {{"min_length_m", h.actuator.min_length_m},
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
    list.push_back(
        {{"name", "defaults"}, {"description", "every parameter at its built-in default"}, {"values", defaults}});
    if (in_file) {
      json values = json::object();
      const auto& file_values = in_file->algorithm_parameters.at(name).all();
      for (const auto& spec : algorithm->parameter_specs())
        values[spec.name] = parameter_json(spec, file_values.at(spec.name))["value"];
      list.push_back({{"name", "file"},
                      {"description", "the values of " + c.source_file + " as it is on disk now"},
                      {"values", values}});
    } else if (!file_error.empty()) {
      list.push_back({{"name", "file"},
                      {"description", "the configuration file does not load: " + file_error},
                      {"values", json::object()},
                      {"error", file_error}});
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

}  // namespace otolith::server::api

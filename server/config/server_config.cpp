#include "server/config/server_config.hpp"

#include "server/files/directory.hpp"

#include <arpa/inet.h>
#include <yaml-cpp/yaml.h>

#include <boost/asio/ip/address.hpp>
#include <cctype>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <set>
#include <sstream>
#include <vector>

#include "controllers/core/text_input.hpp"
#include "controllers/platform/safety_limiter.hpp"
#include "controllers/registry/algorithm_registry.hpp"
#include "server/config/server_settings.hpp"
#include "server/config/yaml_reader.hpp"

namespace otolith::server {
namespace {

using Reader = YamlReader;

// Reads the declared settings of `section` (server_settings.hpp) that `map` gives.
void read_settings(const Reader& r, const YAML::Node& map, const std::string& section, ServerConfig& c) {
  for (const ServerSetting* s : settings_of(section)) {
    const std::string key = s->spec.name.substr(section.size() + 1);
    const YAML::Node n = map[key];
    if (!n) continue;
    const ParameterSpec& spec = s->spec;
    const double max = s->max_given ? s->max_given(c) : spec.max;
    ParameterValue v;
    switch (spec.type) {
      case ParameterType::kNumber:
        v.numbers = {r.number(map, section, key, 0.0, spec.min, max, spec.unit)};
        break;
      case ParameterType::kInteger:
        v.numbers = {
            static_cast<double>(r.integer(map, section, key, 0, static_cast<int>(spec.min), static_cast<int>(max)))};
        break;
      case ParameterType::kBoolean:
        v.numbers = {r.boolean(map, section, key, false) ? 1.0 : 0.0};
        break;
      case ParameterType::kVector: {
        const Vec3 x = r.vec3(map, section, key, Vec3::Zero(), spec.max);
        v.numbers = {x.x(), x.y(), x.z()};
        break;
      }
      case ParameterType::kChoice: {
        v.choice = r.text(map, section, key, "");
        if (std::find(spec.choices.begin(), spec.choices.end(), v.choice) == spec.choices.end()) {
          std::string list;
          for (std::size_t i = 0; i < spec.choices.size(); ++i)
            list += (i == 0 ? "" : i + 1 == spec.choices.size() ? " or " : ", ") + spec.choices[i];
          r.fail(n, spec.name, "must be " + list + " (got " + v.choice + ")");
        }
        break;
      }
    }
    s->set(c, v);
  }
}

// A section of the file: checks `map` has only the section's declared settings and `others`
// (sub-sections, strings, lists) and reads the settings; false if the section is absent.
bool read_section(const Reader& r, const YAML::Node& map, const std::string& section, ServerConfig& c,
                  std::vector<std::string> others = {}) {
  std::vector<std::string> known;
  for (const ServerSetting* s : settings_of(section)) known.push_back(s->spec.name.substr(section.size() + 1));
  known.insert(known.end(), others.begin(), others.end());
  if (!r.section(map, section, known)) return false;
  read_settings(r, map, section, c);
  return true;
}

void read_limits(const Reader& r, const YAML::Node& node, ServerConfig& c) {
  const std::string path = "platform.limits";
  if (!r.section(node, path, {"x", "y", "z", "roll", "pitch", "yaw"})) return;
  for (const char* dof : kDofNames) read_section(r, node[dof], path + "." + dof, c);
}

// platform.kinematics (docs/reference/kinematics.md): joints, neutral, actuator; then
// kinematics::validate.
void read_kinematics(const Reader& r, const YAML::Node& node, ServerConfig& c) {
  const std::string path = "platform.kinematics";
  kinematics::HexapodGeometry& g = c.context.hexapod;
  if (!read_section(r, node, path, c, {"base_joints_m", "platform_joints_m", "actuator"})) return;
  auto joints = [&](const char* key, std::array<Vec3, kinematics::kLegCount>& out) {
    const YAML::Node n = node[key];
    if (!n) return;
    const std::string field = path + "." + key;
    if (!n.IsSequence() || n.size() != kinematics::kLegCount)
      r.fail(n, field, "must be a list of 6 joints, each [x, y, z] in metres");
    for (std::size_t i = 0; i < kinematics::kLegCount; ++i) {
      const YAML::Node j = n[i];
      const std::string f = field + "[" + std::to_string(i) + "]";
      if (!j.IsSequence() || j.size() != 3) r.fail(j, f, "must be [x, y, z] in metres");
      for (std::size_t k = 0; k < 3; ++k) {
        double v = 0.0;
        if (!j[k].IsScalar() || !YAML::convert<double>::decode(j[k], v) || !std::isfinite(v) || std::abs(v) > 10.0)
          r.fail(j[k], f, "element " + std::to_string(k) + " must be a finite number within ±10 m");
        out[i](static_cast<Eigen::Index>(k)) = v;
      }
    }
  };
  joints("base_joints_m", g.base_joints_m);
  joints("platform_joints_m", g.platform_joints_m);
  const YAML::Node act = node["actuator"];
  const std::string ap = path + ".actuator";
  read_section(r, act, ap, c);
  try {
    kinematics::validate(g);
  } catch (const std::invalid_argument& e) {
    // Point at the offending element where the message names one.
    const std::string what = e.what();
    YAML::Node at = node;
    for (const char* key : {"base_joints_m", "platform_joints_m"}) {
      const std::string prefix = path + "." + key + "[";
      if (what.rfind(prefix, 0) == 0 && node[key]) at = node[key][std::stoul(what.substr(prefix.size()))];
    }
    if (what.rfind(ap + ".", 0) == 0 && act) {
      const std::string key = what.substr(ap.size() + 1, what.find(':') - ap.size() - 1);
      if (act[key]) at = act[key];
    }
    const auto colon = what.find(": ");
    r.fail(at, colon == std::string::npos ? path : what.substr(0, colon),
           colon == std::string::npos ? what : what.substr(colon + 2));
  }
}

void read_vestibular(const Reader& r, const YAML::Node& node, ServerConfig& c) {
  if (!r.section(node, "vestibular", {"canals", "otoliths"})) return;
  if (r.section(node["canals"], "vestibular.canals", {"roll", "pitch", "yaw"}))
    for (const char* axis : {"roll", "pitch", "yaw"})
      read_section(r, node["canals"][axis], std::string("vestibular.canals.") + axis, c);
  if (r.section(node["otoliths"], "vestibular.otoliths", {"x", "y", "z"}))
    for (const char* axis : {"x", "y", "z"})
      read_section(r, node["otoliths"][axis], std::string("vestibular.otoliths.") + axis, c);
}

ParameterValue parameter_value(const Reader& r, const YAML::Node& n, const std::string& field,
                               const ParameterSpec& spec) {
  ParameterValue v;
  auto scalar = [&](const YAML::Node& s) {
    if (spec.type == ParameterType::kBoolean) {
      bool b = false;
      if (!s.IsScalar() || !YAML::convert<bool>::decode(s, b)) r.fail(s, field, "must be true or false");
      return b ? 1.0 : 0.0;
    }
    double d = 0.0;
    if (!s.IsScalar() || !YAML::convert<double>::decode(s, d)) r.fail(s, field, "must be a number");
    return d;
  };
  switch (spec.type) {
    case ParameterType::kChoice:
      if (!n.IsScalar()) r.fail(n, field, "must be a string");
      v.choice = n.as<std::string>();
      break;
    case ParameterType::kVector:
      // A mapping by element names ({roll: 3.0, pitch: 3.6}) or a list in the elements' order; a
      // list that could be in a vector's old order as well is refused (ParameterSpec::old_order).
      try {
        if (n.IsMap() && spec.size != 0) {
          r.unique_keys(n, field);
          std::vector<std::pair<std::string, double>> named;
          for (const auto& kv : n) named.emplace_back(kv.first.as<std::string>(), scalar(kv.second));
          v.numbers = values_by_name(spec, named);
          break;
        }
        if (!n.IsSequence()) {
          std::string form;
          for (const auto& e : spec.elements) form += (form.empty() ? "" : ", ") + e + ": …";
          r.fail(n, field,
                 spec.size == 0
                     ? "must be a list of numbers"
                     : "must be a list of " + std::to_string(spec.size) + " numbers or a mapping {" + form + "}");
        }
        for (const auto& e : n) v.numbers.push_back(scalar(e));
        check_list_order(spec, v.numbers);
      } catch (const ParameterError& e) {
        r.fail(n, field, e.reason());
      }
      break;
    default:
      v.numbers.push_back(scalar(n));
  }
  return v;
}

void read_algorithms(const Reader& r, const YAML::Node& root, ServerConfig& config) {
  const YAML::Node active = root["algorithm"];
  config.active_algorithm = r.text(root, "", "algorithm", config.active_algorithm);
  const auto& names = cueing::algorithm_names();
  bool known = false;
  for (const auto& n : names) known = known || n == config.active_algorithm;
  if (!known) {
    std::string list;
    for (const auto& n : names) list += (list.empty() ? "" : ", ") + n;
    r.fail(active, "algorithm", "unknown algorithm '" + config.active_algorithm + "' (known: " + list + ")");
  }
  const YAML::Node section = root["algorithms"];
  r.section(section, "algorithms", names);
  for (const auto& name : names) {
    auto algorithm = cueing::make_algorithm(name);
    const auto& specs = algorithm->parameter_specs();
    const std::string path = "algorithms." + name;
    const YAML::Node node = section ? section[name] : YAML::Node();
    std::map<std::string, ParameterValue> overrides;
    std::map<std::string, YAML::Node> marks;
    if (node && !node.IsNull()) {
      if (!node.IsMap()) r.fail(node, path, "must be a mapping");
      r.unique_keys(node, path);
      for (const auto& kv : node) {
        const std::string key = kv.first.as<std::string>();
        const ParameterSpec* spec = nullptr;
        for (const auto& s : specs)
          if (s.name == key) spec = &s;
        if (spec == nullptr) {
          std::string list;
          for (const auto& s : specs) list += (list.empty() ? "" : ", ") + s.name;
          r.fail(kv.first, path + "." + key, "unknown parameter (known: " + list + ")");
        }
        overrides[key] = parameter_value(r, kv.second, path + "." + key, *spec);
        marks[key] = kv.second;
      }
    }
    try {
      ParameterValues values = ParameterValues::resolve(specs, overrides);
      algorithm->configure(config.context, values);
      config.algorithm_parameters.emplace(name, std::move(values));
    } catch (const ParameterError& e) {
      const auto it = marks.find(e.name());
      r.fail(it != marks.end() ? it->second : (node ? node : root), path + "." + e.name(), e.reason());
    } catch (const std::exception& e) {
      r.fail(node ? node : root, path, e.what());
    }
  }
}

// A list of strings, each checked by `check` ("" = fine, else the reason); lowercased.
std::vector<std::string> string_list(const Reader& r, const YAML::Node& map, const std::string& field,
                                     const std::function<const char*(const std::string&)>& check) {
  const std::string key = field.substr(field.rfind('.') + 1);
  const YAML::Node n = map[key];
  std::vector<std::string> out;
  if (!n || n.IsNull()) return out;
  if (!n.IsSequence()) r.fail(n, field, "must be a list of strings");
  for (const auto& e : n) {
    if (!e.IsScalar()) r.fail(e, field, "must be a list of strings");
    std::string v = e.as<std::string>();
    for (auto& ch : v) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    const std::string reason = check(v);
    if (!reason.empty()) r.fail(e, field, "'" + e.as<std::string>() + "' " + reason);
    out.push_back(v);
  }
  return out;
}

void parse_ros2(const YAML::Node& n, const Reader& r, ServerConfig& c) {
  const std::string path = "dds.ros2";
  Ros2Settings& s = c.dds.ros2;
  if (!read_section(r, n, path, c,
                    {"imu_topic", "odometry_topic", "pose_topic", "twist_topic", "joint_state_topic", "frame_id"}))
    return;
  const auto topic = [&](const char* key, std::string& value, bool may_be_empty) {
    value = r.text(n, path, key, value);
    if (value.empty() && may_be_empty) return;
    const std::string error = ros2_topic_name_error(value);
    if (!error.empty()) r.fail(n[key] ? n[key] : n, path + "." + key, error);
  };
  topic("imu_topic", s.imu_topic, false);
  topic("odometry_topic", s.odometry_topic, true);
  topic("pose_topic", s.pose_topic, false);
  topic("twist_topic", s.twist_topic, false);
  topic("joint_state_topic", s.joint_state_topic, false);
  s.frame_id = r.text(n, path, "frame_id", s.frame_id);
  if (s.frame_id.empty() || s.frame_id.size() > 256 ||
      s.frame_id.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_/") !=
          std::string::npos)
    r.fail(n["frame_id"] ? n["frame_id"] : n, path + ".frame_id",
           "must be 1..256 characters of letters, digits, '_' and '/'");
  // Five topics of four types: a name used twice cannot work.
  const std::pair<const char*, const std::string*> names[] = {{"imu_topic", &s.imu_topic},
                                                              {"odometry_topic", &s.odometry_topic},
                                                              {"pose_topic", &s.pose_topic},
                                                              {"twist_topic", &s.twist_topic},
                                                              {"joint_state_topic", &s.joint_state_topic}};
  for (std::size_t i = 0; i < std::size(names); ++i)
    for (std::size_t j = 0; j < i; ++j)
      if (!names[i].second->empty() && *names[i].second == *names[j].second)
        r.fail(n[names[i].first] ? n[names[i].first] : n, path + "." + names[i].first,
               std::string("must differ from ") + path + "." + names[j].first);
}

ServerConfig parse(const YAML::Node& root, const Reader& r, const std::string& base_dir) {
  ServerConfig c;
  c.source_file = r.file();
  if (!root || root.IsNull()) {
    // An empty file is the defaults; still validate the algorithms.
  } else if (!root.IsMap()) {
    r.fail(root, "(top level)", "must be a mapping");
  }
  // `drive:` belongs to `otolith drive` (server/drive/drive_config.cpp parses and checks it); the
  // server accepts the file that carries it and leaves the section alone.
  r.section(root, "",
            {"dds", "loop", "engage", "http", "dashboard", "platform", "vehicle", "vestibular", "algorithm",
             "algorithms", "drive"});

  const YAML::Node dds = root["dds"];
  if (read_section(r, dds, "dds", c, {"profile_file", "profile", "topics", "ros2"})) {
    parse_ros2(dds["ros2"], r, c);
    c.dds.profile_file = r.text(dds, "dds", "profile_file", c.dds.profile_file);
    c.dds.profile = r.text(dds, "dds", "profile", c.dds.profile);
    const YAML::Node t = dds["topics"];
    if (r.section(t, "dds.topics",
                  {"vehicle_state", "platform_command", "cueing_status", "actuator_command", "drive_status",
                   "vehicle_preview", "driver_input"})) {
      c.dds.vehicle_state_topic = r.name(t, "dds.topics", "vehicle_state", c.dds.vehicle_state_topic);
      c.dds.platform_command_topic = r.name(t, "dds.topics", "platform_command", c.dds.platform_command_topic);
      c.dds.cueing_status_topic = r.name(t, "dds.topics", "cueing_status", c.dds.cueing_status_topic);
      // Three topics of three types: one name for two of them cannot work.
      if (c.dds.platform_command_topic == c.dds.vehicle_state_topic)
        r.fail(t["platform_command"] ? t["platform_command"] : t, "dds.topics.platform_command",
               "must differ from dds.topics.vehicle_state");
      if (c.dds.cueing_status_topic == c.dds.vehicle_state_topic ||
          c.dds.cueing_status_topic == c.dds.platform_command_topic)
        r.fail(t["cueing_status"] ? t["cueing_status"] : t, "dds.topics.cueing_status",
               "must differ from the other two topics");
      c.dds.actuator_command_topic = r.name(t, "dds.topics", "actuator_command", c.dds.actuator_command_topic);
      if (c.dds.actuator_command_topic == c.dds.vehicle_state_topic ||
          c.dds.actuator_command_topic == c.dds.platform_command_topic ||
          c.dds.actuator_command_topic == c.dds.cueing_status_topic)
        r.fail(t["actuator_command"] ? t["actuator_command"] : t, "dds.topics.actuator_command",
               "must differ from the other three topics");
      c.dds.drive_status_topic = r.name(t, "dds.topics", "drive_status", c.dds.drive_status_topic);
      for (const std::string* other : {&c.dds.vehicle_state_topic, &c.dds.platform_command_topic,
                                       &c.dds.cueing_status_topic, &c.dds.actuator_command_topic})
        if (c.dds.drive_status_topic == *other)
          r.fail(t["drive_status"] ? t["drive_status"] : t, "dds.topics.drive_status",
                 "must differ from the other four topics");
      // The prediction inputs (docs/reference/dds.md#prediction-inputs): topics of their own types too.
      c.dds.vehicle_preview_topic = r.name(t, "dds.topics", "vehicle_preview", c.dds.vehicle_preview_topic);
      c.dds.driver_input_topic = r.name(t, "dds.topics", "driver_input", c.dds.driver_input_topic);
      for (const char* key : {"vehicle_preview", "driver_input"}) {
        const std::string& name =
            std::string(key) == "vehicle_preview" ? c.dds.vehicle_preview_topic : c.dds.driver_input_topic;
        const std::string& other =
            std::string(key) == "vehicle_preview" ? c.dds.driver_input_topic : c.dds.vehicle_preview_topic;
        if (name == c.dds.vehicle_state_topic || name == c.dds.platform_command_topic ||
            name == c.dds.cueing_status_topic || name == c.dds.actuator_command_topic ||
            name == c.dds.drive_status_topic || name == other)
          r.fail(t[key] ? t[key] : t, std::string("dds.topics.") + key, "must differ from the other six topics");
      }
    }
    if (!c.dds.profile_file.empty()) {
      std::filesystem::path p(c.dds.profile_file);
      if (p.is_relative()) p = std::filesystem::path(base_dir) / p;
      if (!std::filesystem::exists(p)) r.fail(dds["profile_file"], "dds.profile_file", "no such file: " + p.string());
      c.dds.profile_file = p.lexically_normal().string();
      if (c.dds.profile.empty()) r.fail(dds, "dds.profile", "must name the participant profile in profile_file");
    }
  }

  const YAML::Node loop = root["loop"];
  read_section(r, loop, "loop", c);
  c.context.sample_time_s = 1.0 / c.loop.rate_hz;

  const YAML::Node engage = root["engage"];
  // The oscillation watchdog's energy bound (controllers/supervisor/cueing_engine.hpp): the
  // rotations' mean kinetic energy over the window, a fraction of full speed's.
  if (read_section(r, engage, "engage", c, {"neutral_return", "oscillation_watchdog"})) {
    read_section(r, engage["neutral_return"], "engage.neutral_return", c);
    read_section(r, engage["oscillation_watchdog"], "engage.oscillation_watchdog", c);
  }

  const YAML::Node dashboard = root["dashboard"];
  if (r.section(dashboard, "dashboard", {"alerts"})) {
    const YAML::Node alerts = dashboard["alerts"];
    if (alerts && !alerts.IsNull() && !alerts.IsSequence())
      r.fail(alerts, "dashboard.alerts", "must be a list of rules");
    for (std::size_t i = 0; alerts && alerts.IsSequence() && i < alerts.size(); ++i) {
      const YAML::Node a = alerts[i];
      const std::string p = "dashboard.alerts[" + std::to_string(i) + "]";
      if (!a.IsMap()) r.fail(a, p, "must be a mapping {signal, above or below, for_s, name}");
      r.section(a, p, {"name", "signal", "above", "below", "for_s"});
      DashboardAlert rule;
      rule.signal = r.name(a, p, "signal", "");
      for (const char ch : rule.signal)
        if (!(std::isalnum(static_cast<unsigned char>(ch)) || ch == '_' || ch == '.' || ch == '[' || ch == ']'))
          r.fail(a["signal"], p + ".signal",
                 "must be a path of the stream frame, e.g. timing.period_jitter_p99_us or usage.position[4]");
      if (static_cast<bool>(a["above"]) == static_cast<bool>(a["below"]))
        r.fail(a, p, "needs exactly one of above and below");
      rule.above = static_cast<bool>(a["above"]);
      rule.value = r.number(a, p, rule.above ? "above" : "below", 0.0, -1e12, 1e12);
      rule.for_s = r.number(a, p, "for_s", 0.0, 0.0, 3600.0, "s");
      rule.name = r.text(a, p, "name", rule.signal + (rule.above ? " > " : " < ") + format_number(rule.value));
      c.dashboard_alerts.push_back(rule);
    }
  }

  const YAML::Node http = root["http"];
  if (read_section(r, http, "http", c, {"listen", "token", "sessions_dir", "allowed_origins", "allowed_hosts"})) {
    c.http.listen = r.text(http, "http", "listen", c.http.listen);
    c.http.token = r.text(http, "http", "token", c.http.token);
    c.http.sessions_dir = r.name(http, "http", "sessions_dir", c.http.sessions_dir);
    ListenAddress address;
    if (const std::string why = parse_listen_address(c.http.listen, address); !why.empty())
      r.fail(http["listen"], "http.listen", why);
    c.http.allowed_origins = string_list(r, http, "http.allowed_origins", [](const std::string& o) {
      const auto scheme = o.find("://");
      if (o.rfind("http://", 0) != 0 && o.rfind("https://", 0) != 0) return "must start with http:// or https://";
      if (o.size() == scheme + 3 || o.find('/', scheme + 3) != std::string::npos)
        return "must be SCHEME://HOST[:PORT] (no path, no trailing slash)";
      return "";
    });
    c.http.allowed_hosts = string_list(r, http, "http.allowed_hosts", [](const std::string& h) {
      if (h.empty() || h.find_first_of("/ @") != std::string::npos) return "must be a host name, optionally :PORT";
      return "";
    });
    if (!c.http.listen.empty() && c.http.token.empty() && !c.http.allow_unauthenticated &&
        !loopback_listen(c.http.listen))
      r.fail(http["listen"], "http.token",
             "http.listen " + c.http.listen +
                 " is reachable from the network: set http.token (or http.allow_unauthenticated: true)");
  }

  const YAML::Node platform = root["platform"];
  if (read_section(r, platform, "platform", c, {"limits", "safety_limiter", "kinematics"})) {
    read_limits(r, platform["limits"], c);
    read_kinematics(r, platform["kinematics"], c);
    read_section(r, platform["safety_limiter"], "platform.safety_limiter", c);
    // The legs alone (the box no longer bounds the command): the leg-space limiter needs room
    // around neutral before its conditioning guard (safety_limiter.hpp).
    if (c.context.workspace == platform::WorkspaceMode::kActuators) try {
        platform::validate_leg_space(c.context.hexapod);
      } catch (const std::invalid_argument& e) {
        r.fail(platform["workspace"], "platform.workspace", e.what());
      }
  }

  read_section(r, root["vehicle"], "vehicle", c);
  read_vestibular(r, root["vestibular"], c);
  read_algorithms(r, root, c);
  return c;
}
}  // namespace

ConfigError::ConfigError(const std::string& file, int line, int column, const std::string& field,
                         const std::string& reason)
    : std::runtime_error(
          printable(file + ":" + std::to_string(line) + ":" + std::to_string(column) + ": " + field + ": " + reason)),
      field_(field),
      line_(line) {}

bool loopback_listen(const std::string& listen) {
  const auto colon = listen.rfind(':');
  std::string host = listen.substr(0, colon == std::string::npos ? listen.size() : colon);
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']') host = host.substr(1, host.size() - 2);
  if (host == "localhost") return true;
  boost::system::error_code ec;
  const auto address = boost::asio::ip::make_address(host, ec);
  return !ec && address.is_loopback();
}

std::string parse_listen_address(const std::string& text, ListenAddress& out) {
  if (text.empty()) return "";  // disabled
  const std::string form = "must be HOST:PORT, e.g. 127.0.0.1:8080 or [::1]:8080 (or \"\" to disable)";
  const auto colon = text.rfind(':');
  if (colon == std::string::npos || text.back() == ']') return form;
  std::string host = text.substr(0, colon);
  const std::string port = text.substr(colon + 1);
  if (port.empty() || port.size() > 5 || port.find_first_not_of("0123456789") != std::string::npos)
    return "the port '" + port + "' must be an integer in 1..65535";
  const long number = std::stol(port);
  if (number < 1 || number > 65535) return "the port " + port + " must be in 1..65535";
  if (host.empty()) return "the host is missing: " + form;
  unsigned char buffer[16];
  if (host.front() == '[') {
    if (host.size() < 3 || host.back() != ']') return "'" + host + "' " + form;
    host = host.substr(1, host.size() - 2);
    if (inet_pton(AF_INET6, host.c_str(), buffer) != 1) return "'" + host + "' is not an IPv6 address";
  } else if (host != "localhost" && inet_pton(AF_INET, host.c_str(), buffer) != 1) {
    if (host.find(':') != std::string::npos && inet_pton(AF_INET6, host.c_str(), buffer) == 1)
      return "an IPv6 address needs brackets: [" + host + "]:" + port;
    return "the host '" + host + "' must be an IPv4 address, [IPv6 address] or localhost";
  }
  out.host = host;
  out.port = static_cast<unsigned short>(number);
  return "";
}

ServerConfig load_config_from_string(const std::string& text, const std::string& source_name,
                                     const std::string& base_dir) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::ParserException& e) {
    throw ConfigError(source_name, e.mark.line + 1, e.mark.column + 1, "(syntax)", e.msg);
  }
  try {
    return parse(root, Reader(source_name), base_dir);
  } catch (const YAML::Exception& e) {
    throw ConfigError(source_name, e.mark.line + 1, e.mark.column + 1, "(yaml)", e.msg);
  }
}

ServerConfig load_config(const std::string& path) {
  // Opened once, non-blocking, and checked on that descriptor: a FIFO would block the open, a
  // directory reads as an empty file, /dev/zero never ends (files/directory.hpp).
  std::string text;
  if (const std::string why = files::read_regular_file(path, kMaxConfigBytes, text); !why.empty())
    throw ConfigError(path, 0, 0, "(file)", why);
  return load_config_from_string(text, path, std::filesystem::absolute(path).parent_path().string());
}

ServerConfig default_config() {
  return parse(YAML::Node(), Reader("(defaults)"), std::filesystem::current_path().string());
}

std::unique_ptr<cueing::MotionCueingAlgorithm> make_configured_algorithm(const ServerConfig& config,
                                                                         const std::string& name) {
  auto algorithm = cueing::make_algorithm(name);
  const auto it = config.algorithm_parameters.find(name);
  if (!algorithm || it == config.algorithm_parameters.end())
    throw std::invalid_argument("unknown algorithm '" + name + "'");
  algorithm->configure(config.context, it->second);
  return algorithm;
}

const char* publisher_takeover_name(PublisherTakeover takeover) {
  switch (takeover) {
    case PublisherTakeover::kWhenParked:
      return "when_parked";
    case PublisherTakeover::kOperator:
      return "operator";
    case PublisherTakeover::kAfterSilence:
      return "after_silence";
  }
  return "when_parked";
}

const char* input_source_name(InputSource source) {
  return source == InputSource::kRos2Imu ? "ros2_imu" : "otolith";
}

// ROS 2's topic-name rules (design article "Topic and Service name mapping to DDS"), for the
// absolute, fully qualified names the configuration takes: '/' then tokens of [A-Za-z0-9_]
// separated by single '/', no token starting with a digit, no trailing '/', no "__".
std::string ros2_topic_name_error(const std::string& name) {
  if (name.empty() || name[0] != '/') return "must be an absolute ROS 2 topic name starting with '/' (e.g. /imu)";
  if (name.size() > 200) return "must be at most 200 characters";
  if (name.size() == 1 || name.back() == '/') return "must not end with '/'";
  bool token_start = true;
  for (std::size_t i = 1; i < name.size(); ++i) {
    const char ch = name[i];
    if (ch == '/') {
      if (token_start) return "must not contain \"//\"";
      token_start = true;
      continue;
    }
    const bool alpha = (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z');
    const bool digit = ch >= '0' && ch <= '9';
    if (!alpha && !digit && ch != '_') return "may contain only letters, digits, '_' and '/'";
    if (token_start && digit) return "a name segment must not start with a digit";
    if (ch == '_' && name[i - 1] == '_') return "must not contain \"__\"";
    token_start = false;
  }
  return "";
}

}  // namespace otolith::server

#include "server/config/server_config.hpp"

#include "server/files/directory.hpp"

#include <arpa/inet.h>
#include <yaml-cpp/yaml.h>

#include <boost/asio/ip/address.hpp>
#include <cctype>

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
#include "server/config/yaml_reader.hpp"

namespace otolith::server {
namespace {
constexpr double kDeg = 3.14159265358979323846 / 180.0;

using Reader = YamlReader;

void read_limits(const Reader& r, const YAML::Node& node, platform::WorkspaceLimits& limits) {
  const std::string path = "platform.limits";
  if (!r.section(node, path, {"x", "y", "z", "roll", "pitch", "yaw"})) return;
  for (std::size_t i = 0; i < kDofCount; ++i) {
    const std::string dof = kDofNames[i];
    const YAML::Node n = node[dof];
    const std::string p = path + "." + dof;
    platform::DofLimits& l = limits.dof[i];
    if (i < 3) {
      if (!r.section(n, p, {"min_m", "max_m", "velocity_m_s", "acceleration_m_s2"})) continue;
      l.position_min = r.number(n, p, "min_m", l.position_min, -5.0, -1e-6, "m");
      l.position_max = r.number(n, p, "max_m", l.position_max, 1e-6, 5.0, "m");
      l.velocity = r.number(n, p, "velocity_m_s", l.velocity, 1e-6, 10.0, "m/s");
      l.acceleration = r.number(n, p, "acceleration_m_s2", l.acceleration, 1e-6, 100.0, "m/s^2");
    } else {
      if (!r.section(n, p, {"min_deg", "max_deg", "velocity_deg_s", "acceleration_deg_s2"})) continue;
      l.position_min = kDeg * r.number(n, p, "min_deg", l.position_min / kDeg, -89.0, -1e-6, "deg");
      l.position_max = kDeg * r.number(n, p, "max_deg", l.position_max / kDeg, 1e-6, 89.0, "deg");
      l.velocity = kDeg * r.number(n, p, "velocity_deg_s", l.velocity / kDeg, 1e-6, 1000.0, "deg/s");
      l.acceleration = kDeg * r.number(n, p, "acceleration_deg_s2", l.acceleration / kDeg, 1e-6, 1e5, "deg/s^2");
    }
  }
}

// platform.kinematics (docs/reference/kinematics.md): joints, neutral, actuator; then
// kinematics::validate.
void read_kinematics(const Reader& r, const YAML::Node& node, kinematics::HexapodGeometry& g) {
  const std::string path = "platform.kinematics";
  if (!r.section(node, path, {"base_joints_m", "platform_joints_m", "base_to_platform_m", "actuator"})) return;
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
  g.base_to_platform_m = r.vec3(node, path, "base_to_platform_m", g.base_to_platform_m, 10.0);
  const YAML::Node act = node["actuator"];
  const std::string ap = path + ".actuator";
  if (r.section(act, ap, {"min_length_m", "max_length_m", "velocity_m_s", "acceleration_m_s2"})) {
    kinematics::ActuatorLimits& a = g.actuator;
    a.min_length_m = r.number(act, ap, "min_length_m", a.min_length_m, 1e-3, 20.0, "m");
    a.max_length_m = r.number(act, ap, "max_length_m", a.max_length_m, 1e-3, 20.0, "m");
    a.velocity_m_s = r.number(act, ap, "velocity_m_s", a.velocity_m_s, 1e-3, 20.0, "m/s");
    a.acceleration_m_s2 = r.number(act, ap, "acceleration_m_s2", a.acceleration_m_s2, 1e-3, 500.0, "m/s^2");
  }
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

void read_vestibular(const Reader& r, const YAML::Node& node, vestibular::VestibularParameters& v) {
  if (!r.section(node, "vestibular", {"canals", "otoliths"})) return;
  const YAML::Node canals = node["canals"];
  if (r.section(canals, "vestibular.canals", {"roll", "pitch", "yaw"})) {
    const char* axes[3] = {"roll", "pitch", "yaw"};
    for (std::size_t i = 0; i < 3; ++i) {
      const YAML::Node n = canals[axes[i]];
      const std::string p = std::string("vestibular.canals.") + axes[i];
      if (!r.section(n, p, {"t_long_s", "t_short_s", "t_adapt_s", "threshold_deg_s"})) continue;
      auto& c = v.canal[i];
      c.t_long_s = r.number(n, p, "t_long_s", c.t_long_s, 1e-3, 1e3, "s");
      c.t_short_s = r.number(n, p, "t_short_s", c.t_short_s, 1e-3, 1e3, "s");
      c.t_adapt_s = r.number(n, p, "t_adapt_s", c.t_adapt_s, 1e-3, 1e3, "s");
      c.threshold_rad_s = kDeg * r.number(n, p, "threshold_deg_s", c.threshold_rad_s / kDeg, 0.0, 90.0, "deg/s");
    }
  }
  const YAML::Node otoliths = node["otoliths"];
  if (r.section(otoliths, "vestibular.otoliths", {"x", "y", "z"})) {
    const char* axes[3] = {"x", "y", "z"};
    for (std::size_t i = 0; i < 3; ++i) {
      const YAML::Node n = otoliths[axes[i]];
      const std::string p = std::string("vestibular.otoliths.") + axes[i];
      if (!r.section(n, p, {"tau_long_s", "tau_short_s", "tau_adapt_s", "gain", "threshold_m_s2"})) continue;
      auto& o = v.otolith[i];
      o.tau_long_s = r.number(n, p, "tau_long_s", o.tau_long_s, 1e-3, 1e3, "s");
      o.tau_short_s = r.number(n, p, "tau_short_s", o.tau_short_s, 1e-3, 1e3, "s");
      o.tau_adapt_s = r.number(n, p, "tau_adapt_s", o.tau_adapt_s, 1e-3, 1e3, "s");
      o.gain = r.number(n, p, "gain", o.gain, 1e-3, 100.0, "-");
      o.threshold_m_s2 = r.number(n, p, "threshold_m_s2", o.threshold_m_s2, 0.0, 10.0, "m/s^2");
    }
  }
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

void parse_ros2(const YAML::Node& n, const Reader& r, Ros2Settings& s) {
  const std::string path = "dds.ros2";
  if (!r.section(n, path,
                 {"imu_topic", "odometry_topic", "angular_acceleration_filter_s", "publish", "pose_topic",
                  "twist_topic", "joint_state_topic", "frame_id"}))
    return;
  const auto topic = [&](const char* key, std::string& value, bool may_be_empty) {
    value = r.text(n, path, key, value);
    if (value.empty() && may_be_empty) return;
    const std::string error = ros2_topic_name_error(value);
    if (!error.empty()) r.fail(n[key] ? n[key] : n, path + "." + key, error);
  };
  topic("imu_topic", s.imu_topic, false);
  topic("odometry_topic", s.odometry_topic, true);
  s.angular_acceleration_filter_s =
      r.number(n, path, "angular_acceleration_filter_s", s.angular_acceleration_filter_s, 0.0, 1.0, "s");
  s.publish = r.boolean(n, path, "publish", s.publish);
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
  if (r.section(dds, "dds", {"domain", "profile_file", "profile", "topics", "input", "ros2", "publisher_takeover"})) {
    const std::string input = r.text(dds, "dds", "input", input_source_name(c.dds.input));
    if (input == "otolith")
      c.dds.input = InputSource::kOtolith;
    else if (input == "ros2_imu")
      c.dds.input = InputSource::kRos2Imu;
    else
      r.fail(dds["input"], "dds.input", "must be otolith or ros2_imu (got " + input + ")");
    const std::string takeover =
        r.text(dds, "dds", "publisher_takeover", publisher_takeover_name(c.dds.publisher_takeover));
    if (takeover == "when_parked")
      c.dds.publisher_takeover = PublisherTakeover::kWhenParked;
    else if (takeover == "operator")
      c.dds.publisher_takeover = PublisherTakeover::kOperator;
    else if (takeover == "after_silence")
      c.dds.publisher_takeover = PublisherTakeover::kAfterSilence;
    else
      r.fail(dds["publisher_takeover"], "dds.publisher_takeover",
             "must be when_parked, operator or after_silence (got " + takeover + ")");
    parse_ros2(dds["ros2"], r, c.dds.ros2);
    c.dds.domain = r.integer(dds, "dds", "domain", c.dds.domain, 0, 232);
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
  if (r.section(loop, "loop",
                {"rate_hz", "input_timeout_ms", "park_timeout_s", "status_divider", "realtime_priority", "lock_memory",
                 "cpu", "phase_lock_to_input", "phase_offset_ms"})) {
    c.loop.rate_hz = r.number(loop, "loop", "rate_hz", c.loop.rate_hz, 10.0, 2000.0, "Hz");
    c.loop.input_timeout_s =
        1e-3 * r.number(loop, "loop", "input_timeout_ms", c.loop.input_timeout_s * 1e3, 1.0, 10000.0, "ms");
    c.loop.park_timeout_s = r.number(loop, "loop", "park_timeout_s", c.loop.park_timeout_s, 1.0, 600.0, "s");
    c.loop.status_divider = r.integer(loop, "loop", "status_divider", c.loop.status_divider, 1, 1000);
    c.loop.realtime_priority = r.integer(loop, "loop", "realtime_priority", c.loop.realtime_priority, 0, 99);
    c.loop.lock_memory = r.boolean(loop, "loop", "lock_memory", c.loop.lock_memory);
    c.loop.cpu = r.integer(loop, "loop", "cpu", c.loop.cpu, -1, 1023);
    c.loop.phase_lock_to_input = r.boolean(loop, "loop", "phase_lock_to_input", c.loop.phase_lock_to_input);
    c.loop.phase_offset_s = 1e-3 * r.number(loop, "loop", "phase_offset_ms", c.loop.phase_offset_s * 1e3, 0.0,
                                            500.0 / c.loop.rate_hz, "ms");
  }
  c.context.sample_time_s = 1.0 / c.loop.rate_hz;

  const YAML::Node engage = root["engage"];
  if (r.section(engage, "engage", {"auto_engage", "engage_time_s", "neutral_return", "switch_blend_s"})) {
    c.switch_blend_s = r.number(engage, "engage", "switch_blend_s", c.switch_blend_s, 0.0, 30.0, "s");
    c.engine.auto_engage = r.boolean(engage, "engage", "auto_engage", c.engine.auto_engage);
    c.engine.engage_time_s = r.number(engage, "engage", "engage_time_s", c.engine.engage_time_s, 0.0, 60.0, "s");
    const YAML::Node nr = engage["neutral_return"];
    const std::string p = "engage.neutral_return";
    auto& s = c.engine.neutral_return;
    if (r.section(nr, p,
                  {"translation_speed_m_s", "rotation_speed_deg_s", "translation_acceleration_m_s2",
                   "rotation_acceleration_deg_s2", "gain_1_s"})) {
      s.translation_speed_m_s = r.number(nr, p, "translation_speed_m_s", s.translation_speed_m_s, 1e-3, 1.0, "m/s");
      s.rotation_speed_rad_s =
          kDeg * r.number(nr, p, "rotation_speed_deg_s", s.rotation_speed_rad_s / kDeg, 0.01, 30.0, "deg/s");
      s.translation_acceleration_m_s2 =
          r.number(nr, p, "translation_acceleration_m_s2", s.translation_acceleration_m_s2, 1e-3, 10.0, "m/s^2");
      s.rotation_acceleration_rad_s2 = kDeg * r.number(nr, p, "rotation_acceleration_deg_s2",
                                                       s.rotation_acceleration_rad_s2 / kDeg, 0.01, 500.0, "deg/s^2");
      s.gain_1_s = r.number(nr, p, "gain_1_s", s.gain_1_s, 0.05, 20.0, "1/s");
    }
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
  if (r.section(http, "http",
                {"listen", "token", "sessions_dir", "max_session_mb", "max_session_mcap_mb", "max_sessions_total_mb",
                 "stream_rate_hz", "max_connections", "max_websocket_clients", "allowed_origins", "allowed_hosts",
                 "allow_unauthenticated", "max_connections_per_address", "max_downloads"})) {
    c.http.listen = r.text(http, "http", "listen", c.http.listen);
    c.http.token = r.text(http, "http", "token", c.http.token);
    c.http.sessions_dir = r.name(http, "http", "sessions_dir", c.http.sessions_dir);
    c.http.max_session_mb = r.number(http, "http", "max_session_mb", c.http.max_session_mb, 0.01, 1e5, "MB");
    c.http.max_session_mcap_mb =
        r.number(http, "http", "max_session_mcap_mb", c.http.max_session_mcap_mb, 0.01, 1e6, "MB");
    c.http.max_sessions_total_mb =
        r.number(http, "http", "max_sessions_total_mb", c.http.max_sessions_total_mb, 0.01, 1e7, "MB");
    c.http.stream_rate_hz = r.number(http, "http", "stream_rate_hz", c.http.stream_rate_hz, 20.0, 100.0, "Hz");
    ListenAddress address;
    if (const std::string why = parse_listen_address(c.http.listen, address); !why.empty())
      r.fail(http["listen"], "http.listen", why);
    c.http.max_connections = r.integer(http, "http", "max_connections", c.http.max_connections, 1, 1000);
    c.http.max_websocket_clients =
        r.integer(http, "http", "max_websocket_clients", c.http.max_websocket_clients, 0, c.http.max_connections);
    c.http.max_connections_per_address =
        r.integer(http, "http", "max_connections_per_address", c.http.max_connections_per_address, 1, 1000);
    c.http.max_downloads = r.integer(http, "http", "max_downloads", c.http.max_downloads, 1, 64);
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
    c.http.allow_unauthenticated = r.boolean(http, "http", "allow_unauthenticated", c.http.allow_unauthenticated);
    if (!c.http.listen.empty() && c.http.token.empty() && !c.http.allow_unauthenticated &&
        !loopback_listen(c.http.listen))
      r.fail(http["listen"], "http.token",
             "http.listen " + c.http.listen +
                 " is reachable from the network: set http.token (or http.allow_unauthenticated: true)");
  }

  const YAML::Node platform = root["platform"];
  if (r.section(platform, "platform",
                {"limits", "safety_limiter", "simulator_head_offset_m", "kinematics", "workspace"})) {
    read_limits(r, platform["limits"], c.context.limits);
    read_kinematics(r, platform["kinematics"], c.context.hexapod);
    const std::string mode =
        r.text(platform, "platform", "workspace", platform::workspace_mode_name(c.context.workspace));
    if (mode == "box")
      c.context.workspace = platform::WorkspaceMode::kBox;
    else if (mode == "actuators") {
      // The legs alone (the box no longer bounds the command): the leg-space limiter needs room
      // around neutral before its conditioning guard (safety_limiter.hpp).
      try {
        platform::validate_leg_space(c.context.hexapod);
      } catch (const std::invalid_argument& e) {
        r.fail(platform["workspace"], "platform.workspace", e.what());
      }
      c.context.workspace = platform::WorkspaceMode::kActuators;
    } else if (mode == "both")
      c.context.workspace = platform::WorkspaceMode::kBoth;
    else
      r.fail(platform["workspace"], "platform.workspace", "must be actuators, box or both (got " + mode + ")");
    const YAML::Node sl = platform["safety_limiter"];
    if (r.section(sl, "platform.safety_limiter", {"braking_fraction", "tracking_frequency_rad_s"})) {
      c.context.limiter.braking_fraction = r.number(sl, "platform.safety_limiter", "braking_fraction",
                                                    c.context.limiter.braking_fraction, 0.01, 0.25, "-");
      c.context.limiter.tracking_frequency_rad_s =
          r.number(sl, "platform.safety_limiter", "tracking_frequency_rad_s",
                   c.context.limiter.tracking_frequency_rad_s, 0.1, 0.5 * c.loop.rate_hz, "rad/s");
    }
    c.simulator_head_offset_m = r.vec3(platform, "platform", "simulator_head_offset_m", c.simulator_head_offset_m, 5.0);
  }

  const YAML::Node vehicle = root["vehicle"];
  if (r.section(vehicle, "vehicle", {"head_offset_m"}))
    c.engine.vehicle_head_offset_m = r.vec3(vehicle, "vehicle", "head_offset_m", c.engine.vehicle_head_offset_m, 5.0);

  read_vestibular(r, root["vestibular"], c.context.vestibular);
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

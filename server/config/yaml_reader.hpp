// The strict YAML walker behind every configuration section (server/config/server_config.cpp, and
// `otolith drive`'s `drive:` section in server/drive/drive_config.cpp): one error style for all of
// them, "FILE:LINE:COL: FIELD: REASON", and an unknown field is an error.
#pragma once

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "server/config/server_config.hpp"

namespace otolith::server {

inline std::string format_number(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

/// Walks the YAML tree strictly: every key must be known, every value typed and bounded; every
/// failure is a ConfigError naming the file, the node's line and column, and the field.
class YamlReader {
 public:
  explicit YamlReader(std::string file) : file_(std::move(file)) {}

  [[noreturn]] void fail(const YAML::Node& node, const std::string& field, const std::string& reason) const {
    const YAML::Mark m = node.Mark();
    throw ConfigError(file_, m.line >= 0 ? m.line + 1 : 0, m.column >= 0 ? m.column + 1 : 0, field, reason);
  }

  /// Checks `map` is a mapping with only `known` keys; returns false if it is absent (null).
  bool section(const YAML::Node& map, const std::string& path, const std::vector<std::string>& known) const {
    if (!map || map.IsNull()) return false;
    if (!map.IsMap()) fail(map, path, "must be a mapping");
    unique_keys(map, path);
    for (const auto& kv : map) {
      const std::string key = kv.first.as<std::string>();
      bool ok = false;
      for (const auto& k : known) ok = ok || k == key;
      if (!ok) {
        std::string list;
        for (const auto& k : known) list += (list.empty() ? "" : ", ") + k;
        fail(kv.first, join(path, key), "unknown field (known: " + list + ")");
      }
    }
    return true;
  }

  /// yaml-cpp 0.7 accepts a key twice and map[key] then sees the first only: refused here.
  void unique_keys(const YAML::Node& map, const std::string& path) const {
    std::map<std::string, int> seen;  // key → line (1-based)
    for (const auto& kv : map) {
      if (!kv.first.IsScalar()) fail(kv.first, path.empty() ? "(top level)" : path, "keys must be plain names");
      const std::string key = kv.first.as<std::string>();
      const int line = kv.first.Mark().line + 1;
      const auto [it, fresh] = seen.emplace(key, line);
      if (!fresh)
        fail(kv.first, join(path, key), "duplicate key (first given on line " + std::to_string(it->second) + ")");
    }
  }

  /// A string that must not be empty.
  std::string name(const YAML::Node& map, const std::string& path, const std::string& key,
                   const std::string& value) const {
    const std::string v = text(map, path, key, value);
    if (v.empty()) fail(map[key], join(path, key), "must not be empty");
    return v;
  }

  double number(const YAML::Node& map, const std::string& path, const std::string& key, double value, double min,
                double max, const std::string& unit = "") const {
    const YAML::Node n = map[key];
    if (!n) return value;
    double v = 0.0;
    if (!n.IsScalar() || !YAML::convert<double>::decode(n, v)) fail(n, join(path, key), "must be a number");
    if (!std::isfinite(v)) fail(n, join(path, key), "must be finite");
    if (v < min || v > max)
      fail(n, join(path, key),
           "must be in [" + format_number(min) + ", " + format_number(max) + "]" + (unit.empty() ? "" : " " + unit) +
               " (got " + format_number(v) + ")");
    return v;
  }

  int integer(const YAML::Node& map, const std::string& path, const std::string& key, int value, int min,
              int max) const {
    const double v = number(map, path, key, value, min, max);
    if (v != std::floor(v)) fail(map[key], join(path, key), "must be an integer");
    return static_cast<int>(v);
  }

  bool boolean(const YAML::Node& map, const std::string& path, const std::string& key, bool value) const {
    const YAML::Node n = map[key];
    if (!n) return value;
    bool v = false;
    if (!n.IsScalar() || !YAML::convert<bool>::decode(n, v)) fail(n, join(path, key), "must be true or false");
    return v;
  }

  std::string text(const YAML::Node& map, const std::string& path, const std::string& key,
                   const std::string& value) const {
    const YAML::Node n = map[key];
    if (!n) return value;
    if (!n.IsScalar()) fail(n, join(path, key), "must be a string");
    return n.as<std::string>();
  }

  Vec3 vec3(const YAML::Node& map, const std::string& path, const std::string& key, Vec3 value, double bound) const {
    const YAML::Node n = map[key];
    if (!n) return value;
    if (!n.IsSequence() || n.size() != 3) fail(n, join(path, key), "must be a list of 3 numbers");
    for (std::size_t i = 0; i < 3; ++i) {
      double v = 0.0;
      if (!n[i].IsScalar() || !YAML::convert<double>::decode(n[i], v) || !std::isfinite(v))
        fail(n[i], join(path, key), "element " + std::to_string(i) + " must be a finite number");
      if (std::abs(v) > bound)
        fail(n[i], join(path, key), "element " + std::to_string(i) + " must be within ±" + format_number(bound));
      value(static_cast<Eigen::Index>(i)) = v;
    }
    return value;
  }

  static std::string join(const std::string& path, const std::string& key) {
    return path.empty() ? key : path + "." + key;
  }
  const std::string& file() const { return file_; }

 private:
  std::string file_;
};

}  // namespace otolith::server

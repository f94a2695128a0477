// The server's typed settings in config/otolith.yaml (numbers, integers, booleans, 3-vectors and
// choices), declared once the way the algorithms declare their parameters
// (controllers/core/parameters.hpp, docs/design/architecture.md#parameters): each one a
// ParameterSpec named by its YAML path ("loop.rate_hz") with type, bounds, unit and description,
// bound to the ServerConfig field it fills. The reader (server_config.cpp) checks and fills them
// from the table; docs/reference/configuration.md lists every one of them with its default and bounds (ServerSettings.*
// checks it). Free-form strings (topic names, paths, the listen address, tokens) and lists keep their own checks in the
// reader.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "controllers/core/parameters.hpp"
#include "server/config/server_config.hpp"

namespace otolith::server {

struct ServerSetting {
  /// name: the YAML path; type, min, max (per element for a vector), unit as the file writes it
  /// ("ms", "deg/s"); default_value / default_choice: what ServerConfig{} holds, in the file's unit.
  ParameterSpec spec;
  /// The field's value in the file's unit: numbers (one, or three for a vector) or a choice.
  std::function<ParameterValue(const ServerConfig&)> get;
  /// Sets the field from a value in the file's unit that is within the spec.
  std::function<void(ServerConfig&, const ParameterValue&)> set;
  /// An upper bound that depends on a setting read before this one (loop.phase_offset_ms: half a
  /// period), below spec.max; empty when spec.max is the bound.
  std::function<double(const ServerConfig&)> max_given;
  std::string max_text;  ///< that bound in words, for messages and docs ("half a period")
};

/// Every typed setting, in the order the reader reads them: one whose bound depends on another
/// comes after it.
const std::vector<ServerSetting>& server_settings();

/// The settings whose YAML path's parent is `section` ("loop", "platform.limits.x"), in order.
std::vector<const ServerSetting*> settings_of(const std::string& section);

/// The setting at `path`, or nullptr.
const ServerSetting* find_server_setting(const std::string& path);

}  // namespace otolith::server

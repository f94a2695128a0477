#include "server/serve/config_reload.hpp"

#include "server/files/directory.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <fstream>
#include <set>
#include <sstream>

#include "controllers/registry/algorithm_registry.hpp"
#include "server/config/server_config.hpp"
#include "server/serve/config_change.hpp"
#include "server/serve/cueing_server.hpp"

namespace otolith::server {
namespace {

std::string join(const std::string& path, const std::string& key) {
  return path.empty() ? key : path + "." + key;
}

void differences(const YAML::Node& a, const YAML::Node& b, const std::string& path,
                 const std::vector<std::string>& skip, std::vector<std::string>& out) {
  const bool a_map = a && a.IsMap(), b_map = b && b.IsMap();
  const bool a_null = !a || a.IsNull(), b_null = !b || b.IsNull();
  // A section absent on one side counts as an empty one, so that its leaves are named.
  if ((a_map || b_map) && (a_map || a_null) && (b_map || b_null)) {
    std::set<std::string> keys;
    if (a_map)
      for (const auto& kv : a) keys.insert(kv.first.as<std::string>());
    if (b_map)
      for (const auto& kv : b) keys.insert(kv.first.as<std::string>());
    for (const auto& key : keys) {
      if (path.empty() && std::find(skip.begin(), skip.end(), key) != skip.end()) continue;
      differences(a_map ? a[key] : YAML::Node(), b_map ? b[key] : YAML::Node(), join(path, key), skip, out);
    }
    return;
  }
  if (a_null && b_null) return;
  if (a_null != b_null || a.Type() != b.Type()) {
    out.push_back(path.empty() ? "(whole file)" : path);
    return;
  }
  if (a.IsScalar()) {
    if (a.Scalar() != b.Scalar()) out.push_back(path);
    return;
  }
  // Sequences: compared as a whole.
  if (YAML::Dump(a) != YAML::Dump(b)) out.push_back(path);
}

}  // namespace

std::vector<std::string> yaml_differences(const std::string& before, const std::string& after,
                                          const std::vector<std::string>& skip) {
  std::vector<std::string> out;
  differences(YAML::Load(before), YAML::Load(after), "", skip, out);
  return out;
}

std::string read_text_file(const std::string& path) {
  std::string text;
  (void)files::read_regular_file(path, kMaxConfigBytes, text);  // load_config() read it just before
  return text;
}

ConfigReloader::ConfigReloader(CueingServer& server, std::string applied_text)
    : server_(server), applied_text_(std::move(applied_text)) {}

std::string ConfigReloader::Result::describe() const {
  auto list = [](const std::vector<std::string>& v) {
    std::string s;
    for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
    return s;
  };
  switch (outcome) {
    case Outcome::kRejected:
      return "reload rejected, nothing changed: " + error;
    case Outcome::kBusy:
      return "reload deferred: an algorithm switch is in progress (will retry)";
    case Outcome::kApplied:
      break;
  }
  std::string s = applied.empty() ? "configuration reloaded: no run-time change"
                                  : "configuration reloaded: applied " + list(applied);
  if (!restart_only.empty()) s += "; changed in the file but NOT applied (need a restart): " + list(restart_only);
  return s;
}

ConfigReloader::Result ConfigReloader::reload() {
  Result result;
  const std::string path = server_.config().source_file;
  ServerConfig fresh;
  std::string text;
  try {
    fresh = load_config(path);
    text = read_text_file(path);
    result.restart_only = yaml_differences(applied_text_, text, {"algorithm", "algorithms"});
  } catch (const std::exception& e) {
    result.outcome = Result::Outcome::kRejected;
    result.error = e.what();
    return result;
  }

  // Every algorithm configured with the file's parameters and the running context before anything
  // changes, so that what follows cannot fail half-way.
  ServerConfig staged = server_.config();
  staged.algorithm_parameters = fresh.algorithm_parameters;
  std::unique_ptr<cueing::MotionCueingAlgorithm> next;
  const std::string active = server_.telemetry().algorithm.data();
  const bool switch_active = fresh.active_algorithm != active;
  for (const auto& [name, unused] : fresh.algorithm_parameters) {
    try {
      auto configured = make_configured_algorithm(staged, name);
      if (switch_active && name == fresh.active_algorithm) next = std::move(configured);
    } catch (const std::exception& e) {
      result.outcome = Result::Outcome::kRejected;
      result.error = "algorithms." + name + ": " + e.what() + " (at the running loop rate)";
      return result;
    }
  }
  if (switch_active) {
    switch (server_.switch_algorithm(std::move(next))) {
      case CueingServer::SwitchOutcome::kSwitched:
        result.applied.push_back("algorithm");
        break;
      case CueingServer::SwitchOutcome::kBusy:
        result.outcome = Result::Outcome::kBusy;
        return result;
      case CueingServer::SwitchOutcome::kTimeout:
        result.outcome = Result::Outcome::kRejected;
        result.error = "the control loop did not confirm the switch in time";
        return result;
    }
  }
  // The file's parameters, applied as PUT /api/config applies a body (validated again against the
  // running context: the file may have changed restart-only fields such as the loop rate).
  const ParameterChangeResult change =
      apply_parameter_change(server_, parameter_change_to(fresh.algorithm_parameters), !switch_active);
  if (change.outcome == ParameterChangeResult::Outcome::kBusy) {
    result.outcome = Result::Outcome::kBusy;
    return result;
  }
  if (change.outcome != ParameterChangeResult::Outcome::kApplied) {
    result.outcome = Result::Outcome::kRejected;
    result.error = (change.field.empty() ? "" : change.field + ": ") + change.error;
    return result;
  }
  for (const auto& name : change.changed) result.applied.push_back("algorithms." + name);
  applied_text_ = text;
  return result;
}

}  // namespace otolith::server

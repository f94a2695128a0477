#include "server/serve/config_change.hpp"

#include <memory>
#include <utility>

#include "controllers/registry/algorithm_registry.hpp"
#include "server/serve/cueing_server.hpp"

namespace otolith::server {
namespace {

bool same_values(const ParameterValues& a, const ParameterValues& b) {
  if (a.all().size() != b.all().size()) return false;
  for (const auto& [name, v] : a.all()) {
    const auto it = b.all().find(name);
    if (it == b.all().end() || it->second.numbers != v.numbers || it->second.choice != v.choice) return false;
  }
  return true;
}

}  // namespace

ParameterChange parameter_change_to(const std::map<std::string, ParameterValues>& values) {
  ParameterChange change;
  for (const auto& [name, v] : values) change.algorithms[name] = v.all();
  return change;
}

ParameterChangeResult apply_parameter_change(CueingServer& server, const ParameterChange& change, bool switch_active,
                                             bool record_undo) {
  ParameterChangeResult result;
  auto reject = [&](std::string field, std::string error) {
    result.outcome = ParameterChangeResult::Outcome::kRejected;
    result.field = std::move(field);
    result.error = std::move(error);
    return result;
  };
  ServerConfig& config = server.mutable_config();
  // Validate everything first: nothing changes unless all of it is valid.
  std::map<std::string, std::pair<ParameterValues, std::unique_ptr<cueing::MotionCueingAlgorithm>>> staged;
  for (const auto& [name, values] : change.algorithms) {
    auto algorithm = cueing::make_algorithm(name);
    if (!algorithm) return reject("algorithms." + name, "unknown algorithm '" + name + "'");
    std::map<std::string, ParameterValue> merged = config.algorithm_parameters.at(name).all();
    try {
      for (const auto& [param, v] : values) merged[param] = v;
      ParameterValues resolved = ParameterValues::resolve(algorithm->parameter_specs(), merged);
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
      case CueingServer::SwitchOutcome::kSwitched:
        break;
      case CueingServer::SwitchOutcome::kBusy:
        result.outcome = ParameterChangeResult::Outcome::kBusy;
        result.error = "an algorithm switch is in progress; try again later";
        return result;
      case CueingServer::SwitchOutcome::kTimeout:
        result.outcome = ParameterChangeResult::Outcome::kTimeout;
        result.error = "the control loop did not confirm the switch in time";
        return result;
    }
  }
  std::map<std::string, ParameterValues> before;
  for (auto& [name, entry] : staged) {
    before.emplace(name, config.algorithm_parameters.at(name));
    config.algorithm_parameters.insert_or_assign(name, std::move(entry.first));
    result.changed.push_back(name);
  }
  if (!result.changed.empty()) server.note_config_changed();
  if (record_undo && !before.empty()) {
    auto& undo = server.config_undo();
    undo.push_back(std::move(before));
    if (undo.size() > CueingServer::kConfigUndoDepth) undo.erase(undo.begin());
  }
  return result;
}

}  // namespace otolith::server

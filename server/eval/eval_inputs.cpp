#include "server/eval/eval_inputs.hpp"

#include "controllers/oracle/oracle_cueing.hpp"
#include "controllers/registry/algorithm_registry.hpp"

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <sstream>

#include "controllers/vehicle/scenarios.hpp"
#include "server/cli/command_line.hpp"
#include "server/inputs/motion_source.hpp"

namespace otolith::server {

std::vector<std::string> split_names(const std::string& command, const std::string& option, const std::string& list) {
  std::vector<std::string> names;
  std::size_t begin = 0;
  while (true) {
    const std::size_t end = list.find(',', begin);
    names.push_back(list.substr(begin, end == std::string::npos ? std::string::npos : end - begin));
    if (names.back().empty())
      throw UsageError(list.empty() ? "otolith " + command + ": " + option + " needs at least one name"
                                    : "otolith " + command + ": " + option + " '" + list + "' has an empty name");
    if (end == std::string::npos) return names;
    begin = end + 1;
  }
}

namespace {
// A vector parameter's value on the command line: numbers separated by '/' in the elements' order
// (refused where the order changed and the values differ: ParameterSpec::old_order), or the
// elements by name, roll=3/pitch=3.6. Throws ParameterError.
ParameterValue vector_value(const ParameterSpec& spec, const std::string& value) {
  ParameterValue v;
  v.choice = value;
  std::vector<std::pair<std::string, double>> named;
  std::stringstream vs(value);
  for (std::string e; std::getline(vs, e, '/');) {
    const auto eq = e.find('=');
    const std::string number = eq == std::string::npos ? e : e.substr(eq + 1);
    char* end = nullptr;
    const double d = std::strtod(number.c_str(), &end);
    if (number.empty() || end != number.c_str() + number.size())
      throw ParameterError(spec.name, "'" + e + "' is not a number");
    if (eq == std::string::npos) {
      v.numbers.push_back(d);
    } else {
      named.emplace_back(e.substr(0, eq), d);
    }
  }
  if (!named.empty() && !v.numbers.empty())
    throw ParameterError(spec.name, "give every element by name or none (" + value + ")");
  if (!named.empty()) {
    v.numbers = values_by_name(spec, named);
  } else {
    check_list_order(spec, v.numbers);
  }
  return v;
}
}  // namespace

AlgorithmChoice parse_choice(const std::string& command, const std::string& text) {
  AlgorithmChoice c;
  c.label = text;
  std::stringstream s(text);
  std::getline(s, c.name, ':');
  // The oracle is eval-only: not in cueing::algorithm_names(), so serve, tune and the HTTP API
  // never offer it.
  const bool eval_only_allowed = command == "eval";
  bool known = eval_only_allowed && c.name == oracle::OracleCueing::kName;
  for (const auto& k : cueing::algorithm_names()) known = known || k == c.name;
  if (!known) {
    std::string list;
    for (const auto& k : cueing::algorithm_names()) list += (list.empty() ? "" : ", ") + k;
    if (eval_only_allowed) list += std::string(", ") + oracle::OracleCueing::kName + " (eval only)";
    throw UsageError("otolith " + command + ": unknown algorithm '" + c.name + "' (known: " + list + ")");
  }
  const std::unique_ptr<cueing::MotionCueingAlgorithm> algorithm =
      c.name == oracle::OracleCueing::kName ? std::make_unique<oracle::OracleCueing>() : cueing::make_algorithm(c.name);
  for (std::string item; std::getline(s, item, ':');) {
    const auto eq = item.find('=');
    if (eq == std::string::npos || eq == 0)
      throw UsageError("otolith " + command + ": '" + item + "' in '" + text + "' is not param=value");
    const std::string key = item.substr(0, eq), value = item.substr(eq + 1);
    const ParameterSpec* spec = find_spec(algorithm->parameter_specs(), key);
    if (spec != nullptr && spec->type == ParameterType::kVector) {
      try {
        c.overrides[key] = vector_value(*spec, value);
      } catch (const ParameterError& e) {
        throw UsageError("otolith " + command + ": '" + item + "' in '" + text + "': " + e.reason());
      }
      continue;
    }
    ParameterValue v;
    // The text as given is the value of a choice parameter, whatever it looks like: numbers
    // (reference_method=2) included. Numeric and boolean parameters read `numbers`.
    v.choice = value;
    std::stringstream vs(value);
    bool numeric = true;
    for (std::string e; std::getline(vs, e, '/');) {  // vector elements: 1/1/2 (',' separates algorithms)
      char* end = nullptr;
      const double d = std::strtod(e.c_str(), &end);
      if (e.empty() || end != e.c_str() + e.size()) numeric = false;
      v.numbers.push_back(d);
    }
    if (!numeric) {
      v.numbers.clear();
      if (value == "true" || value == "false") v.numbers.push_back(value == "true" ? 1.0 : 0.0);
    }
    c.overrides[key] = v;
  }
  return c;
}

AlgorithmChoice rules_oracle_choice() {
  return parse_choice("eval", "oracle:rotation_felt_fraction=0.9:vertical_tilt_fraction=0.9");
}
AlgorithmChoice free_oracle_choice() {
  return parse_choice("eval", "oracle");
}

std::map<std::string, ParameterValue> choice_parameters(const ServerConfig& config, const AlgorithmChoice& choice) {
  std::map<std::string, ParameterValue> values = config.algorithm_parameters.at(choice.name).all();
  for (const auto& [k, v] : choice.overrides) values[k] = v;
  return values;
}

namespace {
// The values a choice's algorithm is configured with (unvalidated: the oracle's as configured_oracle
// gives them, the others' as choice_parameters).
std::map<std::string, ParameterValue> configured_values(const ServerConfig& config, const AlgorithmChoice& c) {
  if (c.name != oracle::OracleCueing::kName) return choice_parameters(config, c);
  std::map<std::string, ParameterValue> values;
  const Vec3& r = config.simulator_head_offset_m;
  values["head_offset_m"].numbers = {r.x(), r.y(), r.z()};
  for (const auto& [k, v] : c.overrides) values[k] = v;
  return values;
}

// The oracle has no YAML section: its defaults, the simulator head offset from the configuration
// (the rig's limiter braking reaches it in the context), then the command line's overrides.
std::unique_ptr<cueing::MotionCueingAlgorithm> configured_oracle(const std::string& command, const ServerConfig& config,
                                                                 const AlgorithmChoice& c) {
  auto algorithm = std::make_unique<oracle::OracleCueing>();
  const std::map<std::string, ParameterValue> values = configured_values(config, c);
  try {
    algorithm->configure(config.context, ParameterValues::resolve(algorithm->parameter_specs(), values));
  } catch (const std::invalid_argument& e) {
    throw UsageError("otolith " + command + ": " + c.label + ": " + e.what());
  }
  return algorithm;
}
}  // namespace

bool same_configuration(const ServerConfig& config, const AlgorithmChoice& a, const AlgorithmChoice& b) {
  if (a.name != b.name) return false;
  const std::unique_ptr<cueing::MotionCueingAlgorithm> algorithm =
      a.name == oracle::OracleCueing::kName ? std::make_unique<oracle::OracleCueing>() : cueing::make_algorithm(a.name);
  if (!algorithm) return false;
  try {
    const auto pa = ParameterValues::resolve(algorithm->parameter_specs(), configured_values(config, a)).all();
    const auto pb = ParameterValues::resolve(algorithm->parameter_specs(), configured_values(config, b)).all();
    if (pa.size() != pb.size()) return false;
    for (const auto& [name, value] : pa) {
      const auto it = pb.find(name);
      if (it == pb.end() || it->second.numbers != value.numbers || it->second.choice != value.choice) return false;
    }
    return true;
  } catch (const std::invalid_argument&) {
    return false;
  }
}

std::unique_ptr<cueing::MotionCueingAlgorithm> configured_choice(const std::string& command, const ServerConfig& config,
                                                                 const AlgorithmChoice& choice) {
  if (choice.name == oracle::OracleCueing::kName) return configured_oracle(command, config, choice);
  if (choice.overrides.empty()) return make_configured_algorithm(config, choice.name);
  auto algorithm = cueing::make_algorithm(choice.name);
  try {
    algorithm->configure(config.context,
                         ParameterValues::resolve(algorithm->parameter_specs(), choice_parameters(config, choice)));
  } catch (const std::invalid_argument& e) {
    throw UsageError("otolith " + command + ": " + choice.label + ": " + e.what());
  }
  return algorithm;
}

std::string unwritable_reason(const std::string& path) {
  namespace fs = std::filesystem;
  if (path.empty()) return "an empty file name";
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (fs::is_directory(st)) return "is a directory";
  if (fs::exists(st)) return access(path.c_str(), W_OK) == 0 ? "" : "cannot be written (permission denied)";
  fs::path parent = fs::path(path).parent_path();
  if (parent.empty()) parent = ".";
  if (!fs::is_directory(parent, ec)) return "cannot be written: no directory " + parent.string();
  if (access(parent.c_str(), W_OK | X_OK) != 0)
    return "cannot be written: directory " + parent.string() + " is not writable";
  return "";
}

std::vector<VehicleSample> load_drive(const std::string& scenario, const std::string& csv, double rate_hz) {
  std::vector<VehicleSample> motion = load_vehicle_motion(scenario, csv, rate_hz);
  const double t0 = motion.empty() ? 0.0 : motion.front().t;
  for (auto& s : motion) s.t -= t0;
  return motion;
}

evaluation::EvaluationSettings evaluation_settings(const ServerConfig& config) {
  evaluation::EvaluationSettings settings;
  settings.context = config.context;
  settings.engine = config.engine;
  settings.simulator_head_offset_m = config.simulator_head_offset_m;
  return settings;
}

}  // namespace otolith::server

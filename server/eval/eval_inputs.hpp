// What `otolith eval` and `otolith tune` both read from their command lines: name lists, algorithm
// choices with parameter overrides, the drives and the evaluator's settings from the configuration.
#pragma once

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "controllers/core/parameters.hpp"
#include "controllers/evaluation/evaluation.hpp"
#include "server/config/server_config.hpp"
#include "server/inputs/motion_source.hpp"  // check_scenario, load_vehicle_motion

namespace otolith::server {

/// "A,B,..." with no empty name anywhere ('', ',', 'mpc,' are usage errors, not "nothing to do").
/// Errors: "otolith COMMAND: OPTION needs at least one name" / "... 'LIST' has an empty name".
std::vector<std::string> split_names(const std::string& command, const std::string& option, const std::string& list);

/// "NAME" or "NAME:param=value[:param=value...]": an algorithm with parameters overriding the
/// configuration's, e.g. mpc:reference_method=2; vector elements as a/b/c.
struct AlgorithmChoice {
  std::string label, name;
  std::map<std::string, ParameterValue> overrides;
};
/// Throws UsageError("otolith COMMAND: ...") for an item that is not param=value or an unknown
/// algorithm name.
AlgorithmChoice parse_choice(const std::string& command, const std::string& text);

/// The configuration's parameters of choice.name with the choice's overrides applied (unvalidated).
std::map<std::string, ParameterValue> choice_parameters(const ServerConfig& config, const AlgorithmChoice& choice);
/// A configured instance; throws UsageError("otolith COMMAND: LABEL: reason") when configure() refuses.
std::unique_ptr<cueing::MotionCueingAlgorithm> configured_choice(const std::string& command, const ServerConfig& config,
                                                                 const AlgorithmChoice& choice);

/// The two oracles gap_closed is measured against (docs/design/evaluation.md#gap-closed): the physical limit under the
/// rules, `oracle:rotation_felt_fraction=0.9:vertical_tilt_fraction=0.9` (gap_closed), and the
/// unconstrained one, `oracle` (gap_closed_free).
AlgorithmChoice rules_oracle_choice();
AlgorithmChoice free_oracle_choice();
/// Whether two choices configure the same algorithm identically under `config`: the same name and
/// the same resolved parameter values (`oracle:margin=0.005` is `oracle`; an override out of range
/// is no match).
bool same_configuration(const ServerConfig& config, const AlgorithmChoice& a, const AlgorithmChoice& b);

/// Throws UsageError("otolith COMMAND: unknown scenario 'NAME' (known: ...)").
void check_scenario(const std::string& command, const std::string& name);

/// Why `path` cannot be written (checked before a run, so a long run does not end in a write
/// error), or "".
std::string unwritable_reason(const std::string& path);

/// A built-in scenario (when `scenario` is not empty) or a CSV, at `rate_hz`, its time shifted to
/// start at zero whatever the recording's first stamp.
std::vector<VehicleSample> load_drive(const std::string& scenario, const std::string& csv, double rate_hz);

/// The offline evaluator's settings of this configuration.
evaluation::EvaluationSettings evaluation_settings(const ServerConfig& config);

}  // namespace otolith::server

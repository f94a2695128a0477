// A run-time change of the algorithms' parameters, typed: the one path by which PUT /api/config,
// POST /api/config/undo and SIGHUP change what the running server cues with. Validated as a whole
// first (every changed algorithm configured at the running loop rate), then applied at once or not
// at all: the active algorithm's new parameters by a bumpless switch, the others stored for their
// next activation.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "controllers/core/parameters.hpp"

namespace otolith::server {

class CueingServer;

/// Per algorithm name, the parameters to set (by name; the others keep their running values).
struct ParameterChange {
  std::map<std::string, std::map<std::string, ParameterValue>> algorithms;
};

struct ParameterChangeResult {
  enum class Outcome {
    kApplied,   ///< `changed` lists the algorithms whose parameters changed (empty: nothing did)
    kRejected,  ///< `field` (e.g. algorithms.mpc.q_weights) and `error`; nothing changed
    kBusy,      ///< an algorithm switch is in progress; nothing changed, try again
    kTimeout,   ///< the control loop did not confirm the switch; nothing stored
  } outcome = Outcome::kApplied;
  std::string error, field;
  std::vector<std::string> changed;
};

/// Applies `change` as a whole or not at all. Unchanged parameters change nothing (no new instance,
/// no switch). `switch_active` false only stores the active algorithm's parameters (SIGHUP, when it
/// switches to another algorithm itself). `record_undo`: remembered for POST /api/config/undo.
/// HTTP thread only (it configures algorithms, which allocates).
ParameterChangeResult apply_parameter_change(CueingServer& server, const ParameterChange& change,
                                             bool switch_active = true, bool record_undo = true);

/// The change that sets every parameter of `values` (per algorithm, complete values: what a file
/// gives, or an undo entry).
ParameterChange parameter_change_to(const std::map<std::string, ParameterValues>& values);

}  // namespace otolith::server

// What `otolith tune` prints: a progress line per evaluation, the before/after table and the
// result as a YAML fragment for config/otolith.yaml's `algorithms:` section.
#pragma once

#include <map>
#include <ostream>
#include <string>
#include <vector>

#include "server/tune/tune_optimizer.hpp"

namespace otolith::server::tune {

/// "  12* felt 0.81234 best 0.79901 feasible  3.2 s" ('*': a new best).
std::string progress_line(const Progress& p);

struct Report {
  std::string algorithm;
  std::string method;  ///< "LN_SBPLX"
  std::string config_file;
  std::string date;  ///< YYYY-MM-DD
  std::vector<FreeParameter> free;
  std::vector<double> tuned;  ///< the free parameters' reported values (rounded), in `free`'s order
  Evaluation before, after;   ///< `after`: `tuned` evaluated again
  TuningResult run;
  /// Parameters written into the fragment besides the free ones (the --algorithm overrides), and
  /// the values of every parameter written.
  std::vector<std::string> fixed_overrides;
  std::map<std::string, ParameterValue> values;
  bool rotation_false_cues_forbidden = false;  ///< the run's FeasibilityRules
  bool force_false_cues_capped = false;        ///< … and its caps at the start's counts
};

/// The parameter table and the per-drive before/after table.
void write_tables(std::ostream& out, const Report& r);
/// The YAML fragment, indented as under `algorithms:` (two spaces before the algorithm's name),
/// with a comment saying how it was chosen. Vectors are written whole.
std::string yaml_fragment(const Report& r, const std::vector<ParameterSpec>& specs);

}  // namespace otolith::server::tune

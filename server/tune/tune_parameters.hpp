// The free parameters of `otolith tune`: which numbers of an algorithm's parameter set the
// optimiser may move, within which bounds, and how they map to the optimiser's unit cube.
//
// Syntax of --parameters (comma-separated items):
//   NAME            a number parameter, or every element of a vector parameter (each free on its own)
//   NAME[I]         element I (from 0) of a vector parameter, e.g. q_weights[3]
//   ITEM=LO:HI      the same with explicit bounds (within the parameter's own bounds)
// Positive quantities (start > 0, lower bound ≥ 0: weights, gains, frequencies, limits) are searched
// in log space, by default within two decades either side of the start (clipped to the parameter's
// bounds); the others linearly within the parameter's bounds, which must then span at most 1000.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "controllers/core/parameters.hpp"

namespace otolith::server::tune {

struct FreeParameter {
  std::string name;                 ///< the parameter's name in its spec (and in the YAML)
  std::size_t index = 0;            ///< element of a vector parameter
  bool element = false;             ///< a vector element (written NAME[I])
  double start = 0.0;               ///< value in the starting configuration
  double lower = 0.0, upper = 0.0;  ///< search bounds, in the parameter's unit
  bool log_space = false;

  std::string label() const;  ///< "q_weights[3]" or "tilt_tracking_gain_1_s"
};

/// Parses the --parameters list against the algorithm's specs and its starting values. Throws
/// UsageError("otolith tune: --parameters: ITEM: reason") naming the offending item: unknown name,
/// not a number, index out of range, a parameter given twice, bad or out-of-spec bounds, a start
/// outside the bounds, or a linear range too wide to search without explicit bounds.
std::vector<FreeParameter> parse_free_parameters(const std::string& list, const std::vector<ParameterSpec>& specs,
                                                 const std::map<std::string, ParameterValue>& start);

/// The optimiser's coordinate of a value: 0 at the lower bound, 1 at the upper (log or linear).
double to_unit(const FreeParameter& p, double value);
/// The value at coordinate u, always within [lower, upper] (u is clamped to [0, 1]; the bounds
/// themselves come back exactly at u = 0 and u = 1, and the start at to_unit(start)).
double from_unit(const FreeParameter& p, double u);

/// `base` with each free parameter set to its value in `values` (in `free`'s order).
std::map<std::string, ParameterValue> apply_values(const std::vector<FreeParameter>& free,
                                                   const std::vector<double>& values,
                                                   std::map<std::string, ParameterValue> base);
/// `base` with each free parameter set from its unit coordinate.
std::map<std::string, ParameterValue> apply_unit(const std::vector<FreeParameter>& free,
                                                 const std::vector<double>& unit,
                                                 std::map<std::string, ParameterValue> base);

/// `value` rounded to `digits` significant decimal digits (as printed with %.{digits}g).
double round_significant(double value, int digits);

}  // namespace otolith::server::tune

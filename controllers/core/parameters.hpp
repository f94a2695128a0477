// Parameters are declared once, with type, default, bounds, unit and description
// (docs/design/architecture.md#parameters). The server fills them from YAML; the library validates
// them and never sees YAML itself.
#pragma once

#include <map>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace otolith {

enum class ParameterType { kNumber, kInteger, kBoolean, kVector, kChoice };

struct ParameterSpec {
  std::string name;
  ParameterType type = ParameterType::kNumber;
  std::vector<double> default_value;  ///< one value, or `size` values for kVector
  double min = -1e300;                ///< inclusive bounds, per element for kVector
  double max = 1e300;
  std::string unit;  ///< e.g. "rad/s", "-"; "deg" fields are converted by name
  std::string description;
  std::size_t size = 1;  ///< element count of a kVector; 0 = any count ≥ 1
  /// Names of a kVector's elements, in order, one per element ("roll", "pitch"); for an any-count
  /// vector (size 0) one name, its elements being "name 1", "name 2", … Every vector has them, so a
  /// user interface labels each element without guessing (tests: ParameterSpecs.*).
  std::vector<std::string> elements;
  /// Non-empty for a vector whose element order changed: how it was before ("(pitch, roll) until
  /// 2026-12-24"). A list of unequal values written by a person (YAML, the command line) could then
  /// be in either order and is refused (check_list_order); a mapping by element names is not.
  std::string old_order;
  std::vector<std::string> choices;  ///< allowed values of a kChoice; default is choices[0]
  std::string default_choice;
};

/// A parameter value: numbers (one, or a vector) or a choice string.
struct ParameterValue {
  std::vector<double> numbers;
  std::string choice;
};

/// Thrown for a value that does not fit its spec; `name` is the parameter's name.
class ParameterError : public std::invalid_argument {
 public:
  ParameterError(std::string name, const std::string& reason)
      : std::invalid_argument(name + ": " + reason), name_(std::move(name)), reason_(reason) {}
  const std::string& name() const { return name_; }
  const std::string& reason() const { return reason_; }

 private:
  std::string name_;
  std::string reason_;
};

/// Validated values of a parameter set, looked up by name.
class ParameterValues {
 public:
  /// Defaults of `specs` overridden by `overrides`; throws ParameterError on an unknown name, a
  /// wrong type, a wrong size or an out-of-bounds value.
  static ParameterValues resolve(const std::vector<ParameterSpec>& specs,
                                 const std::map<std::string, ParameterValue>& overrides);

  double number(const std::string& name) const;
  int integer(const std::string& name) const;
  bool boolean(const std::string& name) const;
  const std::vector<double>& vector(const std::string& name) const;
  const std::string& choice(const std::string& name) const;
  const std::map<std::string, ParameterValue>& all() const { return values_; }

 private:
  const ParameterValue& get(const std::string& name) const;
  std::map<std::string, ParameterValue> values_;
};

/// Shorthands to declare parameters.
ParameterSpec number_parameter(std::string name, double default_value, double min, double max, std::string unit,
                               std::string description);
/// A vector of value.size() numbers, each within [min, max].
ParameterSpec vector_parameter(std::string name, std::vector<double> value, double min, double max, std::string unit,
                               std::string description);
/// A vector of `size` numbers (0: any count ≥ 1).
ParameterSpec vector_parameter(std::string name, std::vector<double> value, double min, double max, std::string unit,
                               std::string description, std::size_t size);
/// A vector of elements.size() numbers named `elements`; `value` has one per element.
ParameterSpec vector_parameter(std::string name, std::vector<double> value, double min, double max, std::string unit,
                               std::string description, std::vector<std::string> elements);
/// An any-count vector (size 0) whose elements are "`element` 1", "`element` 2", …
ParameterSpec vector_parameter(std::string name, std::vector<double> value, double min, double max, std::string unit,
                               std::string description, std::size_t size, std::vector<std::string> element);
/// The same spec with its element order marked as changed (ParameterSpec::old_order).
ParameterSpec reordered(ParameterSpec spec, std::string old_order);

/// A vector's values from (element name, value) pairs, in the spec's element order; throws
/// ParameterError on a name the spec does not have, a name given twice or one missing.
std::vector<double> values_by_name(const ParameterSpec& spec, const std::vector<std::pair<std::string, double>>& named);

/// Throws ParameterError if `list`, the plain list form of `spec`'s value as a person wrote it,
/// could be in the old element order too: `spec` has an old_order and the values are not all equal.
void check_list_order(const ParameterSpec& spec, const std::vector<double>& list);

/// The spec named `name` in `specs`, or nullptr.
const ParameterSpec* find_spec(const std::vector<ParameterSpec>& specs, const std::string& name);

ParameterSpec integer_parameter(std::string name, double value, double min, double max, std::string description);
ParameterSpec boolean_parameter(std::string name, bool value, std::string description);
/// One of `choices`; the first is the default.
ParameterSpec choice_parameter(std::string name, std::vector<std::string> choices, std::string description);

}  // namespace otolith

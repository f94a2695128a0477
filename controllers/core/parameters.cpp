#include "controllers/core/parameters.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <sstream>

namespace otolith {
namespace {
std::string format(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

void check_number(const ParameterSpec& spec, double v) {
  if (!std::isfinite(v)) throw ParameterError(spec.name, "must be a finite number");
  if (spec.type == ParameterType::kInteger && v != std::floor(v))
    throw ParameterError(spec.name, "must be an integer (got " + format(v) + ")");
  if (spec.type == ParameterType::kBoolean && v != 0.0 && v != 1.0)
    throw ParameterError(spec.name, "must be true or false");
  if (v < spec.min || v > spec.max)
    throw ParameterError(spec.name, "must be in [" + format(spec.min) + ", " + format(spec.max) + "]" +
                                        (spec.unit.empty() || spec.unit == "-" ? "" : " " + spec.unit) + " (got " +
                                        format(v) + ")");
}
}  // namespace

ParameterSpec number_parameter(std::string name, double default_value, double min, double max, std::string unit,
                               std::string description) {
  ParameterSpec s;
  s.name = std::move(name);
  s.default_value = {default_value};
  s.min = min;
  s.max = max;
  s.unit = std::move(unit);
  s.description = std::move(description);
  return s;
}

ParameterSpec vector_parameter(std::string name, std::vector<double> value, double min, double max, std::string unit,
                               std::string description) {
  const std::size_t size = value.size();
  return vector_parameter(std::move(name), std::move(value), min, max, std::move(unit), std::move(description), size);
}

ParameterSpec vector_parameter(std::string name, std::vector<double> value, double min, double max, std::string unit,
                               std::string description, std::size_t size) {
  ParameterSpec s = number_parameter(std::move(name), 0.0, min, max, std::move(unit), std::move(description));
  s.type = ParameterType::kVector;
  s.size = size;
  s.default_value = std::move(value);
  return s;
}

ParameterSpec vector_parameter(std::string name, std::vector<double> value, double min, double max, std::string unit,
                               std::string description, std::vector<std::string> elements) {
  if (elements.size() != value.size())
    throw std::logic_error("parameter " + name + ": " + std::to_string(value.size()) + " values for " +
                           std::to_string(elements.size()) + " element names");
  const std::size_t size = elements.size();
  ParameterSpec s =
      vector_parameter(std::move(name), std::move(value), min, max, std::move(unit), std::move(description), size);
  s.elements = std::move(elements);
  return s;
}

ParameterSpec vector_parameter(std::string name, std::vector<double> value, double min, double max, std::string unit,
                               std::string description, std::size_t size, std::vector<std::string> element) {
  if (size != 0 || element.size() != 1)
    throw std::logic_error("parameter " + name + ": an any-count vector (size 0) takes one element name");
  ParameterSpec s =
      vector_parameter(std::move(name), std::move(value), min, max, std::move(unit), std::move(description), size);
  s.elements = std::move(element);
  return s;
}

ParameterSpec integer_parameter(std::string name, double value, double min, double max, std::string description) {
  ParameterSpec s = number_parameter(std::move(name), value, min, max, "-", std::move(description));
  s.type = ParameterType::kInteger;
  return s;
}

ParameterSpec boolean_parameter(std::string name, bool value, std::string description) {
  ParameterSpec s = number_parameter(std::move(name), value ? 1.0 : 0.0, 0.0, 1.0, "-", std::move(description));
  s.type = ParameterType::kBoolean;
  return s;
}

ParameterSpec choice_parameter(std::string name, std::vector<std::string> choices, std::string description) {
  ParameterSpec s;
  s.name = std::move(name);
  s.type = ParameterType::kChoice;
  s.choices = std::move(choices);
  s.default_choice = s.choices.front();
  s.description = std::move(description);
  return s;
}

ParameterSpec reordered(ParameterSpec spec, std::string old_order) {
  spec.old_order = std::move(old_order);
  return spec;
}

std::vector<double> values_by_name(const ParameterSpec& spec,
                                   const std::vector<std::pair<std::string, double>>& named) {
  std::string list;
  for (const auto& e : spec.elements) list += (list.empty() ? "" : ", ") + e;
  if (spec.size == 0 || spec.elements.size() != spec.size)
    throw ParameterError(spec.name, "takes a list, not element names");
  std::vector<double> out(spec.size, 0.0);
  std::vector<bool> given(spec.size, false);
  for (const auto& [name, value] : named) {
    const auto it = std::find(spec.elements.begin(), spec.elements.end(), name);
    if (it == spec.elements.end())
      throw ParameterError(spec.name, "no element '" + name + "' (elements: " + list + ")");
    const auto k = static_cast<std::size_t>(it - spec.elements.begin());
    if (given[k]) throw ParameterError(spec.name, "element '" + name + "' given twice");
    given[k] = true;
    out[k] = value;
  }
  for (std::size_t k = 0; k < spec.size; ++k)
    if (!given[k])
      throw ParameterError(spec.name, "element '" + spec.elements[k] + "' missing (elements: " + list + ")");
  return out;
}

void check_list_order(const ParameterSpec& spec, const std::vector<double>& list) {
  if (spec.old_order.empty() || std::adjacent_find(list.begin(), list.end(), std::not_equal_to<>()) == list.end())
    return;
  std::string order, mapping, option;
  for (const auto& e : spec.elements) {
    order += (order.empty() ? "" : ", ") + e;
    mapping += (mapping.empty() ? "" : ", ") + e + ": …";
    option += (option.empty() ? "" : "/") + e + "=…";
  }
  throw ParameterError(spec.name, "the order is (" + order + ") now, " + spec.old_order +
                                      ": a list of unequal values could mean either; give the elements by name ({" +
                                      mapping + "} in YAML, " + option + " on the command line)");
}

const ParameterSpec* find_spec(const std::vector<ParameterSpec>& specs, const std::string& name) {
  for (const auto& s : specs)
    if (s.name == name) return &s;
  return nullptr;
}

ParameterValues ParameterValues::resolve(const std::vector<ParameterSpec>& specs,
                                         const std::map<std::string, ParameterValue>& overrides) {
  ParameterValues out;
  for (const auto& [name, value] : overrides) {
    bool known = false;
    for (const auto& s : specs) known = known || s.name == name;
    if (!known) {
      std::string list;
      for (const auto& s : specs) list += (list.empty() ? "" : ", ") + s.name;
      throw ParameterError(name, "unknown parameter (known: " + list + ")");
    }
  }
  for (const auto& spec : specs) {
    ParameterValue v;
    const auto it = overrides.find(spec.name);
    if (spec.type == ParameterType::kChoice) {
      v.choice = it != overrides.end() ? it->second.choice : spec.default_choice;
      bool ok = false;
      for (const auto& c : spec.choices) ok = ok || c == v.choice;
      if (!ok) {
        std::string list;
        for (const auto& c : spec.choices) list += (list.empty() ? "" : ", ") + c;
        throw ParameterError(spec.name, "must be one of " + list + " (got '" + v.choice + "')");
      }
    } else {
      v.numbers = it != overrides.end() ? it->second.numbers : spec.default_value;
      const std::size_t expected = spec.type == ParameterType::kVector ? spec.size : 1;
      if (expected == 0 && v.numbers.empty()) throw ParameterError(spec.name, "expects at least one value");
      if (expected != 0 && v.numbers.size() != expected)
        throw ParameterError(
            spec.name, "expects " + std::to_string(expected) + " value(s), got " + std::to_string(v.numbers.size()));
      for (double x : v.numbers) check_number(spec, x);
    }
    out.values_[spec.name] = std::move(v);
  }
  return out;
}

const ParameterValue& ParameterValues::get(const std::string& name) const {
  const auto it = values_.find(name);
  if (it == values_.end()) throw ParameterError(name, "parameter was not declared");
  return it->second;
}

double ParameterValues::number(const std::string& name) const {
  return get(name).numbers.at(0);
}
int ParameterValues::integer(const std::string& name) const {
  return static_cast<int>(get(name).numbers.at(0));
}
bool ParameterValues::boolean(const std::string& name) const {
  return get(name).numbers.at(0) != 0;
}
const std::vector<double>& ParameterValues::vector(const std::string& name) const {
  return get(name).numbers;
}
const std::string& ParameterValues::choice(const std::string& name) const {
  return get(name).choice;
}

}  // namespace otolith

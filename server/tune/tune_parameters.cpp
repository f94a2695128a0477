#include "server/tune/tune_parameters.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <set>

#include "server/cli/command_line.hpp"
#include "server/eval/eval_inputs.hpp"

namespace otolith::server::tune {
namespace {
constexpr double kDecades = 2.0;  // default log-space range: start · 10^±2
constexpr double kMaxLinearSpan = 1000.0;

[[noreturn]] void fail(const std::string& item, const std::string& reason) {
  throw UsageError("otolith tune: --parameters: " + item + ": " + reason);
}

bool parse_number(const std::string& text, double& out) {
  char* end = nullptr;
  out = std::strtod(text.c_str(), &end);
  return !text.empty() && end == text.c_str() + text.size() && std::isfinite(out);
}

std::string number_text(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%g", v);
  return b;
}

// The search bounds of one number from its spec and start, or explicit ones.
void set_bounds(FreeParameter& p, const ParameterSpec& spec, const std::string& item, bool has_bounds, double lo,
                double hi) {
  if (has_bounds) {
    if (!(lo < hi)) fail(item, "the bounds " + number_text(lo) + ":" + number_text(hi) + " are not LO < HI");
    if (lo < spec.min || hi > spec.max)
      fail(item, "the bounds " + number_text(lo) + ":" + number_text(hi) + " leave the parameter's own [" +
                     number_text(spec.min) + ", " + number_text(spec.max) + "]");
    p.lower = lo;
    p.upper = hi;
    p.log_space = lo > 0.0;
  } else if (p.start > 0.0 && spec.min >= 0.0) {
    const double f = std::pow(10.0, kDecades);
    p.lower = std::max(spec.min, p.start / f);
    p.upper = std::min(spec.max, p.start * f);
    if (p.lower <= 0.0) p.lower = p.start / f;
    p.log_space = true;
    if (!(p.lower < p.upper)) fail(item, "its bounds leave no room to search");
  } else {
    if (spec.max - spec.min > kMaxLinearSpan || !std::isfinite(spec.max - spec.min))
      fail(item, "starts at " + number_text(p.start) + " and its range [" + number_text(spec.min) + ", " +
                     number_text(spec.max) + "] is too wide to search linearly: give bounds, e.g. " + item + "=LO:HI");
    p.lower = spec.min;
    p.upper = spec.max;
    p.log_space = false;
  }
  if (p.start < p.lower || p.start > p.upper)
    fail(item, "the start value " + number_text(p.start) + " lies outside the bounds " + number_text(p.lower) + ":" +
                   number_text(p.upper));
}
}  // namespace

std::string FreeParameter::label() const {
  return element ? name + "[" + std::to_string(index) + "]" : name;
}

std::vector<FreeParameter> parse_free_parameters(const std::string& list, const std::vector<ParameterSpec>& specs,
                                                 const std::map<std::string, ParameterValue>& start) {
  std::vector<FreeParameter> free;
  std::set<std::string> seen;
  for (const std::string& item : split_names("tune", "--parameters", list)) {
    std::string target = item, bounds;
    if (const auto eq = item.find('='); eq != std::string::npos) {
      target = item.substr(0, eq);
      bounds = item.substr(eq + 1);
    }
    double lo = 0.0, hi = 0.0;
    const bool has_bounds = !bounds.empty() || item.find('=') != std::string::npos;
    if (has_bounds) {
      const auto colon = bounds.find(':');
      if (colon == std::string::npos || !parse_number(bounds.substr(0, colon), lo) ||
          !parse_number(bounds.substr(colon + 1), hi))
        fail(item, "bounds must be =LO:HI, two numbers (got '" + bounds + "')");
    }
    std::string name = target;
    bool element = false;
    std::size_t index = 0;
    std::string inside;  // NAME[INDEX] or NAME[ELEMENT]
    if (const auto open = target.find('['); open != std::string::npos) {
      inside = target.substr(open + 1, target.size() - open - 2);
      if (target.back() != ']' || inside.empty())
        fail(item, "an element is written NAME[INDEX], INDEX from 0, or NAME[ELEMENT] by its name");
      name = target.substr(0, open);
      element = true;
    }
    const ParameterSpec* spec = find_spec(specs, name);
    if (spec == nullptr) {
      std::string known;
      for (const auto& s : specs)
        if (s.type == ParameterType::kNumber || s.type == ParameterType::kVector)
          known += (known.empty() ? "" : ", ") + s.name;
      fail(item, "unknown parameter (tunable: " + known + ")");
    }
    if (spec->type != ParameterType::kNumber && spec->type != ParameterType::kVector)
      fail(item,
           "is not a continuous number (integers, booleans and choices are set with --algorithm NAME:param=value)");
    const auto value = start.find(name);
    if (value == start.end() || value->second.numbers.empty()) fail(item, "has no starting value");
    const std::vector<double>& numbers = value->second.numbers;
    if (element && spec->type != ParameterType::kVector) fail(item, "is not a vector: write it without [INDEX]");
    if (element) {
      const auto named = std::find(spec->elements.begin(), spec->elements.end(), inside);
      if (spec->size != 0 && named != spec->elements.end()) {
        index = static_cast<std::size_t>(named - spec->elements.begin());
      } else if (inside.find_first_not_of("0123456789") == std::string::npos && inside.size() <= 6) {
        index = static_cast<std::size_t>(std::stoul(inside));
      } else {
        std::string list;
        for (const auto& e : spec->elements) list += (list.empty() ? "" : ", ") + e;
        fail(item,
             "no element '" + inside + "' (an index from 0" + (spec->size != 0 ? ", or one of " + list : "") + ")");
      }
    }
    if (element && index >= numbers.size())
      fail(item, "index " + std::to_string(index) + " is out of range (" + name + " has " +
                     std::to_string(numbers.size()) + " elements, 0.." + std::to_string(numbers.size() - 1) + ")");
    std::vector<std::size_t> indices;
    if (element || spec->type == ParameterType::kNumber)
      indices.push_back(index);
    else
      for (std::size_t i = 0; i < numbers.size(); ++i) indices.push_back(i);
    for (const std::size_t i : indices) {
      FreeParameter p;
      p.name = name;
      p.index = i;
      p.element = spec->type == ParameterType::kVector;
      p.start = numbers[i];
      if (!seen.insert(p.label()).second) fail(item, p.label() + " is given twice");
      set_bounds(p, *spec, item, has_bounds, lo, hi);
      free.push_back(p);
    }
  }
  return free;
}

double to_unit(const FreeParameter& p, double value) {
  if (p.log_space) return (std::log(value) - std::log(p.lower)) / (std::log(p.upper) - std::log(p.lower));
  return (value - p.lower) / (p.upper - p.lower);
}

double from_unit(const FreeParameter& p, double u) {
  if (!(u > 0.0)) return p.lower;  // NaN too
  if (u >= 1.0) return p.upper;
  if (u == to_unit(p, p.start)) return p.start;  // exactly: the search starts at the configured values
  const double v = p.log_space ? std::exp(std::log(p.lower) + u * (std::log(p.upper) - std::log(p.lower)))
                               : p.lower + u * (p.upper - p.lower);
  return std::clamp(v, p.lower, p.upper);
}

std::map<std::string, ParameterValue> apply_values(const std::vector<FreeParameter>& free,
                                                   const std::vector<double>& values,
                                                   std::map<std::string, ParameterValue> base) {
  for (std::size_t i = 0; i < free.size(); ++i) base[free[i].name].numbers.at(free[i].index) = values.at(i);
  return base;
}

std::map<std::string, ParameterValue> apply_unit(const std::vector<FreeParameter>& free,
                                                 const std::vector<double>& unit,
                                                 std::map<std::string, ParameterValue> base) {
  std::vector<double> values(free.size());
  for (std::size_t i = 0; i < free.size(); ++i) values[i] = from_unit(free[i], unit.at(i));
  return apply_values(free, values, std::move(base));
}

double round_significant(double value, int digits) {
  char b[40];
  std::snprintf(b, sizeof b, "%.*g", digits, value);
  return std::strtod(b, nullptr);
}

}  // namespace otolith::server::tune

#include "controllers/algorithm/motion_cueing_algorithm.hpp"
#include "controllers/classical/classical_washout.hpp"

namespace otolith::cueing {
namespace {
struct Entry {
  std::string name;
  std::string description;
  std::unique_ptr<MotionCueingAlgorithm> (*make)();
};

const std::vector<Entry>& entries() {
  static const std::vector<Entry> kEntries = {
      {"classical",
       "classical washout (Reid & Nahon): high-passed translation, low-passed tilt coordination, "
       "high-passed rotation [T 3.1.2.1]",
       []() -> std::unique_ptr<MotionCueingAlgorithm> { return std::make_unique<ClassicalWashout>(); }},
  };
  return kEntries;
}
}  // namespace

const std::vector<std::string>& algorithm_names() {
  static const std::vector<std::string> kNames = [] {
    std::vector<std::string> n;
    for (const auto& e : entries()) n.push_back(e.name);
    return n;
  }();
  return kNames;
}

std::string_view algorithm_description(std::string_view name) {
  for (const auto& e : entries())
    if (e.name == name) return e.description;
  return {};
}

std::unique_ptr<MotionCueingAlgorithm> make_algorithm(std::string_view name) {
  for (const auto& e : entries())
    if (e.name == name) return e.make();
  return nullptr;
}

}  // namespace otolith::cueing

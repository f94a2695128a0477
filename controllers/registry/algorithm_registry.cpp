#include "controllers/registry/algorithm_registry.hpp"

#include "controllers/adaptive/adaptive_washout.hpp"
#include "controllers/classical/classical_washout.hpp"
#include "controllers/mpc/mpc_cueing.hpp"
#include "controllers/nonlinear/nonlinear_washout.hpp"
#include "controllers/optimal/optimal_washout.hpp"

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
      {"adaptive",
       "coordinated adaptive washout (Parrish et al.; Reid & Nahon): gains tuned on line by "
       "steepest descent on a sensation and workspace cost [T 3.1.2.2]",
       []() -> std::unique_ptr<MotionCueingAlgorithm> { return std::make_unique<AdaptiveWashout>(); }},
      {"optimal",
       "optimal washout (Sivan et al.; Telban & Cardullo): LQ filter on a vestibular error model, "
       "gains from the discrete Riccati equation [T 3.1.2.3]",
       []() -> std::unique_ptr<MotionCueingAlgorithm> { return std::make_unique<OptimalWashout>(); }},
      {"nonlinear",
       "nonlinear optimal washout (Telban & Cardullo): the optimal filter with a platform weight "
       "that grows with displacement, Riccati re-solved on line [T 3.1.2.4]",
       []() -> std::unique_ptr<MotionCueingAlgorithm> { return std::make_unique<NonlinearWashout>(); }},
      {"mpc",
       "model predictive cueing: optimizes the felt motion through the vestibular model within the "
       "workspace, by a QP at every MPC step [T 3.2.5]",
       []() -> std::unique_ptr<MotionCueingAlgorithm> { return std::make_unique<mpc::MpcCueing>(); }},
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

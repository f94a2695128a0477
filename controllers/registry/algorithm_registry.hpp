// The algorithms this build knows: the composition root of controllers/, above every algorithm
// (nothing below it includes it; the server and the tools create algorithms through it).
#pragma once

#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "controllers/algorithm/motion_cueing_algorithm.hpp"

namespace otolith::cueing {

/// The names of the algorithms this build knows, in a stable order.
const std::vector<std::string>& algorithm_names();
/// One line each, for `otolith algorithms`.
std::string_view algorithm_description(std::string_view name);
/// A new, unconfigured instance; nullptr for an unknown name.
std::unique_ptr<MotionCueingAlgorithm> make_algorithm(std::string_view name);

}  // namespace otolith::cueing

// Helpers shared by the washouts' unit tests: a washout configured with its defaults (and overrides),
// and the input of a sustained forward specific force.
#pragma once

#include <map>
#include <memory>
#include <string>

#include "controllers/algorithm/motion_cueing_algorithm.hpp"
#include "controllers/core/parameters.hpp"
#include "controllers/core/types.hpp"

namespace otolith::testing {

/// A `Washout` (any algorithm with a static specs()) configured in `context` with its defaults and `overrides`.
template <class Washout>
std::unique_ptr<Washout> configured(const cueing::CueingContext& context,
                                    const std::map<std::string, ParameterValue>& overrides = {}) {
  auto dut = std::make_unique<Washout>();
  dut->configure(context, ParameterValues::resolve(Washout::specs(), overrides));
  return dut;
}

/// The car's input with a forward specific force f_x [m/s²] and gravity, nothing else.
inline cueing::CueInput surge_force(double f_x) {
  cueing::CueInput in;
  in.specific_force = Vec3(f_x, 0.0, -kGravity);
  return in;
}

}  // namespace otolith::testing

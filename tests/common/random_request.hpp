// A random platform request for the safety limiter's hostile-stream tests: every DOF's pose,
// velocity and acceleration uniform in ±scale × its limit (drawn in that order, DOF by DOF, so a
// seeded stream is the same wherever this is used).
#pragma once

#include <random>

#include "controllers/core/types.hpp"
#include "controllers/platform/workspace.hpp"

namespace otolith::testing {

template <class Rng>
PlatformState random_request(const platform::WorkspaceLimits& limits, double scale,
                             std::uniform_real_distribution<double>& unit, Rng& rng) {
  PlatformState request;
  for (int i = 0; i < 6; ++i) {
    const auto& l = limits.dof[static_cast<std::size_t>(i)];
    request.pose(i) = scale * l.position_max * unit(rng);
    request.velocity(i) = scale * l.velocity * unit(rng);
    request.acceleration(i) = scale * l.acceleration * unit(rng);
  }
  return request;
}

}  // namespace otolith::testing

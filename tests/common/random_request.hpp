// Platform requests for the safety limiter's hostile-stream tests: a random one (every DOF's pose,
// velocity and acceleration uniform in ±scale × its limit, drawn in that order, DOF by DOF, so a
// seeded stream is the same wherever this is used) and one of a test's own pattern of extremes.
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

/// The k-th request of a hostile stream: element i of the pose, velocity and acceleration is
/// value(k, i, 0), value(k, i, 1) and value(k, i, 2) (each test file has its own pattern of
/// extremes, infinities and NaNs).
template <class Value>
PlatformState request_of(int k, Value value) {
  PlatformState request;
  for (int i = 0; i < 6; ++i) {
    request.pose(i) = value(k, i, 0);
    request.velocity(i) = value(k, i, 1);
    request.acceleration(i) = value(k, i, 2);
  }
  return request;
}

}  // namespace otolith::testing

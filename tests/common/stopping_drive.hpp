// A built-in scenario followed by a rest, for the return-to-neutral tests (issue 10's target
// "within 5 % of neutral in every DOF within 10 s after the vehicle stops").
#pragma once

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "controllers/vehicle/scenarios.hpp"

namespace otolith::testing {

/// The first sample from which the vehicle's speed stays under 0.01 m/s; motion.size() if it never
/// comes to rest.
inline std::size_t stop_index(const std::vector<VehicleSample>& motion) {
  std::size_t stop = motion.size();
  while (stop > 0 && std::abs(motion[stop - 1].velocity.x()) < 0.01) --stop;
  return stop;
}

/// The scenario at 100 Hz, then `rest_s` more seconds of its last (standing) sample; `stop_time`
/// gets the time from which the vehicle is at rest (the last sample's if it never stops).
inline std::vector<VehicleSample> with_rest(const std::string& name, double rest_s, double* stop_time) {
  auto motion = vehicle::generate_scenario(name, 100.0);
  *stop_time = motion[std::min(stop_index(motion), motion.size() - 1)].t;
  const VehicleSample last = motion.back();
  for (int k = 1; k <= static_cast<int>(rest_s * 100.0); ++k) {
    VehicleSample s = last;
    s.t = last.t + 0.01 * k;
    motion.push_back(s);
  }
  return motion;
}

}  // namespace otolith::testing

// Built-in driving scenarios: each is a path, a longitudinal script and (optionally) a road
// profile, driven by the same Driver through the same SingleTrackModel. Nothing is hand-shaped.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "controllers/core/types.hpp"

namespace otolith::vehicle {

struct ScenarioInfo {
  std::string name;
  std::string description;  ///< one sentence: what it is and what it tests
  double duration_s;
};

/// All built-in scenarios, in a stable order.
const std::vector<ScenarioInfo>& builtin_scenarios();

/// Simulates the named scenario. Samples at t = k / sample_rate_hz for k = 0 .. duration·rate
/// (the last sample at t = duration). Deterministic: same name and rate, bit-identical output.
/// Throws std::invalid_argument for an unknown name ("unknown scenario 'x' (known: a, b, ...)")
/// or a sample rate that is not finite and > 0.
std::vector<VehicleSample> generate_scenario(std::string_view name, double sample_rate_hz = 1000.0);

}  // namespace otolith::vehicle

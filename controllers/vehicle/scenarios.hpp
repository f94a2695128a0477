// Built-in driving scenarios: each is a path, a longitudinal script and (optionally) a road
// profile, driven by the same Driver through the same SingleTrackModel. Nothing is hand-shaped.
#pragma once

#include <cstdint>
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

/// Another driver on the same route (route memory's laps, docs/guide/route-memory.md): the same
/// path and script, driven differently.
struct DriverVariation {
  double speed_scale = 1.0;         ///< every target speed, and a start at speed, × this
  double reaction_delay_s = 0.0;    ///< every longitudinal phase begins this long after its trigger
  double steering_noise_rad = 0.0;  ///< RMS of a 1 Hz noise on the road-wheel angle
  std::uint64_t seed = 1;           ///< of that noise
};

/// Another car on the same route: the pedals reach the tires through first-order lags (brake
/// pressure build-up, engine torque; docs/design/vehicle-model.md#pedals), none in the built-in drives.
struct CarVariation {
  double brake_lag_s = 0.0;   ///< a real car's: 0.15 s
  double engine_lag_s = 0.0;  ///< a real car's: 0.3 s (a turbocharged engine at low revs)
};

/// All built-in scenarios, in a stable order.
const std::vector<ScenarioInfo>& builtin_scenarios();

/// Simulates the named scenario. Samples at t = k / sample_rate_hz for k = 0 .. duration·rate
/// (the last sample at t = duration). Deterministic: same name and rate, bit-identical output.
/// Throws std::invalid_argument for an unknown name ("unknown scenario 'x' (known: a, b, ...)")
/// or a sample rate that is not finite and > 0.
std::vector<VehicleSample> generate_scenario(std::string_view name, double sample_rate_hz = 1000.0);
/// The same scenario driven by another driver (throws as above, and for a speed scale outside
/// 0.5 .. 1.5 or a negative delay or noise).
std::vector<VehicleSample> generate_scenario(std::string_view name, double sample_rate_hz,
                                             const DriverVariation& driver);
/// ... and in another car (throws as above, and for a lag outside 0 .. 2 s).
std::vector<VehicleSample> generate_scenario(std::string_view name, double sample_rate_hz,
                                             const DriverVariation& driver, const CarVariation& car);

}  // namespace otolith::vehicle

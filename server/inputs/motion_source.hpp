// Where a vehicle motion comes from for `sim`, `serve --demo`, `eval` and `tune`: a built-in
// scenario or a recorded CSV, resampled at a given rate.
#pragma once

#include <string>
#include <vector>

#include "controllers/core/types.hpp"

namespace otolith::server {

/// The samples of a built-in scenario or CSV at `rate_hz`; throws std::invalid_argument /
/// vehicle::MotionCsvError with a clear message.
std::vector<VehicleSample> load_vehicle_motion(const std::string& scenario, const std::string& csv, double rate_hz);

/// Throws UsageError("otolith COMMAND: unknown scenario ... (known: ...)") unless `name` is built in.
void check_scenario(const std::string& command, const std::string& name);

}  // namespace otolith::server

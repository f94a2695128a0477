// Earlier laps for route memory (docs/guide/route-memory.md): `serve --route`, `eval --route` and
// `tune --route` read them the same way, as recorded drives (a motion CSV, or a session's MCAP and
// its /vehicle_input channel), resampled at the loop rate and moved to the vehicle driver's head.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "controllers/prediction/route_memory.hpp"
#include "server/config/server_config.hpp"

namespace otolith::server {

/// Throws UsageError("otolith COMMAND: --route FILE: reason") for a file that cannot be read or used.
std::shared_ptr<const prediction::RouteLaps> load_route_laps(const std::string& command,
                                                             const std::vector<std::string>& files,
                                                             const ServerConfig& config);

/// The preview's spacing for a horizon (a point every 0.05 s, wider beyond 4 s: at most 80 points).
double preview_spacing_s(double horizon_s);

}  // namespace otolith::server

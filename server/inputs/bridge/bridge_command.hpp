// `otolith bridge`: a game's UDP motion telemetry in, VehicleState out over DDS
// (docs/reference/cli.md#otolith-bridge addition). A process of its own, so the server, its input
// gate and its safety are unchanged.
#pragma once

#include <string>
#include <vector>

namespace otolith::server {

/// Runs the bridge until SIGINT/SIGTERM (or --duration); returns the exit status. Throws
/// UsageError / ConfigError for bad arguments and files (exit 2 in main).
int run_bridge(const std::vector<std::string>& args, const std::string& default_config);

}  // namespace otolith::server

// `otolith serve`: the composition root of the running server — the cueing server (server/serve/),
// its dashboard and API (server/http/), the demo vehicle (server/inputs/), signals and systemd.
#pragma once

#include <string>
#include <vector>

namespace otolith::server {

/// Returns the process's exit status; throws UsageError / ConfigError for exit 2.
int run_serve(const std::vector<std::string>& args, const std::string& default_config);

}  // namespace otolith::server

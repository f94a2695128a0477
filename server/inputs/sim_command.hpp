// `otolith sim`: a vehicle motion (a built-in scenario, a recorded CSV or a session's MCAP)
// published as VehicleState over DDS.
#pragma once

#include <string>
#include <vector>

namespace otolith::server {

int run_sim(const std::vector<std::string>& args, const std::string& default_config);

}  // namespace otolith::server

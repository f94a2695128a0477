// The commands that describe what is built in and configured: `otolith scenarios`, `otolith
// algorithms` and `otolith kinematics`.
#pragma once

#include <string>
#include <vector>

namespace otolith::server {

int run_scenarios(const std::vector<std::string>& args);
int run_algorithms(const std::vector<std::string>& args);
/// The hexapod of platform.kinematics, its single-DOF reach next to the box and the box's tightest corner.
int run_kinematics(const std::vector<std::string>& args, const std::string& default_config);

}  // namespace otolith::server

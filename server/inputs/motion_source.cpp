#include "server/inputs/motion_source.hpp"

#include "controllers/vehicle/motion_csv.hpp"
#include "controllers/vehicle/scenarios.hpp"
#include "server/cli/command_line.hpp"

namespace otolith::server {

std::vector<VehicleSample> load_vehicle_motion(const std::string& scenario, const std::string& csv, double rate_hz) {
  if (!scenario.empty()) return vehicle::generate_scenario(scenario, rate_hz);
  return vehicle::load_motion_csv(csv, rate_hz);
}

void check_scenario(const std::string& command, const std::string& name) {
  for (const auto& s : vehicle::builtin_scenarios())
    if (s.name == name) return;
  std::string list;
  for (const auto& s : vehicle::builtin_scenarios()) list += (list.empty() ? "" : ", ") + s.name;
  throw UsageError("otolith " + command + ": unknown scenario '" + name + "' (known: " + list + ")");
}

}  // namespace otolith::server

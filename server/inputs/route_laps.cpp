#include "server/inputs/route_laps.hpp"

#include <algorithm>

#include "controllers/core/text_input.hpp"
#include "controllers/prediction/vehicle_preview.hpp"
#include "controllers/supervisor/cueing_engine.hpp"
#include "controllers/vehicle/motion_csv.hpp"
#include "server/cli/command_line.hpp"
#include "server/sessions/session_mcap.hpp"

namespace otolith::server {

std::shared_ptr<const prediction::RouteLaps> load_route_laps(const std::string& command,
                                                             const std::vector<std::string>& files,
                                                             const ServerConfig& config) {
  std::vector<std::pair<std::string, std::vector<VehicleSample>>> drives;
  for (const std::string& file : files) {
    std::vector<VehicleSample> lap;
    const bool mcap = file.size() > 5 && file.compare(file.size() - 5, 5, ".mcap") == 0;
    try {
      lap = mcap ? load_vehicle_input_mcap(file, config.loop.rate_hz)
                 : vehicle::load_motion_csv(file, config.loop.rate_hz);
    } catch (const std::exception& e) {
      throw UsageError("otolith " + command + ": --route " + printable(file) + ": " + e.what());
    }
    const double t0 = lap.empty() ? 0.0 : lap.front().t;
    for (VehicleSample& s : lap) {
      s = cueing::vehicle_at_head(s, config.engine.vehicle_head_offset_m);
      s.t -= t0;
    }
    drives.emplace_back(file, std::move(lap));
  }
  try {
    return prediction::make_route_laps(drives);
  } catch (const std::invalid_argument& e) {
    throw UsageError("otolith " + command + ": --route: " + e.what());
  }
}

double preview_spacing_s(double horizon_s) {
  return std::max(0.05, horizon_s / static_cast<double>(prediction::kMaxPreviewSamples));
}

}  // namespace otolith::server

// Publishes a vehicle motion (a built-in scenario or a recorded CSV) as VehicleState at a fixed
// rate: the body of `otolith sim` and of the in-process simulator of `otolith serve --demo`.
#pragma once

#include <atomic>
#include <string>
#include <vector>

#include "controllers/core/types.hpp"
#include "server/dds/dds_bridge.hpp"

namespace otolith::server {

struct VehicleFeedOptions {
  double rate_hz = 1000.0;
  bool loop = false;
  double wait_for_subscriber_s = 3.0;  ///< wait up to this long for the server to match first
};

/// The samples of a built-in scenario or CSV at `rate_hz`; throws std::invalid_argument /
/// vehicle::MotionCsvError with a clear message.
std::vector<VehicleSample> load_vehicle_motion(const std::string& scenario, const std::string& csv,
                                               double rate_hz);

/// Publishes until the motion ends (or forever with loop) or `stop` becomes true.
/// stamp_ns is CLOCK_MONOTONIC at publication, so a subscriber on the same host can measure latency.
void run_vehicle_feed(DdsParticipant& participant, const std::vector<VehicleSample>& motion,
                      const VehicleFeedOptions& options, const std::atomic<bool>& stop);

}  // namespace otolith::server

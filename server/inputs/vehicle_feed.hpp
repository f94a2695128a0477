// Publishes a vehicle motion (motion_source.hpp) as VehicleState at a fixed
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

/// Publishes until the motion ends (or forever with loop) or `stop` becomes true.
/// stamp_ns is CLOCK_MONOTONIC at publication, so a subscriber on the same host can measure latency.
void run_vehicle_feed(DdsParticipant& participant, const std::vector<VehicleSample>& motion,
                      const VehicleFeedOptions& options, const std::atomic<bool>& stop);

}  // namespace otolith::server

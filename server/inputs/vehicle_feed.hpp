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
  /// VehiclePreview (advertised by the caller): the drive's own future this far ahead [s] (0: none),
  /// a point every preview_spacing_s, published after every preview_every-th VehicleState it
  /// extends (prediction::preview_of_drive; what `otolith eval --preview` feeds the engine).
  double preview_s = 0.0;
  double preview_spacing_s = 0.05;
  int preview_every = 1;
  /// Tests of a preview that lies (`otolith sim --preview-fault`): from this time on [s] each
  /// pass, the preview is another moment's future (`shift_s` later), or stops coming (`stop`).
  double preview_fault_from_s = -1.0;
  double preview_fault_shift_s = 0.0;
  bool preview_fault_stop = false;
};

/// Publishes until the motion ends (or forever with loop) or `stop` becomes true.
/// stamp_ns is CLOCK_MONOTONIC at publication, so a subscriber on the same host can measure latency.
/// A sample with the driver's inputs (VehicleSample::driver) is followed by its DriverInput (same
/// stamp; written only if the caller advertised the topic).
void run_vehicle_feed(DdsParticipant& participant, const std::vector<VehicleSample>& motion,
                      const VehicleFeedOptions& options, const std::atomic<bool>& stop);

}  // namespace otolith::server

#include "server/inputs/vehicle_feed.hpp"

#include <stdexcept>
#include <thread>

#include "server/realtime/clock.hpp"

namespace otolith::server {

void run_vehicle_feed(DdsParticipant& participant, const std::vector<VehicleSample>& motion,
                      const VehicleFeedOptions& options, const std::atomic<bool>& stop) {
  if (motion.empty()) return;
  const std::int64_t wait_until =
      monotonic_ns() + static_cast<std::int64_t>(options.wait_for_subscriber_s * 1e9);
  while (!stop && participant.vehicle_state_subscribers() == 0 && monotonic_ns() < wait_until)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));

  const auto period_ns = static_cast<std::int64_t>(1e9 / options.rate_hz);
  std::int64_t next = monotonic_ns();
  std::uint64_t sequence = 0;
  do {
    for (const VehicleSample& sample : motion) {
      if (stop) return;
      sleep_until_ns(next);
      next += period_ns;
      VehicleMessage m;
      m.sequence_number = ++sequence;
      m.stamp_ns = monotonic_ns();
      m.sample = sample;
      participant.write(m);
    }
  } while (options.loop && !stop);
}

}  // namespace otolith::server

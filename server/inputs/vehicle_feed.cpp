#include "server/inputs/vehicle_feed.hpp"

#include <algorithm>
#include <memory>
#include <stdexcept>
#include <thread>

#include "server/realtime/clock.hpp"

namespace otolith::server {

void run_vehicle_feed(DdsParticipant& participant, const std::vector<VehicleSample>& motion,
                      const VehicleFeedOptions& options, const std::atomic<bool>& stop) {
  if (motion.empty()) return;
  const std::int64_t wait_until = monotonic_ns() + static_cast<std::int64_t>(options.wait_for_subscriber_s * 1e9);
  while (!stop && participant.vehicle_state_subscribers() == 0 && monotonic_ns() < wait_until)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));

  const auto period_ns = static_cast<std::int64_t>(1e9 / options.rate_hz);
  std::int64_t next = monotonic_ns();
  std::uint64_t sequence = 0, previews = 0;
  auto preview = std::make_unique<PreviewMessage>();  // some 10 kB: not on the stack of every call
  const double t0 = motion.front().t;
  const std::size_t shift =
      static_cast<std::size_t>(std::max(0.0, options.preview_fault_shift_s) * options.rate_hz + 0.5);
  do {
    for (std::size_t k = 0; k < motion.size(); ++k) {
      const VehicleSample& sample = motion[k];
      if (stop) return;
      sleep_until_ns(next);
      next += period_ns;
      VehicleMessage m;
      m.sequence_number = ++sequence;
      m.stamp_ns = monotonic_ns();
      m.sample = sample;
      participant.write(m);
      if (sample.driver.valid) {
        DriverMessage d;
        d.sequence_number = sequence;
        d.stamp_ns = m.stamp_ns;
        d.controls = sample.driver;
        participant.write(d);
      }
      if (options.preview_s > 0.0 && (k % static_cast<std::size_t>(std::max(1, options.preview_every))) == 0) {
        const bool faulty = options.preview_fault_from_s >= 0.0 && sample.t - t0 >= options.preview_fault_from_s;
        if (faulty && options.preview_fault_stop) continue;
        const std::size_t from = faulty ? std::min(k + shift, motion.size() - 1) : k;
        *preview = prediction::preview_of_drive(motion, from, options.preview_s, options.preview_spacing_s,
                                                m.sequence_number, m.stamp_ns);
        preview->sequence_number = ++previews;
        participant.write(*preview);
      }
    }
  } while (options.loop && !stop);
}

}  // namespace otolith::server

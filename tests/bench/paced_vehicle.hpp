// The vehicle side of the benchmarks that drive a running server (latency_probe, soak): advertise
// VehicleState, wait for the server to match it, publish a gentle drive at a fixed, absolutely
// paced rate.
#pragma once

#include <chrono>
#include <cmath>
#include <cstdint>
#include <string>
#include <thread>

#include "server/dds/dds_bridge.hpp"
#include "server/realtime/clock.hpp"

namespace otolith::bench {

/// Advertises VehicleState on `topic` and waits at most 5 s for a subscriber to match.
inline void advertise_vehicle_state(server::DdsParticipant& participant, const std::string& topic) {
  participant.advertise_vehicle_state(topic);
  const std::int64_t give_up = server::monotonic_ns() + 5'000'000'000LL;
  while (participant.vehicle_state_subscribers() == 0 && server::monotonic_ns() < give_up)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
}

/// Publishes at `rate_hz` (sample k at start + k periods, stamped when sent) until `done()`: f_x
/// 1.5 sin(0.5 t), f_y `lateral` sin(0.3 t) m/s², well inside every algorithm's limits.
template <class Done>
void publish_gentle_drive(server::DdsParticipant& participant, double rate_hz, double lateral, Done done) {
  const auto period = static_cast<std::int64_t>(1e9 / rate_hz);
  const std::int64_t start = server::monotonic_ns();
  std::int64_t next = start;
  std::uint64_t seq = 0;
  while (!done(server::monotonic_ns() - start)) {
    server::sleep_until_ns(next);
    next += period;
    server::VehicleMessage v;
    v.sequence_number = ++seq;
    v.stamp_ns = server::monotonic_ns();
    const double t = static_cast<double>(v.stamp_ns - start) * 1e-9;
    v.sample.specific_force.x() = 1.5 * std::sin(0.5 * t);
    v.sample.specific_force.y() = lateral * std::sin(0.3 * t);
    participant.write(v);
  }
}

}  // namespace otolith::bench

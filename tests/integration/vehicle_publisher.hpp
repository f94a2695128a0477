// A VehicleState publisher of its own for the integration tests (its own participant, so its own
// writer GUID: a second one is a second publisher to the server's input gate).
#pragma once

#include <gtest/gtest.h>

#include <chrono>
#include <cstdint>
#include <string>
#include <thread>

#include "dds_harness.hpp"

namespace otolith::testing {

class Publisher {
 public:
  Publisher(int domain, const std::string& name)
      : participant_([&] {
          auto s = observer_settings(domain);
          s.participant_name = name;
          return s;
        }()) {
    participant_.advertise_vehicle_state("otolith/vehicle_state");
  }
  bool matched() const { return participant_.vehicle_state_subscribers() > 0; }
  /// The next sample of this publisher's stream (lateral specific force f_y).
  server::VehicleMessage next(double f_y = 0.0) {
    server::VehicleMessage m;
    m.sequence_number = ++sequence_;
    m.stamp_ns = server::monotonic_ns();
    m.sample.specific_force.y() = f_y;
    return m;
  }
  void send(double f_y = 0.0) { participant_.write(next(f_y)); }
  void write(const server::VehicleMessage& m) { participant_.write(m); }
  std::uint64_t sequence() const { return sequence_; }
  /// The sequence number next() counts on from (it sends `sequence + 1` next).
  void set_sequence(std::uint64_t sequence) { sequence_ = sequence; }

 private:
  server::DdsParticipant participant_;
  std::uint64_t sequence_ = 5000;
};

inline bool saw_mode(Observer& o, cueing::CueingMode mode) {
  for (const auto& c : o.commands())
    if (c.message.mode == mode) return true;
  return false;
}

/// Publishes at rest at ~100 Hz until the server is ACTIVE (at most 5 s once matched).
inline void engage(Observer& observer, Publisher& p) {
  ASSERT_TRUE(wait_until([&] { return p.matched(); }, 15.0));
  for (int k = 0; k < 500 && !saw_mode(observer, cueing::CueingMode::kActive); ++k) {
    p.send();
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_TRUE(saw_mode(observer, cueing::CueingMode::kActive));
}

}  // namespace otolith::testing

// What the integration tests share: a config per test (own DDS domain, loopback profile), a
// recording observer on the server's topics, and waiting with a deadline.
#pragma once

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "process.hpp"
#include "server/dds/dds_bridge.hpp"
#include "server/realtime/clock.hpp"

namespace otolith::testing {

/// A config on its own DDS domain with the loopback profile. The HTTP server is off unless the
/// extra YAML has an http section (parallel tests must not compete for port 8080).
inline std::string test_config(int domain, const std::string& extra_yaml = "") {
  const std::string http = extra_yaml.find("http:") == std::string::npos ? "http:\n  listen: \"\"\n" : "";
  return write_temp_file("otolith-" + std::to_string(domain) + ".yaml",
                         "dds:\n  domain: " + std::to_string(domain) +
                             "\n  profile_file: " OTOLITH_SOURCE_DIR
                             "/config/dds-loopback.xml\n  profile: otolith_loopback\n" +
                             http + extra_yaml);
}

inline server::DdsEndpointSettings observer_settings(int domain) {
  server::DdsEndpointSettings s;
  s.domain = domain;
  s.profile_file = OTOLITH_SOURCE_DIR "/config/dds-loopback.xml";
  s.profile = "otolith_loopback";
  s.participant_name = "otolith-test-observer";
  return s;
}

struct ReceivedCommand {
  std::int64_t receive_ns;
  server::CommandMessage message;
};

/// Records every PlatformCommand and CueingStatus on `domain`.
class Observer {
 public:
  explicit Observer(int domain) : participant_(observer_settings(domain)) {
    participant_.subscribe_platform_command("otolith/platform_command", [this](const server::CommandMessage& m) {
      std::lock_guard<std::mutex> lock(mutex_);
      commands_.push_back({server::monotonic_ns(), m});
    });
    participant_.subscribe_cueing_status("otolith/cueing_status", [this](const server::StatusMessage& m) {
      std::lock_guard<std::mutex> lock(mutex_);
      statuses_.push_back(m);
    });
  }
  std::vector<ReceivedCommand> commands() {
    std::lock_guard<std::mutex> lock(mutex_);
    return commands_;
  }
  std::vector<server::StatusMessage> statuses() {
    std::lock_guard<std::mutex> lock(mutex_);
    return statuses_;
  }
  void clear() {
    std::lock_guard<std::mutex> lock(mutex_);
    commands_.clear();
    statuses_.clear();
  }
  server::DdsParticipant& participant() { return participant_; }

 private:
  server::DdsParticipant participant_;
  std::mutex mutex_;
  std::vector<ReceivedCommand> commands_;
  std::vector<server::StatusMessage> statuses_;
};

/// The largest |pose(axis)| the commands asked for (axis 1: sway [m], 3: roll [rad]).
inline double peak_pose(const std::vector<ReceivedCommand>& commands, int axis) {
  double peak = 0.0;
  for (const auto& c : commands) peak = std::max(peak, std::abs(c.message.state.pose(axis)));
  return peak;
}

inline bool wait_until(const std::function<bool()>& condition, double timeout_s) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < deadline) {
    if (condition()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return condition();
}

inline std::vector<std::string> serve_args(const std::string& config) {
  return {"serve", "--config", config};
}

}  // namespace otolith::testing

// otolith_latency_probe: measures a running `otolith serve` from outside, over DDS, on one host.
// Publishes VehicleState at --rate Hz with stamp_ns = CLOCK_MONOTONIC and receives PlatformCommand:
//   input-to-command latency  = reception of the command − stamp_ns of the newest vehicle sample
//                               it used (source_stamp_ns), same clock on the same host;
//   sample age at compute     = command stamp_ns − source_stamp_ns (inside the server);
//   tick period and jitter    = from the command stamps (server clock) and inter-arrival times.
// Prints percentiles as JSON. A measuring tool, not a test: it asserts nothing.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "server/dds/dds_bridge.hpp"
#include "server/realtime/clock.hpp"
#include "tests/bench/paced_vehicle.hpp"

using namespace otolith;

namespace {
double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1))];
}
void print(const char* name, const std::vector<double>& v, bool last = false) {
  std::printf("  \"%s\": {\"n\": %zu, \"p50\": %.1f, \"p99\": %.1f, \"max\": %.1f}%s\n", name, v.size(),
              percentile(v, 0.5), percentile(v, 0.99), v.empty() ? 0.0 : *std::max_element(v.begin(), v.end()),
              last ? "" : ",");
}
}  // namespace

int main(int argc, char** argv) {
  server::DdsEndpointSettings s;
  double duration_s = 20.0, rate_hz = 1000.0, loop_rate_hz = 100.0;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i], v = argv[i + 1];
    if (a == "--domain")
      s.domain = std::stoi(v);
    else if (a == "--profile-file")
      s.profile_file = v;
    else if (a == "--profile")
      s.profile = v;
    else if (a == "--duration")
      duration_s = std::stod(v);
    else if (a == "--rate")
      rate_hz = std::stod(v);
    else if (a == "--loop-rate")
      loop_rate_hz = std::stod(v);  // the server's loop.rate_hz (for the jitter)
    else {
      std::fprintf(stderr,
                   "usage: otolith_latency_probe [--domain N] [--profile-file F --profile P] "
                   "[--duration S] [--rate HZ] [--loop-rate HZ]\n");
      return 2;
    }
  }
  s.participant_name = "otolith-latency-probe";
  // Declared before the participant, whose listener uses them until it is destroyed.
  std::mutex m;
  std::vector<std::int64_t> receive_ns, command_stamp_ns, source_stamp_ns;
  std::vector<int> modes;
  server::DdsParticipant participant(s);
  participant.subscribe_platform_command("otolith/platform_command", [&](const server::CommandMessage& c) {
    const std::int64_t now = server::monotonic_ns();
    std::lock_guard<std::mutex> lock(m);
    receive_ns.push_back(now);
    command_stamp_ns.push_back(c.stamp_ns);
    source_stamp_ns.push_back(c.source_stamp_ns);
    modes.push_back(static_cast<int>(c.mode));
  });
  bench::advertise_vehicle_state(participant, "otolith/vehicle_state");
  const auto duration_ns = static_cast<std::int64_t>(duration_s * 1e9);
  bench::publish_gentle_drive(participant, rate_hz, 0.0,
                              [&](std::int64_t elapsed_ns) { return elapsed_ns >= duration_ns; });
  const std::int64_t last_sent_ns = server::monotonic_ns();
  std::this_thread::sleep_for(std::chrono::milliseconds(200));

  std::lock_guard<std::mutex> lock(m);
  std::vector<double> latency_us, age_us, period_us, arrival_us;
  for (std::size_t i = 0; i < receive_ns.size(); ++i) {
    if (modes[i] != 2 || source_stamp_ns[i] == 0) continue;  // ACTIVE commands driven by our input
    // Not the commands computed after the input stopped: the server holds the last sample until its
    // input timeout (its age growing to ~0.1 s), which read as a 94–99 ms "outlier" at every run's end.
    if (command_stamp_ns[i] > last_sent_ns) continue;
    latency_us.push_back(static_cast<double>(receive_ns[i] - source_stamp_ns[i]) * 1e-3);
    age_us.push_back(static_cast<double>(command_stamp_ns[i] - source_stamp_ns[i]) * 1e-3);
    if (i > 0) {
      period_us.push_back(static_cast<double>(command_stamp_ns[i] - command_stamp_ns[i - 1]) * 1e-3);
      arrival_us.push_back(static_cast<double>(receive_ns[i] - receive_ns[i - 1]) * 1e-3);
    }
  }
  std::vector<double> jitter_us;
  for (double p : period_us) jitter_us.push_back(std::abs(p - 1e6 / loop_rate_hz));
  std::printf("{\n  \"vehicle_rate_hz\": %.0f,\n  \"loop_rate_hz\": %.0f,\n  \"commands\": %zu,\n", rate_hz,
              loop_rate_hz, receive_ns.size());
  print("input_to_command_latency_us", latency_us);
  print("sample_age_at_compute_us", age_us);
  print("command_period_us", period_us);
  print("command_period_jitter_us", jitter_us);
  print("command_interarrival_us", arrival_us, true);
  std::printf("}\n");
  return 0;
}

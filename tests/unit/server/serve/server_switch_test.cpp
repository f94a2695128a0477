// The server's run-time algorithm switch as the HTTP API sees it: the real control loop (no DDS),
// CueingServer::switch_algorithm and the telemetry /api/algorithms reads.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <thread>

#include "server/config/server_config.hpp"
#include "server/serve/cueing_server.hpp"

using namespace otolith;

// GIVEN the server's control loop running at 500 Hz
// WHEN a switch is confirmed (kSwitched), several times, back and forth
// THEN the telemetry already names the new algorithm each time. Before the fix the loop confirmed
// the switch in the middle of its tick and wrote that tick's telemetry after: a client told
// "switched" could read the old name (Http.StateChangesNeedTheBearerTokenWhenOneIsConfigured failed
// so once in CI, 1 of 476 tests). The window was the rest of that tick: microseconds while parked,
// unless the loop thread is preempted there, so this test did not catch the old order in 45
// switches here; it guards the invariant, which the loop now keeps by construction.
TEST(ServerSwitch, AConfirmedSwitchIsAlreadyInTheTelemetry) {
  char dir[] = "/tmp/otolith-switch-test.XXXXXX";
  ASSERT_NE(mkdtemp(dir), nullptr);
  const std::string yaml = std::string("loop:\n  rate_hz: 500\nhttp:\n  listen: \"\"\n  sessions_dir: ") + dir +
                           "\nengage:\n  switch_blend_s: 0.2\n";
  const server::ServerConfig config = server::load_config_from_string(yaml, "switch.yaml", "/");
  server::CueingServer s(config);
  s.start_without_dds();
  const char* names[] = {"optimal", "classical", "mpc", "classical", "optimal"};
  for (const char* name : names) {
    server::CueingServer::SwitchOutcome outcome = server::CueingServer::SwitchOutcome::kBusy;
    // Busy while the last switch's minimum interval (1 s) runs: try again, at most 3 s.
    for (int attempt = 0; attempt < 60 && outcome == server::CueingServer::SwitchOutcome::kBusy; ++attempt) {
      outcome = s.switch_algorithm(server::make_configured_algorithm(config, name));
      if (outcome == server::CueingServer::SwitchOutcome::kBusy)
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    ASSERT_EQ(outcome, server::CueingServer::SwitchOutcome::kSwitched) << name;
    EXPECT_EQ(std::string(s.telemetry().algorithm.data()), name);
  }
  s.request_shutdown();
  s.wait();
  std::error_code ignored;
  std::filesystem::remove_all(dir, ignored);
}

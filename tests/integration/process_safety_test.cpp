// No failure of a thread other than the control loop ends the process while the platform is off
// neutral: it parks first, then exits non-zero. The real binary, with a failpoint in its I/O thread.
#include <gtest/gtest.h>
#include <signal.h>
#include <stdlib.h>

#include "dds_harness.hpp"

using namespace otolith;
using namespace otolith::testing;
using cueing::CueingMode;

TEST(ProcessSafety, AFailedIoThreadParksThePlatformAndTheProcessExitsNonZeroOnlyOnceParked) {
  const int domain = 184;
  Observer observer(domain);
  const std::string config = test_config(domain, "engage:\n  engage_time_s: 0.3\n");
  // GIVEN a server whose I/O thread throws 4 s after start, while the simulator drives it
  setenv("OTOLITH_FAILPOINT", "io_thread:4", 1);
  ChildProcess serve(OTOLITH_BINARY, serve_args(config), temp_path("safety184.log"));
  unsetenv("OTOLITH_FAILPOINT");
  ChildProcess sim(OTOLITH_BINARY, {"sim", "--scenario", "slalom", "--loop", "--config", config}, temp_path("safety184-sim.log"));
  // THEN it exits with status 1 (not a signal, not 0)
  const auto status = serve.wait(60.0);
  sim.signal(SIGTERM);
  ASSERT_TRUE(status.has_value()) << serve.log();
  EXPECT_EQ(*status, 1) << serve.log();
  EXPECT_NE(serve.log().find("the I/O thread failed: parking"), std::string::npos) << serve.log();
  // AND the platform was moving when it failed, went through PARKING, and the last command is neutral.
  const auto commands = observer.commands();
  ASSERT_FALSE(commands.empty());
  bool was_active = false, parked_after = false;
  for (const auto& c : commands) {
    if (c.message.mode == CueingMode::kActive) was_active = true;
    if (was_active && c.message.mode == CueingMode::kParking) parked_after = true;
  }
  EXPECT_TRUE(was_active);
  EXPECT_TRUE(parked_after);
  EXPECT_EQ(commands.back().message.mode, CueingMode::kParked);
  EXPECT_EQ(commands.back().message.state.pose.norm(), 0.0);
}

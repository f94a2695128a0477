// The output loop's tick: the frames it hands the writers carry the configured range's values only,
// and a tick never allocates (the loop keeps time; the writers, not started here, would write).
#include "server/drive/output_loop.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "tests/unit/support/allocation_counter.hpp"

namespace otolith::server::drive {
namespace {

TEST(DriveOutputLoop, TicksNeverAllocateAndEveryFrameIsInsideTheRange) {
  const std::string yaml = "drive:\n  rearm_s: 0.1\n  ramp_fraction: 1.0\n  legs: {range: [0, 16777215]}\n";
  const ServerConfig server = load_config_from_string(yaml, "rig.yaml", "/tmp");
  DriveOverrides o;
  o.protocol = Protocol::kMotion4SimDirect;
  o.udp_targets = {"127.0.0.1:9"};
  const DriveConfig c = drive_config_from_string(yaml, "rig.yaml", server, o);
  std::vector<std::unique_ptr<OutputWriter>> writers;
  writers.push_back(std::make_unique<OutputWriter>(make_udp_port("127.0.0.1:9", c.outputs[0].address), c.rate_hz));
  realtime::TripleBuffer<CommandSample> input;
  OutputLoop dut(c, writers, input);

  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const Values neutral = neutral_values(server, ChannelSpace::kLegs);
  std::int64_t now = 1'000'000'000;
  std::size_t allocations = 0;
  for (int k = 0; k < 20000; ++k) {
    CommandSample s;
    s.sequence = static_cast<std::uint64_t>(k + 1);
    s.stamp_ns = s.receive_ns = now;
    s.mode = kModeActive;
    s.position = neutral;
    for (double& x : s.position) x += 0.05 * std::sin(0.01 * k);
    if (k % 997 == 0) s.position[2] = std::numeric_limits<double>::quiet_NaN();
    input.write(s);
    now += 10'000'000;
    otolith::testing::AllocationGuard guard;
    dut.tick(now);
    allocations += guard.count();
    for (std::size_t i = 0; i < kChannels; ++i) {
      const double v = dut.counters().values[i].load();
      ASSERT_GE(v, 0.0);
      ASSERT_LE(v, 16777215.0);
      ASSERT_EQ(v, std::round(v));
    }
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_GT(dut.counters().frames.load(), 15000u);
  EXPECT_GT(dut.counters().holds.load(), 5u);  // the NaNs
  DriveLogLine line;
  EXPECT_TRUE(dut.log_lines().pop(line));  // transitions were logged (by the main thread's printing)
}

}  // namespace
}  // namespace otolith::server::drive

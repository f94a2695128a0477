#include <gtest/gtest.h>

#include <atomic>
#include <thread>

#include "server/realtime/spsc_queue.hpp"
#include "server/realtime/triple_buffer.hpp"
#include "tests/unit/support/allocation_counter.hpp"

using otolith::realtime::SpscQueue;
using otolith::realtime::TripleBuffer;

namespace {
struct Pair {  // a torn read would show a != b
  std::uint64_t a = 0, b = 0;
};
}  // namespace

TEST(TripleBuffer, ConsumerSeesOnlyWholeIncreasingValuesAndTheLastOne) {
  TripleBuffer<Pair> dut;
  constexpr std::uint64_t kCount = 200000;
  std::thread producer([&] {
    for (std::uint64_t i = 1; i <= kCount; ++i) dut.write({i, i});
  });
  Pair p, last;
  std::uint64_t reads = 0;
  while (last.a < kCount) {
    if (dut.read(p)) {
      ASSERT_EQ(p.a, p.b);
      ASSERT_GT(p.a, last.a);
      last = p;
      ++reads;
    }
  }
  producer.join();
  EXPECT_EQ(last.a, kCount);
  EXPECT_GT(reads, 0u);
  EXPECT_FALSE(dut.read(p));  // nothing new
}

TEST(SpscQueue, KeepsOrderDropsWhenFullAndNeverAllocatesOnPush) {
  SpscQueue<int, 8> dut;
  otolith::testing::AllocationGuard guard;
  for (int i = 0; i < 10; ++i) dut.push(i);
  EXPECT_EQ(guard.count(), 0u);
  EXPECT_EQ(dut.dropped(), 2u);
  int v = -1;
  for (int i = 0; i < 8; ++i) {
    ASSERT_TRUE(dut.pop(v));
    EXPECT_EQ(v, i);
  }
  EXPECT_FALSE(dut.pop(v));
}

TEST(SpscQueue, CrossThreadTransferIsComplete) {
  SpscQueue<std::uint64_t, 64> dut;
  constexpr std::uint64_t kCount = 100000;
  std::thread producer([&] {
    for (std::uint64_t i = 1; i <= kCount;) {
      if (dut.push(i)) ++i;
    }
  });
  std::uint64_t expected = 1, v = 0;
  while (expected <= kCount) {
    if (dut.pop(v)) {
      ASSERT_EQ(v, expected);
      ++expected;
    } else {
      dut.wait(std::chrono::milliseconds(1));
    }
  }
  producer.join();
}

// TimingHistogram: exact counts below and above the fine range, a true overflow bucket, sum and
// max, quantiles beyond the fine range.
#include <gtest/gtest.h>

#include <limits>

#include "server/realtime/timing_histogram.hpp"

using otolith::server::TimingHistogram;

TEST(TimingHistogram, KnownValuesGiveExactCountsSumMaxAndQuantilesAboveTheFineRange) {
  TimingHistogram<> h;                             // 1 µs bins to 20 ms, 1 ms bins to 1 s, overflow beyond
  for (int i = 0; i < 90; ++i) h.record(10000.5);  // 10 ms ticks
  for (int i = 0; i < 6; ++i) h.record(35500.0);   // 35.5 ms: above the fine range
  for (int i = 0; i < 3; ++i) h.record(250000.0);  // 250 ms
  h.record(5e6);                                   // 5 s: the overflow bucket
  EXPECT_EQ(h.count(), 100u);
  EXPECT_EQ(h.overflow(), 1u);
  EXPECT_DOUBLE_EQ(h.max(), 5e6);
  EXPECT_DOUBLE_EQ(h.sum(), 90 * 10000.5 + 6 * 35500.0 + 3 * 250000.0 + 5e6);
  // Cumulative counts at bin edges: nothing above 20 ms is counted below it.
  EXPECT_EQ(h.count_below(10000), 0u);
  EXPECT_EQ(h.count_below(10001), 90u);
  EXPECT_EQ(h.count_below(20000), 90u);
  EXPECT_EQ(h.count_below(35000), 90u);
  EXPECT_EQ(h.count_below(36000), 96u);
  EXPECT_EQ(h.count_below(250000), 96u);
  EXPECT_EQ(h.count_below(251000), 99u);
  EXPECT_EQ(h.count_below(1e6), 99u);  // the 5 s value only in +Inf (count)
  EXPECT_EQ(h.count_below(1e9), 99u);
  // Quantiles: upper bin edges, never above the maximum; beyond 20 ms when the data are.
  EXPECT_DOUBLE_EQ(h.quantile(0.5), 10001.0);
  EXPECT_DOUBLE_EQ(h.quantile(0.95), 36000.0);
  EXPECT_DOUBLE_EQ(h.quantile(0.98), 251000.0);
  EXPECT_DOUBLE_EQ(h.quantile(1.0), 5e6);  // in the overflow bucket: the maximum seen
}

TEST(TimingHistogram, EmptyNegativeAndNaNValues) {
  TimingHistogram<100> h;
  EXPECT_EQ(h.quantile(0.99), 0.0);
  h.record(-5.0);
  h.record(std::numeric_limits<double>::quiet_NaN());
  h.record(99.5);
  h.record(100.0);  // first coarse bin [100, 1100)
  EXPECT_EQ(h.count(), 4u);
  EXPECT_EQ(h.count_below(1), 2u);
  EXPECT_EQ(h.count_below(100), 3u);
  EXPECT_EQ(h.count_below(1100), 4u);
  EXPECT_EQ(h.overflow(), 0u);
  EXPECT_DOUBLE_EQ(h.quantile(1.0), 100.0);  // bin edge 1100 capped at the maximum
}

// Evaluation metrics on signals with known answers (docs/design/evaluation.md#signal-metrics).
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "controllers/evaluation/evaluation.hpp"
#include "controllers/evaluation/metrics.hpp"

namespace ev = otolith::evaluation;

namespace {
// A smooth, broadband test signal: filtered noise with a fixed seed.
std::vector<double> smooth_signal(std::size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  std::vector<double> v(n);
  double a = 0.0, b = 0.0;
  for (auto& x : v) {
    a += 0.05 * (noise(rng) - a);
    b += 0.05 * (a - b);
    x = b;
  }
  return v;
}
}  // namespace

TEST(Metrics, IdenticalSignalsHaveZeroRmseUnitCorrelationNoDelayUnitScale) {
  const auto v = smooth_signal(3000, 1);
  const auto m = ev::channel_metrics(v, v, 0.01);
  EXPECT_EQ(m.rmse, 0.0);
  EXPECT_NEAR(m.correlation, 1.0, 1e-12);
  EXPECT_EQ(m.delay_s, 0.0);
  EXPECT_NEAR(m.scale, 1.0, 1e-12);
}

TEST(Metrics, APureDelayIsMeasuredAsThatDelayAndAlignedCorrelationOne) {
  const auto v = smooth_signal(4000, 2);
  const int lag = 25;  // 0.25 s at 100 Hz: the platform is late
  std::vector<double> p(v.size(), 0.0);
  for (std::size_t i = lag; i < v.size(); ++i) p[i] = v[i - lag];
  const auto m = ev::channel_metrics(v, p, 0.01);
  EXPECT_NEAR(m.delay_s, 0.25, 1e-12);
  // Aligned by the measured delay, the two are the same signal: correlation 1.
  std::vector<double> va(v.begin(), v.end() - lag), pa(p.begin() + lag, p.end());
  EXPECT_NEAR(ev::pearson(va, pa), 1.0, 1e-12);
  // An early platform (negative delay) is found as well.
  std::vector<double> early(v.size(), 0.0);
  for (std::size_t i = 0; i + 40 < v.size(); ++i) early[i] = v[i + 40];
  EXPECT_NEAR(ev::channel_metrics(v, early, 0.01).delay_s, -0.40, 1e-12);
}

TEST(Metrics, AScaledCopyGivesThatScaleAndTheExactRmse) {
  const auto v = smooth_signal(3000, 3);
  std::vector<double> p(v.size());
  double sum_sq = 0.0;
  for (std::size_t i = 0; i < v.size(); ++i) {
    p[i] = 0.37 * v[i];
    sum_sq += v[i] * v[i];
  }
  const auto m = ev::channel_metrics(v, p, 0.01);
  EXPECT_NEAR(m.scale, 0.37, 1e-12);
  EXPECT_NEAR(m.correlation, 1.0, 1e-12);
  EXPECT_NEAR(m.rmse, 0.63 * std::sqrt(sum_sq / static_cast<double>(v.size())), 1e-12);
  // An inverted copy correlates −1 with a negative scale.
  for (auto& x : p) x = -x;
  EXPECT_NEAR(ev::pearson(v, p), -1.0, 1e-12);
  EXPECT_NEAR(ev::least_squares_scale(v, p), -0.37, 1e-12);
}

TEST(Metrics, ConstantSignalsHaveNoCorrelationRatherThanNaN) {
  const std::vector<double> zeros(100, 0.0), v = smooth_signal(100, 4);
  EXPECT_EQ(ev::pearson(zeros, v), 0.0);
  EXPECT_EQ(ev::least_squares_scale(zeros, v), 0.0);
}

TEST(Metrics, PercentileByNearestRank) {
  std::vector<double> v;
  for (int i = 1; i <= 100; ++i) v.push_back(i);
  EXPECT_EQ(ev::percentile(v, 0.5), 50.0);
  EXPECT_EQ(ev::percentile(v, 0.99), 99.0);
  EXPECT_EQ(ev::percentile(v, 1.0), 100.0);
}

TEST(Metrics, ADelayAtTheEdgeOfTheSearchWindowIsNotAMeasurement) {
  const auto v = smooth_signal(4000, 5);
  // A platform 1.5 s late: the peak of the ±1 s search sits at its edge.
  std::vector<double> late(v.size(), 0.0);
  for (std::size_t i = 150; i < v.size(); ++i) late[i] = v[i - 150];
  const auto m = ev::channel_metrics(v, late, 0.01);
  EXPECT_TRUE(m.delay_at_window_edge);
  EXPECT_FALSE(m.delay_measured());
  EXPECT_NEAR(m.delay_s, 1.0, 1e-12);
  // 0.99 s late is inside: measured.
  std::vector<double> inside(v.size(), 0.0);
  for (std::size_t i = 99; i < v.size(); ++i) inside[i] = v[i - 99];
  const auto n = ev::channel_metrics(v, inside, 0.01);
  EXPECT_FALSE(n.delay_at_window_edge);
  EXPECT_NEAR(n.delay_s, 0.99, 1e-12);
}

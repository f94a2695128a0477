// Fixed-bin histogram for loop timing: recording never allocates; percentiles are read off bins.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>

namespace otolith::server {

/// Microsecond values: 1 µs bins up to kBins µs, then 1 ms bins up to 1 s (kCoarseTopUs), then a
/// true overflow bucket for everything above (counted there, never folded into a lower bin).
/// Also keeps the sum and the maximum. Written by one thread; read (approximately) by others
/// through relaxed atomics.
template <std::size_t kBins = 20000>
class TimingHistogram {
 public:
  static constexpr double kFineTopUs = static_cast<double>(kBins);
  static constexpr double kCoarseWidthUs = 1000.0;
  static constexpr double kCoarseTopUs = 1e6;
  static constexpr std::size_t kCoarseBins = kBins >= 1000000 ? 0 : (1000000 - kBins + 999) / 1000;

  void record(double microseconds) {
    const double v = microseconds > 0 ? microseconds : 0.0;  // NaN counts as 0
    if (v < kFineTopUs) {
      fine_[static_cast<std::size_t>(v)].fetch_add(1, std::memory_order_relaxed);
    } else if (kCoarseBins > 0 && v < coarse_top()) {
      const auto bin = static_cast<std::size_t>((v - kFineTopUs) / kCoarseWidthUs);
      coarse_[bin < kCoarseBins ? bin : kCoarseBins - 1].fetch_add(1, std::memory_order_relaxed);
    } else {
      overflow_.fetch_add(1, std::memory_order_relaxed);
    }
    count_.fetch_add(1, std::memory_order_relaxed);
    sum_.store(sum_.load(std::memory_order_relaxed) + v, std::memory_order_relaxed);  // one writer
    if (v > max_.load(std::memory_order_relaxed)) max_.store(v, std::memory_order_relaxed);
  }

  /// Upper edge of the bin holding quantile q (0..1), in µs; the maximum seen when it falls in the
  /// overflow bucket (or when the maximum is below that edge).
  double quantile(double q) const {
    const std::uint64_t n = count_.load(std::memory_order_relaxed);
    if (n == 0) return 0.0;
    const double clamped = q < 0 ? 0 : (q > 1 ? 1 : q);
    const auto target = static_cast<std::uint64_t>(clamped * static_cast<double>(n - 1)) + 1;
    const double top = max();
    std::uint64_t seen = 0;
    for (std::size_t i = 0; i < kBins; ++i) {
      seen += fine_[i].load(std::memory_order_relaxed);
      if (seen >= target) return cap(static_cast<double>(i + 1), top);
    }
    for (std::size_t i = 0; i < kCoarseBins; ++i) {
      seen += coarse_[i].load(std::memory_order_relaxed);
      if (seen >= target) return cap(kFineTopUs + kCoarseWidthUs * static_cast<double>(i + 1), top);
    }
    return top;
  }

  std::uint64_t count() const { return count_.load(std::memory_order_relaxed); }
  double max() const { return max_.load(std::memory_order_relaxed); }
  /// Sum of every recorded value [µs] (Prometheus `_sum`).
  double sum() const { return sum_.load(std::memory_order_relaxed); }
  /// Values above the top bin (≥ 1 s).
  std::uint64_t overflow() const { return overflow_.load(std::memory_order_relaxed); }
  /// Upper edge of the binned range [µs]; values at or above it are in the overflow bucket.
  static constexpr double coarse_top() { return kFineTopUs + kCoarseWidthUs * static_cast<double>(kCoarseBins); }

  /// Count of values below `microseconds` (cumulative, for Prometheus buckets). Exact at bin edges:
  /// whole microseconds up to kBins, then kBins + n·1000 µs up to coarse_top(); above that it is
  /// every binned value (the overflow bucket only counts in `+Inf`).
  std::uint64_t count_below(double microseconds) const {
    std::uint64_t c = 0;
    for (std::size_t i = 0; i < kBins && static_cast<double>(i + 1) <= microseconds; ++i)
      c += fine_[i].load(std::memory_order_relaxed);
    for (std::size_t i = 0; i < kCoarseBins && kFineTopUs + kCoarseWidthUs * static_cast<double>(i + 1) <= microseconds;
         ++i)
      c += coarse_[i].load(std::memory_order_relaxed);
    return c;
  }

 private:
  static double cap(double edge, double top) { return edge < top ? edge : top; }

  std::array<std::atomic<std::uint32_t>, kBins> fine_{};
  std::array<std::atomic<std::uint32_t>, kCoarseBins> coarse_{};
  std::atomic<std::uint64_t> overflow_{0};
  std::atomic<std::uint64_t> count_{0};
  std::atomic<double> sum_{0.0};
  std::atomic<double> max_{0.0};
};

}  // namespace otolith::server

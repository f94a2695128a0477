// Fixed-bin histogram for loop timing: recording never allocates; percentiles are read off bins.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>

namespace otolith::server {

/// Microsecond values in 1 µs bins up to kBins−1 µs (the last bin holds everything beyond).
/// Written by one thread; read (approximately) by others through relaxed atomics.
template <std::size_t kBins = 20000>
class TimingHistogram {
 public:
  void record(double microseconds) {
    const double clamped = microseconds < 0 ? 0 : microseconds;
    const auto bin = clamped >= static_cast<double>(kBins - 1) ? kBins - 1 : static_cast<std::size_t>(clamped);
    bins_[bin].fetch_add(1, std::memory_order_relaxed);
    count_.fetch_add(1, std::memory_order_relaxed);
    if (clamped > max_.load(std::memory_order_relaxed)) max_.store(clamped, std::memory_order_relaxed);
  }
  /// Upper edge of the bin holding quantile q (0..1), in µs.
  double quantile(double q) const {
    const std::uint64_t n = count_.load(std::memory_order_relaxed);
    if (n == 0) return 0.0;
    const auto target = static_cast<std::uint64_t>(q * static_cast<double>(n - 1)) + 1;
    std::uint64_t seen = 0;
    for (std::size_t i = 0; i < kBins; ++i) {
      seen += bins_[i].load(std::memory_order_relaxed);
      if (seen >= target) return static_cast<double>(i + 1);
    }
    return static_cast<double>(kBins);
  }
  std::uint64_t count() const { return count_.load(std::memory_order_relaxed); }
  double max() const { return max_.load(std::memory_order_relaxed); }
  /// Count of values below `microseconds` (for Prometheus buckets).
  std::uint64_t count_below(double microseconds) const {
    std::uint64_t c = 0;
    for (std::size_t i = 0; i < kBins && static_cast<double>(i + 1) <= microseconds; ++i)
      c += bins_[i].load(std::memory_order_relaxed);
    return c;
  }

 private:
  std::array<std::atomic<std::uint32_t>, kBins> bins_{};
  std::atomic<std::uint64_t> count_{0};
  std::atomic<double> max_{0.0};
};

}  // namespace otolith::server

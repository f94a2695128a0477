#include "controllers/evaluation/metrics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace otolith::evaluation {
namespace {
void check_sizes(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.size() != b.size()) throw std::invalid_argument("metrics: signals of different lengths");
}
double mean(const std::vector<double>& v, std::size_t begin, std::size_t end) {
  double s = 0.0;
  for (std::size_t i = begin; i < end; ++i) s += v[i];
  return end > begin ? s / static_cast<double>(end - begin) : 0.0;
}
}  // namespace

double rmse(const std::vector<double>& vehicle, const std::vector<double>& platform) {
  check_sizes(vehicle, platform);
  if (vehicle.empty()) return 0.0;
  double s = 0.0;
  for (std::size_t i = 0; i < vehicle.size(); ++i) s += (platform[i] - vehicle[i]) * (platform[i] - vehicle[i]);
  return std::sqrt(s / static_cast<double>(vehicle.size()));
}

double pearson(const std::vector<double>& a, const std::vector<double>& b) {
  check_sizes(a, b);
  const double ma = mean(a, 0, a.size()), mb = mean(b, 0, b.size());
  double sab = 0.0, saa = 0.0, sbb = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    sab += (a[i] - ma) * (b[i] - mb);
    saa += (a[i] - ma) * (a[i] - ma);
    sbb += (b[i] - mb) * (b[i] - mb);
  }
  // Constant signals (e.g. no yaw in a straight-line test) have no defined correlation: report 0.
  const double tiny = 1e-24 * static_cast<double>(a.size());
  if (saa <= tiny || sbb <= tiny) return 0.0;
  return sab / std::sqrt(saa * sbb);
}

int cross_correlation_lag(const std::vector<double>& vehicle, const std::vector<double>& platform,
                          int max_lag_samples) {
  check_sizes(vehicle, platform);
  const auto n = static_cast<int>(vehicle.size());
  const double mv = mean(vehicle, 0, vehicle.size()), mp = mean(platform, 0, platform.size());
  // The standard (biased) cross-covariance estimate: sums over the overlap, divided by the full
  // length, so that short overlaps at large lags cannot produce spurious peaks.
  int best_lag = 0;
  double best = -std::numeric_limits<double>::infinity();
  for (int lag = -max_lag_samples; lag <= max_lag_samples; ++lag) {
    const int begin = std::max(0, -lag), end = std::min(n, n - lag);
    double c = 0.0;
    for (int i = begin; i < end; ++i) c += (vehicle[i] - mv) * (platform[i + lag] - mp);
    // Among equal peaks (within rounding) prefer the lag closest to zero.
    const double tolerance = 1e-12 * std::abs(best);
    if (lag == -max_lag_samples || c > best + tolerance ||
        (std::abs(c - best) <= tolerance && std::abs(lag) < std::abs(best_lag))) {
      best = c;
      best_lag = lag;
    }
  }
  return best_lag;
}

double least_squares_scale(const std::vector<double>& vehicle, const std::vector<double>& platform) {
  check_sizes(vehicle, platform);
  double svp = 0.0, svv = 0.0;
  for (std::size_t i = 0; i < vehicle.size(); ++i) {
    svp += vehicle[i] * platform[i];
    svv += vehicle[i] * vehicle[i];
  }
  return svv > 0.0 ? svp / svv : 0.0;
}

ChannelMetrics channel_metrics(const std::vector<double>& vehicle, const std::vector<double>& platform,
                               double sample_time_s, double max_lag_s) {
  ChannelMetrics m;
  m.rmse = rmse(vehicle, platform);
  m.correlation = pearson(vehicle, platform);
  const int max_lag = static_cast<int>(std::lround(max_lag_s / sample_time_s));
  const int lag = cross_correlation_lag(vehicle, platform, max_lag);
  m.delay_s = sample_time_s * lag;
  m.delay_at_window_edge = max_lag > 0 && std::abs(lag) >= max_lag;
  m.scale = least_squares_scale(vehicle, platform);
  return m;
}

double percentile(std::vector<double> values, double q) {
  if (values.empty()) return 0.0;
  std::sort(values.begin(), values.end());
  const auto rank = static_cast<std::size_t>(std::ceil(q * static_cast<double>(values.size())));
  return values[std::min(values.size() - 1, rank == 0 ? 0 : rank - 1)];
}

}  // namespace otolith::evaluation

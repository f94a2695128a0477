// Signal metrics of the evaluation (docs/design/evaluation.md#signal-metrics): how well the felt
// platform signal matches the felt vehicle signal. Plain functions on equally sampled series.
#pragma once

#include <vector>

namespace otolith::evaluation {

struct ChannelMetrics {
  double rmse = 0.0;         ///< root mean square of platform − vehicle
  double correlation = 0.0;  ///< Pearson, zero lag; 0 when either signal is constant
  double delay_s = 0.0;      ///< lag of the cross-correlation peak within ±max_lag (platform later: > 0)
  double scale = 0.0;        ///< least-squares gain of platform on vehicle: Σvp / Σv²; 0 if v ≡ 0
  /// The peak sits at the edge of the ±max_lag search window: the true lag is there or beyond, so
  /// delay_s is not a measurement (reported as null / "n/a"); delay_s then holds the edge, signed.
  bool delay_at_window_edge = false;
  bool delay_measured() const { return !delay_at_window_edge; }
};

double rmse(const std::vector<double>& vehicle, const std::vector<double>& platform);
double pearson(const std::vector<double>& a, const std::vector<double>& b);
/// Lag (in samples, platform behind vehicle positive) maximizing the normalized cross-correlation
/// of the mean-removed signals, searched over |lag| ≤ max_lag_samples.
int cross_correlation_lag(const std::vector<double>& vehicle, const std::vector<double>& platform, int max_lag_samples);
double least_squares_scale(const std::vector<double>& vehicle, const std::vector<double>& platform);

ChannelMetrics channel_metrics(const std::vector<double>& vehicle, const std::vector<double>& platform,
                               double sample_time_s, double max_lag_s = 1.0);

/// Percentile (0..1) by nearest rank on a copy.
double percentile(std::vector<double> values, double q);

}  // namespace otolith::evaluation

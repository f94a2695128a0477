// What a recorded session's rows say along its time axis, computed by the server so that no page
// has to: the algorithm segments (a new one where the algorithm changes) with each segment's §7
// metrics and felt score as `otolith eval` and the session's own metrics compute them, and the
// false cues of every row as spans per channel (the detector of controllers/evaluation, with the
// thresholds of the server's vestibular parameters). Fed row by row (the recorder, or the CSV of a
// recovered session); the metrics at the end.
#pragma once

#include <array>
#include <cstddef>
#include <limits>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "controllers/evaluation/metrics.hpp"
#include "controllers/vestibular/vestibular_model.hpp"

namespace otolith::server {

struct SessionSegment {
  std::string algorithm;
  double t0_s = 0.0, t1_s = 0.0;   ///< its first and last row (the CSV's t)
  std::size_t rows = 0;            ///< CSV rows
  std::size_t false_cue_rows = 0;  ///< rows with a false cue on any channel
  std::size_t active_rows = 0;     ///< ACTIVE rows paired with the next kept row: what the metrics cover
  std::array<evaluation::ChannelMetrics, 6> metrics{};
  double felt_score = std::numeric_limits<double>::quiet_NaN();  ///< NaN: no such rows
};

struct FalseCueSpan {
  int channel = 0;                ///< 0..5, order evaluation::kChannelNames
  double t0_s = 0.0, t1_s = 0.0;  ///< its first and last row
};

/// At most this many spans are kept per session (then false_cues_truncated).
constexpr std::size_t kMaxFalseCueSpans = 5000;

class SessionTimeline {
 public:
  explicit SessionTimeline(const vestibular::VestibularParameters& parameters);
  /// One CSV row: its time, algorithm and felt[12] (vehicle f, w, then platform f, w; SI units).
  void add_row(double t_s, const std::string& algorithm, const double* felt);
  /// The segment the last row belongs to (for the rows kept for the metrics).
  std::size_t segment() const { return segments_.empty() ? 0 : segments_.size() - 1; }
  /// The metrics per segment from the rows kept for the session's metrics: felt[c][k], active[k] and
  /// segment_of[k] per kept row k (each ACTIVE row against the next kept one, as the session's).
  void finish(const std::array<std::vector<double>, 12>& felt, const std::vector<unsigned char>& active,
              const std::vector<unsigned>& segment_of, double sample_time_s);

  const std::vector<SessionSegment>& segments() const { return segments_; }
  const std::vector<FalseCueSpan>& false_cues() const { return spans_; }
  bool false_cues_truncated() const { return truncated_; }

 private:
  vestibular::VestibularParameters parameters_;
  std::array<double, 6> threshold_{};
  std::vector<SessionSegment> segments_;
  std::vector<FalseCueSpan> spans_;
  std::array<long, 6> open_{-1, -1, -1, -1, -1, -1};  ///< index in spans_ of a channel's open span
  bool truncated_ = false;
};

/// {"segments": [{"algorithm", "t0_s", "t1_s", "rows", "false_cue_rows", "active_rows", "felt_score",
/// "metrics": {…as session_metrics_json}}], "false_cues": [{"channel": "f_x", "t0_s", "t1_s"}],
/// "false_cues_truncated"}: the sidecar and GET /api/sessions/{id}.
nlohmann::json session_timeline_json(const std::vector<SessionSegment>& segments,
                                     const std::vector<FalseCueSpan>& spans, bool truncated);
/// Reads back what session_timeline_json wrote; false when `j` has no "segments".
bool read_session_timeline(const nlohmann::json& j, std::vector<SessionSegment>& segments,
                           std::vector<FalseCueSpan>& spans, bool& truncated);

}  // namespace otolith::server

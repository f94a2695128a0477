#include "server/sessions/session_timeline.hpp"

#include <cmath>

#include "controllers/evaluation/evaluation.hpp"
#include "server/sessions/session_recorder.hpp"

namespace otolith::server {
using nlohmann::json;

SessionTimeline::SessionTimeline(const vestibular::VestibularParameters& parameters) : parameters_(parameters) {
  for (std::size_t c = 0; c < 6; ++c) threshold_[c] = evaluation::channel_threshold(parameters_, c);
}

void SessionTimeline::add_row(double t_s, const std::string& algorithm, const double* felt) {
  if (segments_.empty() || segments_.back().algorithm != algorithm) {
    SessionSegment s;
    s.algorithm = algorithm;
    s.t0_s = t_s;
    segments_.push_back(std::move(s));
  }
  SessionSegment& s = segments_.back();
  s.t1_s = t_s;
  ++s.rows;
  bool any = false;
  for (std::size_t c = 0; c < 6; ++c) {
    const bool cue = evaluation::is_false_cue(felt[c], felt[c + 6], threshold_[c]);
    any = any || cue;
    if (!cue) {
      open_[c] = -1;
    } else if (open_[c] >= 0) {
      spans_[static_cast<std::size_t>(open_[c])].t1_s = t_s;
    } else if (spans_.size() < kMaxFalseCueSpans) {
      open_[c] = static_cast<long>(spans_.size());
      spans_.push_back({static_cast<int>(c), t_s, t_s});
    } else {
      truncated_ = true;
    }
  }
  if (any) ++s.false_cue_rows;
}

void SessionTimeline::finish(const std::array<std::vector<double>, 12>& felt, const std::vector<unsigned char>& active,
                             const std::vector<unsigned>& segment_of, double sample_time_s) {
  // Kept rows come in time order, so each segment's kept rows are one range of them.
  std::size_t k = 0;
  const std::size_t n = std::min(active.size(), segment_of.size());
  while (k < n) {
    const unsigned seg = segment_of[k];
    std::array<std::vector<double>, 6> vehicle, platform;
    for (; k < n && segment_of[k] == seg; ++k) {
      if (!active[k] || k + 1 >= felt[0].size()) continue;
      for (std::size_t c = 0; c < 6; ++c) {
        vehicle[c].push_back(felt[c][k + 1]);
        platform[c].push_back(felt[c + 6][k]);
      }
    }
    if (seg >= segments_.size()) continue;
    SessionSegment& s = segments_[seg];
    s.active_rows = vehicle[0].size();
    for (std::size_t c = 0; c < 6; ++c)
      s.metrics[c] = evaluation::channel_metrics(vehicle[c], platform[c], sample_time_s);
    s.felt_score = vehicle[0].empty() ? std::numeric_limits<double>::quiet_NaN()
                                      : evaluation::felt_score(vehicle, platform, parameters_);
  }
}

json session_timeline_json(const std::vector<SessionSegment>& segments, const std::vector<FalseCueSpan>& spans,
                           bool truncated) {
  json list = json::array();
  for (const auto& s : segments)
    list.push_back({{"algorithm", s.algorithm},
                    {"t0_s", s.t0_s},
                    {"t1_s", s.t1_s},
                    {"rows", s.rows},
                    {"false_cue_rows", s.false_cue_rows},
                    {"active_rows", s.active_rows},
                    {"felt_score", std::isfinite(s.felt_score) ? json(s.felt_score) : json(nullptr)},
                    {"metrics", session_metrics_json(s.metrics, s.felt_score)}});
  json cues = json::array();
  for (const auto& f : spans)
    cues.push_back({{"channel", evaluation::kChannelNames[static_cast<std::size_t>(f.channel)]},
                    {"t0_s", f.t0_s},
                    {"t1_s", f.t1_s}});
  return {{"segments", list}, {"false_cues", cues}, {"false_cues_truncated", truncated}};
}

namespace {
double number(const json& j, const char* key) {
  const auto it = j.find(key);
  return it != j.end() && it->is_number() ? it->get<double>() : std::numeric_limits<double>::quiet_NaN();
}
}  // namespace

bool read_session_timeline(const json& j, std::vector<SessionSegment>& segments, std::vector<FalseCueSpan>& spans,
                           bool& truncated) {
  const auto seg = j.find("segments");
  if (seg == j.end() || !seg->is_array()) return false;
  segments.clear();
  spans.clear();
  for (const auto& e : *seg) {
    if (!e.is_object()) continue;
    SessionSegment s;
    s.algorithm = e.value("algorithm", std::string());
    s.t0_s = number(e, "t0_s");
    s.t1_s = number(e, "t1_s");
    s.rows = e.value("rows", std::size_t{0});
    s.false_cue_rows = e.value("false_cue_rows", std::size_t{0});
    s.active_rows = e.value("active_rows", std::size_t{0});
    s.felt_score = number(e, "felt_score");
    if (const auto m = e.find("metrics"); m != e.end() && m->is_object())
      for (std::size_t c = 0; c < 6; ++c) {
        const auto it = m->find(evaluation::kChannelNames[c]);
        if (it == m->end() || !it->is_object()) continue;
        s.metrics[c] = {number(*it, "rmse"), number(*it, "correlation"), number(*it, "delay_s"), number(*it, "scale"),
                        it->value("delay_at_window_edge", false)};
      }
    segments.push_back(std::move(s));
  }
  if (const auto f = j.find("false_cues"); f != j.end() && f->is_array())
    for (const auto& e : *f) {
      if (!e.is_object() || spans.size() >= kMaxFalseCueSpans) continue;
      const std::string name = e.value("channel", std::string());
      for (std::size_t c = 0; c < 6; ++c)
        if (name == evaluation::kChannelNames[c])
          spans.push_back({static_cast<int>(c), number(e, "t0_s"), number(e, "t1_s")});
    }
  truncated = j.value("false_cues_truncated", false);
  return true;
}

}  // namespace otolith::server

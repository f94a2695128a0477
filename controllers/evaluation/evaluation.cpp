#include "controllers/evaluation/evaluation.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

namespace otolith::evaluation {
namespace {
double channel(const vestibular::Sensation& s, std::size_t c) {
  return c < 3 ? s.specific_force(static_cast<Eigen::Index>(c)) : s.angular_velocity(static_cast<Eigen::Index>(c - 3));
}
}  // namespace

const char* window_name(MetricsWindow window) {
  switch (window) {
    case MetricsWindow::kActive:
      return "active";
    case MetricsWindow::kAll:
      return "all";
  }
  return "?";
}

double channel_threshold(const vestibular::VestibularParameters& p, std::size_t c) {
  return c < 3 ? p.otolith[c].threshold_m_s2 : p.canal[c - 3].threshold_rad_s;
}

double felt_score(const std::vector<SampleRecord>& samples, const vestibular::VestibularParameters& p) {
  double sum = 0.0;
  std::size_t n = 0;
  for (const SampleRecord& r : samples) {
    if (!r.in_window) continue;
    ++n;
    for (std::size_t c = 0; c < 6; ++c) {
      const double e = (channel(r.felt_platform, c) - channel(r.felt_vehicle, c)) / channel_threshold(p, c);
      sum += e * e;
    }
  }
  return n == 0 ? 0.0 : std::sqrt(sum / (6.0 * static_cast<double>(n)));
}

double felt_score(const std::array<std::vector<double>, 6>& vehicle, const std::array<std::vector<double>, 6>& platform,
                  const vestibular::VestibularParameters& p) {
  double sum = 0.0;
  std::size_t n = 0;
  for (std::size_t c = 0; c < 6; ++c) {
    if (vehicle[c].size() != platform[c].size() || vehicle[c].size() != vehicle[0].size())
      throw std::invalid_argument("felt_score: series of different lengths");
    for (std::size_t k = 0; k < vehicle[c].size(); ++k) {
      const double e = (platform[c][k] - vehicle[c][k]) / channel_threshold(p, c);
      sum += e * e;
    }
    n += vehicle[c].size();
  }
  return n == 0 ? 0.0 : std::sqrt(sum / static_cast<double>(n));
}

std::shared_ptr<const std::vector<cueing::CueInput>> drive_at_head(const std::vector<VehicleSample>& motion,
                                                                   const Vec3& vehicle_head_offset_m) {
  auto drive = std::make_shared<std::vector<cueing::CueInput>>();
  drive->reserve(motion.size());
  for (const VehicleSample& s : motion) drive->push_back(cueing::vehicle_at_head(s, vehicle_head_offset_m));
  return drive;
}

bool is_false_cue(double felt_vehicle, double felt_platform, double threshold) {
  const bool platform_felt = std::abs(felt_platform) > threshold;
  const bool vehicle_felt = std::abs(felt_vehicle) > threshold;
  if (!platform_felt) return false;
  return !vehicle_felt || (felt_vehicle > 0) != (felt_platform > 0);
}

namespace {
template <typename Counted>
FalseCueCount count_false_cues_of(const std::vector<SampleRecord>& samples, const vestibular::VestibularParameters& p,
                                  Counted counted) {
  FalseCueCount count;
  for (const SampleRecord& r : samples) {
    if (!counted(r)) continue;
    bool any = false;
    for (std::size_t c = 0; c < 6; ++c) {
      if (is_false_cue(channel(r.felt_vehicle, c), channel(r.felt_platform, c), channel_threshold(p, c))) {
        ++count.by_channel[c];
        any = true;
      }
    }
    count.samples += any ? 1 : 0;
  }
  return count;
}
}  // namespace

FalseCueCount count_false_cues(const std::vector<SampleRecord>& samples, const vestibular::VestibularParameters& p) {
  return count_false_cues_of(samples, p, [](const SampleRecord& r) { return r.in_window; });
}

FalseCueCount count_engaging_false_cues(const std::vector<SampleRecord>& samples,
                                        const vestibular::VestibularParameters& p) {
  return count_false_cues_of(samples, p, [](const SampleRecord& r) { return r.mode == cueing::CueingMode::kEngaging; });
}

std::optional<double> gap_closed(double score, double classical_score, double oracle_score) {
  if (!std::isfinite(score) || !std::isfinite(classical_score) || !std::isfinite(oracle_score)) return std::nullopt;
  const double gap = classical_score - oracle_score;
  // Equal references (within rounding of the scores themselves): there is no gap to close.
  if (std::abs(gap) <= 1e-12 * std::max(std::abs(classical_score), std::abs(oracle_score))) return std::nullopt;
  return (classical_score - score) / gap;
}

std::optional<GapReference> assign_gap_closed(std::vector<AlgorithmEvaluation>& results, const GapReferences& refs) {
  auto score_of = [&](const std::optional<std::size_t>& index,
                      const std::optional<double>& score) -> std::optional<double> {
    if (index && *index < results.size()) return results[*index].felt_score;
    return score;
  };
  const std::optional<double> classical = score_of(refs.classical, refs.classical_score);
  const std::optional<double> oracle = score_of(refs.oracle, refs.oracle_score);
  const std::optional<double> oracle_free = score_of(refs.oracle_free, refs.oracle_free_score);
  if (!classical || (!oracle && !oracle_free)) return std::nullopt;
  GapReference ref;
  ref.classical_felt_score = *classical;
  ref.oracle_felt_score = oracle;
  ref.oracle_free_felt_score = oracle_free;
  ref.classical_is_a_result = refs.classical && *refs.classical < results.size();
  ref.oracle_is_a_result = oracle && refs.oracle && *refs.oracle < results.size();
  ref.oracle_free_is_a_result = oracle_free && refs.oracle_free && *refs.oracle_free < results.size();
  for (std::size_t i = 0; i < results.size(); ++i) {
    AlgorithmEvaluation& r = results[i];
    const bool is_oracle = ref.oracle_is_a_result && *refs.oracle == i;
    const bool is_oracle_free = ref.oracle_free_is_a_result && *refs.oracle_free == i;
    r.gap_closed = oracle && !is_oracle ? gap_closed(r.felt_score, *classical, *oracle) : std::nullopt;
    r.gap_closed_free =
        oracle_free && !is_oracle_free ? gap_closed(r.felt_score, *classical, *oracle_free) : std::nullopt;
  }
  return ref;
}

AlgorithmEvaluation evaluate(const std::vector<VehicleSample>& motion,
                             std::unique_ptr<cueing::MotionCueingAlgorithm> configured_algorithm,
                             const EvaluationSettings& settings) {
  AlgorithmEvaluation result;
  result.algorithm = std::string(configured_algorithm->name());
  result.window = settings.window;
  const double dt = settings.context.sample_time_s;
  configured_algorithm->set_known_drive(drive_at_head(motion, settings.engine.vehicle_head_offset_m));
  cueing::CueingEngine engine(settings.context, settings.engine, std::move(configured_algorithm));
  // The run engages with the drive's first sample, as an operator would on a rig that does not
  // engage by itself (engage.auto_engage false): the drive is what is evaluated, not the wait.
  engine.request_engage();
  PerceptionMonitor linear(settings.context.vestibular, dt, settings.simulator_head_offset_m, false);

  // The platform's state at t_0 (before the first tick: the engine's initial, neutral state); after
  // tick k, its state at t_(k+1).
  PlatformState platform_now = engine.output().command;
  cueing::CueingMode mode_now = engine.output().mode;
  bool limiter_now = false;

  result.samples.reserve(motion.size());
  std::vector<double> step_us;
  step_us.reserve(motion.size());
  // What the algorithm predicted at each planning step (the tick it planned at, the prediction).
  struct Planned {
    std::size_t tick;
    prediction::Predictor predictor;
    std::array<Eigen::Matrix<double, 6, 1>, 4> felt;
    std::array<bool, 4> has;
  };
  std::vector<Planned> planned;
  std::uint64_t planned_steps = 0;
  prediction::VehiclePreview preview;
  const prediction::PredictionStatus* status = nullptr;
  for (std::size_t k = 0; k < motion.size(); ++k) {
    const VehicleSample& sample = motion[k];
    // The record of t_k: the vehicle at t_k against the platform at t_k.
    SampleRecord r;
    r.t = sample.t;
    const Felt& felt =
        linear.step(cueing::vehicle_at_head(sample, settings.engine.vehicle_head_offset_m), platform_now);
    r.felt_vehicle = felt.vehicle;
    r.felt_platform = felt.platform;
    r.command = platform_now;
    r.mode = mode_now;
    r.limiter_active = limiter_now;
    r.in_window = settings.window == MetricsWindow::kAll || mode_now == cueing::CueingMode::kActive;
    result.samples.push_back(r);

    // The VehicleState of this tick (sequence k + 1, stamp t_k) and, with a preview, the drive's own
    // future as a simulator publishes it with that state.
    prediction::FutureView future;
    future.state_sequence = k + 1;
    future.state_stamp_ns = std::llround(sample.t * 1e9);
    if (settings.preview_s > 0.0) {
      preview = prediction::preview_of_drive(motion, k, settings.preview_s, settings.preview_spacing_s,
                                             future.state_sequence, future.state_stamp_ns);
      future.preview = &preview;
    }
    const auto start = std::chrono::steady_clock::now();
    const cueing::EngineOutput& out = engine.step(&sample, true, &future);
    step_us.push_back(std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start).count());
    if (const prediction::PredictionStatus* st = engine.algorithm().prediction_status();
        st != nullptr && st->steps != planned_steps) {
      status = st;
      planned_steps = st->steps;
      planned.push_back(Planned{k, st->predictor, st->felt_ahead, st->has_ahead});
    }
    platform_now = out.command;
    mode_now = out.mode;
    limiter_now = out.limiter_active;

    // Box violations where the box is enforced (workspace actuators may leave it; legs: leg_metrics).
    result.violations += platform::enforces_box(settings.context.workspace) &&
                                 platform::check(out.command, settings.context.limits).has_value()
                             ? 1
                             : 0;
    result.limiter_active_samples += out.limiter_active ? 1 : 0;
    const platform::Usage u = platform::usage(out.command, settings.context.limits);
    for (std::size_t i = 0; i < kDofCount; ++i) {
      result.workspace.position[i] = std::max(result.workspace.position[i], u.position[i]);
      result.workspace.velocity[i] = std::max(result.workspace.velocity[i], u.velocity[i]);
      result.workspace.acceleration[i] = std::max(result.workspace.acceleration[i], u.acceleration[i]);
    }
  }

  for (const SampleRecord& r : result.samples) result.window_samples += r.in_window ? 1 : 0;
  for (std::size_t c = 0; c < 6; ++c) {
    std::vector<double> v, p;
    v.reserve(result.window_samples);
    p.reserve(result.window_samples);
    for (const SampleRecord& r : result.samples) {
      if (!r.in_window) continue;
      v.push_back(channel(r.felt_vehicle, c));
      p.push_back(channel(r.felt_platform, c));
    }
    result.channels[c] = channel_metrics(v, p, dt);
  }
  const FalseCueCount cues = count_false_cues(result.samples, settings.context.vestibular);
  result.false_cues = cues.samples;
  result.channel_false_cues = cues.by_channel;
  const FalseCueCount engaging = count_engaging_false_cues(result.samples, settings.context.vestibular);
  result.engaging_false_cues = engaging.samples;
  result.engaging_channel_false_cues = engaging.by_channel;
  result.felt_score = felt_score(result.samples, settings.context.vestibular);
  if (status != nullptr) {
    // Prediction: the source followed, and the error against the felt vehicle τ later.
    std::array<std::size_t, prediction::kPredictorCount> steps{};
    std::size_t in_window = 0;
    for (const Planned& p : planned)
      if (result.samples[p.tick].in_window) ++steps[static_cast<std::size_t>(p.predictor)], ++in_window;
    std::size_t most = 0;
    for (std::size_t i = 0; i < steps.size(); ++i) {
      result.predictor_share[i] = in_window > 0 ? static_cast<double>(steps[i]) / static_cast<double>(in_window) : 0.0;
      if (steps[i] > steps[most]) most = i;
    }
    result.predictor = static_cast<prediction::Predictor>(most);
    result.preview_verdicts = status->preview_verdicts;
    for (std::size_t j = 0; j < prediction::PredictionStatus::kAheadS.size(); ++j) {
      PredictionError e;
      e.ahead_s = prediction::PredictionStatus::kAheadS[j];
      const auto ahead = static_cast<std::size_t>(std::llround(e.ahead_s / dt));
      double total = 0.0;
      std::array<double, 6> sum{};
      for (const Planned& p : planned) {
        const std::size_t target = p.tick + ahead;
        if (!p.has[j] || target >= result.samples.size() || !result.samples[p.tick].in_window ||
            !result.samples[target].in_window)
          continue;
        ++e.samples;
        for (std::size_t c = 0; c < 6; ++c) {
          const double err = p.felt[j](static_cast<Eigen::Index>(c)) - channel(result.samples[target].felt_vehicle, c);
          sum[c] += err * err;
          const double normalised = err / channel_threshold(settings.context.vestibular, c);
          total += normalised * normalised;
        }
      }
      if (e.samples > 0) {
        const double n = static_cast<double>(e.samples);
        e.felt_rmse = std::sqrt(total / (6.0 * n));
        for (std::size_t c = 0; c < 6; ++c) e.channel_rmse[c] = std::sqrt(sum[c] / n);
      }
      result.prediction_error.push_back(e);
    }
  }
  result.step_time_median_us = percentile(step_us, 0.5);
  result.step_time_p99_us = percentile(step_us, 0.99);
  result.step_time_max_us = step_us.empty() ? 0.0 : percentile(step_us, 1.0);
  return result;
}

}  // namespace otolith::evaluation

// Offline evaluation of one algorithm on one vehicle motion (docs/design/evaluation.md): runs the
// same CueingEngine the server runs, tick by tick at the loop rate, and scores what the driver
// feels. Deterministic: same input and configuration, same result (timing aside).
//
// Alignment: the command computed at tick k is the platform's state at t_(k+1) (the limiter's state
// at the end of the step), so it is compared with the vehicle sample at t_(k+1); the platform's
// state at t_0 is the engine's initial (neutral) state.
// Window: the signal metrics, the felt score and the false cues cover the ACTIVE part of the run by
// default (the engage fade is not the algorithm's doing), every sample on request. The safety
// figures (workspace usage, violations, limiter activity) and the step times always cover every tick.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "controllers/evaluation/metrics.hpp"
#include "controllers/evaluation/perception.hpp"
#include "controllers/supervisor/cueing_engine.hpp"

namespace otolith::evaluation {

/// Channel order of the metrics: felt f_x f_y f_z, then felt ω_x ω_y ω_z.
inline constexpr std::array<const char*, 6> kChannelNames = {"f_x", "f_y", "f_z", "w_x", "w_y", "w_z"};

/// Which samples the signal metrics, the felt score and the false cues cover.
enum class MetricsWindow : std::uint8_t {
  kActive,  ///< the samples whose platform state was commanded in ACTIVE mode (default)
  kAll,     ///< every sample of the run
};
const char* window_name(MetricsWindow window);  ///< "active", "all"

struct EvaluationSettings {
  cueing::CueingContext context;
  cueing::EngineSettings engine;
  Vec3 simulator_head_offset_m{0.0, 0.0, -1.0};
  MetricsWindow window = MetricsWindow::kActive;
  /// The simulator's preview (`otolith eval --preview`): with every sample the engine is handed the
  /// drive's own future this far ahead [s] (0: none), a point every preview_spacing_s, as
  /// `otolith sim --preview` publishes it (prediction::preview_of_drive).
  double preview_s = 0.0;
  double preview_spacing_s = 0.05;
};

/// How well an algorithm that predicts the car (the MPC) predicted what its driver feels τ ahead:
/// its reference at τ against the felt vehicle signal τ later, over the planning steps whose tick
/// and target are both in the window.
struct PredictionError {
  double ahead_s = 0.0;
  std::size_t samples = 0;               ///< planning steps compared (0: beyond the horizon)
  double felt_rmse = 0.0;                ///< √(mean over steps and channels of (e/threshold)²), as the felt score
  std::array<double, 6> channel_rmse{};  ///< per channel, in its own unit (order kChannelNames)
};

/// One instant t_k of the run, aligned: the vehicle at t_k and the platform's state at t_k.
struct SampleRecord {
  double t = 0.0;
  vestibular::Sensation felt_vehicle;                     ///< linear model, at the vehicle driver's head
  vestibular::Sensation felt_platform;                    ///< linear model, at the simulator driver's head
  PlatformState command;                                  ///< the platform's state at t: the command of tick k − 1
  cueing::CueingMode mode = cueing::CueingMode::kParked;  ///< of the tick that commanded it
  bool limiter_active = false;                            ///< the limiter acted on that tick
  bool in_window = true;                                  ///< covered by the metrics (see MetricsWindow)
};

struct AlgorithmEvaluation {
  std::string algorithm;
  MetricsWindow window = MetricsWindow::kActive;
  std::size_t window_samples = 0;          ///< samples the windowed figures cover
  std::array<ChannelMetrics, 6> channels;  ///< over the window
  platform::Usage workspace;               ///< peak |q| / limit per DOF, every tick
  int violations = 0;                      ///< ticks with any commanded quantity beyond its limit
  int false_cues = 0;                      ///< samples of the window with a false cue on any channel
  std::array<int, 6> channel_false_cues{};
  /// The samples commanded while ENGAGING with a false cue on any channel, and per channel, in any
  /// window: the engage fade is not in the default window, a false cue there is still felt.
  int engaging_false_cues = 0;
  std::array<int, 6> engaging_channel_false_cues{};
  double felt_score = 0.0;  ///< over the window, docs/design/evaluation.md#felt-score
  /// (score_classical − score) / (score_classical − score_oracle) against the rules oracle (the
  /// physical limit under the rules, docs/design/evaluation.md#gap-closed) when the oracles were evaluated; empty
  /// otherwise, for that oracle itself and when the two references have the same score.
  std::optional<double> gap_closed;
  /// The same against the unconstrained oracle (empty for that oracle itself).
  std::optional<double> gap_closed_free;
  int limiter_active_samples = 0;  ///< ticks where the safety limiter changed the request
  double step_time_median_us = 0.0, step_time_p99_us = 0.0, step_time_max_us = 0.0;
  std::vector<SampleRecord> samples;
  /// An algorithm that predicts the car: the source its reference followed over most planning
  /// steps of the window, the share of those steps per source (order prediction::Predictor), the
  /// previews by verdict and the prediction error at PredictionStatus::kAheadS. Empty otherwise.
  std::optional<prediction::Predictor> predictor;
  std::array<double, prediction::kPredictorCount> predictor_share{};
  std::array<std::uint64_t, prediction::kPreviewVerdictCount> preview_verdicts{};
  std::vector<PredictionError> prediction_error;
};

/// `motion` must be sampled at the loop rate (1 / context.sample_time_s), starting at t = 0.
AlgorithmEvaluation evaluate(const std::vector<VehicleSample>& motion,
                             std::unique_ptr<cueing::MotionCueingAlgorithm> configured_algorithm,
                             const EvaluationSettings& settings);

/// The felt score (docs/design/evaluation.md#felt-score) of the samples in the window
/// (`in_window`): √(mean over samples and the six channels of ((felt platform − felt vehicle) /
/// threshold)²), thresholds of the vestibular parameters. 0 without samples.
double felt_score(const std::vector<SampleRecord>& samples, const vestibular::VestibularParameters& parameters);

/// The whole drive as the engine gives it to its algorithm (moved to the vehicle driver's head, not
/// faded), one entry per sample: what evaluate() hands to set_known_drive().
std::shared_ptr<const std::vector<cueing::CueInput>> drive_at_head(const std::vector<VehicleSample>& motion,
                                                                   const Vec3& vehicle_head_offset_m);

/// The same over plain series: vehicle[c][k], platform[c][k] per channel c (order kChannelNames).
double felt_score(const std::array<std::vector<double>, 6>& vehicle, const std::array<std::vector<double>, 6>& platform,
                  const vestibular::VestibularParameters& parameters);

/// The perception threshold of channel c (0..5, order kChannelNames) [T Tables 3.1, 3.2].
double channel_threshold(const vestibular::VestibularParameters& parameters, std::size_t c);

/// Whether a felt platform signal is a false cue against the felt vehicle signal of the same
/// channel and instant. The detector (docs/design/evaluation.md#false-cues): a signal is perceived
/// when the linear vestibular model's felt signal (f̂, ω̂ — the signals the felt score compares)
/// exceeds the channel's perception threshold in magnitude. Both models have a mid-band gain of ≈ 1
/// (otolith K·τ_A/τ_L = 0.99 between the 1/τ_L and 1/τ_S corners, canal ≈ 1 between 1/T_L and
/// 1/T_S), so the threshold keeps its meaning for the short stimuli at which thresholds are
/// measured, and the fast dynamics are not hidden behind the otolith's slow mechanical stage (a
/// threshold after that stage perceives a 0.5 m/s² step only after 2.9 s). False: perceived on the
/// platform but not in the car, or perceived in both with opposite signs. A missing cue is not a
/// false one.
bool is_false_cue(double felt_vehicle, double felt_platform, double threshold);

struct FalseCueCount {
  int samples = 0;  ///< samples with a false cue on any channel
  std::array<int, 6> by_channel{};
};
/// The false cues of the samples in the window (`in_window`), per channel and in total.
FalseCueCount count_false_cues(const std::vector<SampleRecord>& samples,
                               const vestibular::VestibularParameters& parameters);
/// The false cues of the samples commanded while ENGAGING (`mode`), in or out of the window.
FalseCueCount count_engaging_false_cues(const std::vector<SampleRecord>& samples,
                                        const vestibular::VestibularParameters& parameters);

/// The share of the way from the classical washout to the oracle (the physical limit) that an
/// algorithm with felt score `score` covers: (classical − score) / (classical − oracle). Empty when
/// the two references have the same score (nothing to close) or any score is not finite.
std::optional<double> gap_closed(double score, double classical_score, double oracle_score);

/// What gap_closed and gap_closed_free were measured against.
struct GapReference {
  double classical_felt_score = 0.0;
  std::optional<double> oracle_felt_score;       ///< the rules oracle's (gap_closed)
  std::optional<double> oracle_free_felt_score;  ///< the unconstrained oracle's (gap_closed_free)
  bool classical_is_a_result = false;            ///< false: evaluated for the reference only, not a result
  bool oracle_is_a_result = false, oracle_free_is_a_result = false;
};

/// Where each reference comes from: a result (its index in `results`) or a score evaluated on the
/// same drive for the reference only.
struct GapReferences {
  std::optional<std::size_t> classical, oracle, oracle_free;               ///< indices of results
  std::optional<double> classical_score, oracle_score, oracle_free_score;  ///< reference-only scores
};

/// Sets gap_closed (against the rules oracle) and gap_closed_free (the unconstrained one) on every
/// result but that oracle itself. Empty (and nothing set) without a classical reference or without
/// either oracle; a missing oracle leaves its share unset.
std::optional<GapReference> assign_gap_closed(std::vector<AlgorithmEvaluation>& results,
                                              const GapReferences& references);

}  // namespace otolith::evaluation

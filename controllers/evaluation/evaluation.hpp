// Offline evaluation of one algorithm on one vehicle motion (algorithms.md §7): runs the same
// CueingEngine the server runs, tick by tick at the loop rate, and scores what the driver feels.
// Deterministic: same input and configuration, same result (timing aside).
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "controllers/evaluation/metrics.hpp"
#include "controllers/evaluation/perception.hpp"
#include "controllers/supervisor/cueing_engine.hpp"

namespace otolith::evaluation {

/// Channel order of the metrics: felt f_x f_y f_z, then felt ω_x ω_y ω_z.
inline constexpr std::array<const char*, 6> kChannelNames = {"f_x", "f_y", "f_z", "w_x", "w_y", "w_z"};

struct EvaluationSettings {
  cueing::CueingContext context;
  cueing::EngineSettings engine;
  Vec3 simulator_head_offset_m{0.0, 0.0, -1.0};
};

struct SampleRecord {
  double t = 0.0;
  vestibular::Sensation felt_vehicle;   ///< linear model, at the vehicle driver's head
  vestibular::Sensation felt_platform;  ///< linear model, at the simulator driver's head
  PlatformState command;
  cueing::CueingMode mode = cueing::CueingMode::kParked;
  bool limiter_active = false;
};

struct AlgorithmEvaluation {
  std::string algorithm;
  std::array<ChannelMetrics, 6> channels;
  platform::Usage workspace;           ///< peak |q| / limit per DOF
  int violations = 0;                  ///< samples with any commanded quantity beyond its limit
  int false_cues = 0;                  ///< samples with a false cue on any channel (thresholded model)
  std::array<int, 6> channel_false_cues{};
  double felt_score = 0.0;             ///< √(mean over samples and channels of (e/threshold)²), interfaces.md §4
  int limiter_active_samples = 0;      ///< samples where the safety limiter changed the request
  double step_time_median_us = 0.0, step_time_p99_us = 0.0, step_time_max_us = 0.0;
  std::vector<SampleRecord> samples;
};

/// `motion` must be sampled at the loop rate (1 / context.sample_time_s), starting at t = 0.
AlgorithmEvaluation evaluate(const std::vector<VehicleSample>& motion,
                             std::unique_ptr<cueing::MotionCueingAlgorithm> configured_algorithm,
                             const EvaluationSettings& settings);

/// The felt score (interfaces.md §4) of these samples: √(mean over samples and the six channels of
/// ((felt platform − felt vehicle) / threshold)²), thresholds of the vestibular parameters.
double felt_score(const std::vector<SampleRecord>& samples, const vestibular::VestibularParameters& parameters);

/// Whether a platform sensation is a false cue against the vehicle's, given each one's excess over
/// the perception threshold (thresholded model): perceived on the platform but not in the car, or
/// perceived in both with opposite signs.
bool is_false_cue(double felt_vehicle, double felt_platform);

}  // namespace otolith::evaluation

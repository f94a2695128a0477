// The car's future from the best source there is (docs/design/prediction.md), for the MPC's
// reference: the simulator's preview where it is fresh and consistent with the present, else route
// memory as far as it is trusted, else the MPC's own model (with the pedal model inside it when the
// driver's inputs arrive). Each source's share moves towards 1 when it is usable and towards 0 when
// it is not over blend_time_s (the route's is its confidence), so the reference never switches
// source in one step. observe() runs every loop tick; fill() at every MPC step. configure()
// allocates; nothing else does.
#pragma once

#include <Eigen/Dense>
#include <array>
#include <cstdint>
#include <memory>

#include "controllers/prediction/pedal_model.hpp"
#include "controllers/prediction/route_memory.hpp"
#include "controllers/prediction/vehicle_preview.hpp"

namespace otolith::prediction {

/// Which source the reference follows (the one with the largest share).
enum class Predictor : std::uint8_t { kModel = 0, kPedals, kRoute, kPreview };
inline constexpr std::size_t kPredictorCount = 4;
const char* predictor_name(Predictor predictor);  ///< "model", "pedals", "route", "preview"

/// What became of the newest preview.
enum class PreviewVerdict : std::uint8_t {
  kNone = 0,      ///< none received (or previews not used)
  kUsed,          ///< fresh and consistent with the present
  kStale,         ///< refers to a state too old (or too new) for the sample in use
  kInconsistent,  ///< its start disagrees with the present beyond the tolerance, or an unknown state
  kImplausible,   ///< non-finite, times not increasing, beyond the bounds of a VehicleState
};
inline constexpr std::size_t kPreviewVerdictCount = 5;
const char* preview_verdict_name(PreviewVerdict verdict);  ///< "none", "used", "stale", "inconsistent", "implausible"

/// What the engine hands an algorithm before every tick's update (MotionCueingAlgorithm::observe_future).
struct FutureView {
  const VehiclePreview* preview = nullptr;  ///< the newest preview received, at the driver's head; null: none
  std::uint64_t state_sequence = 0;         ///< sequence number of the VehicleState in use
  std::int64_t state_stamp_ns = 0;          ///< its stamp_ns
  /// The engage fade of the algorithm's input (CueingEngine: 0..1, 1 once active) and its rate
  /// (1/engage_time_s while it runs, 0 after): route memory fades its lap's samples as the present's
  /// will be at their time, as the engine fades the preview's.
  double input_fade = 1.0, fade_rate_per_s = 0.0;
};

struct PredictionSettings {
  bool use_preview = true, use_route = true, use_pedals = true;
  double blend_time_s = 0.5;       ///< a source's share goes from 0 to 1 (or back) in this time
  double preview_max_age_s = 0.1;  ///< the preview's state at most this much older (or newer) than the one in use
  double preview_force_tolerance_m_s2 = 1.5;  ///< its start against the present, per axis
  double preview_rate_tolerance_rad_s = 0.07;
  double preview_force_allowance_m_s3 = 20.0;  ///< … plus this per second its first sample lies ahead
  double preview_rate_allowance_rad_s2 = 0.5;
  PedalModelParameters pedals;
  RouteSettings route;
};

/// What the predicting algorithm reports after each planning step (telemetry, `otolith eval`).
struct PredictionStatus {
  std::uint64_t steps = 0;                  ///< planning steps so far
  Predictor predictor = Predictor::kModel;  ///< the source with the largest share at the last one
  double preview_weight = 0.0, route_weight = 0.0, pedal_weight = 0.0;
  double route_confidence = 0.0;
  PreviewVerdict preview = PreviewVerdict::kNone;
  std::array<std::uint64_t, kPreviewVerdictCount> preview_verdicts{};  ///< previews per verdict (at arrival)
  std::array<std::uint64_t, kPredictorCount> steps_by_predictor{};
  /// The car's felt signals predicted at kAheadS ahead (f̂ then ω̂, the evaluator's channel order).
  static constexpr std::array<double, 4> kAheadS = {0.25, 0.5, 1.0, 2.0};
  std::array<Eigen::Matrix<double, 6, 1>, 4> felt_ahead{};
  std::array<bool, 4> has_ahead{};
};

/// Where the preview's share ends in a fill(): from `column` on (τ beyond its last point) out holds
/// none of it, and the caller continues the preview's share (`weight`) from its last point `last`
/// with its own model (docs/design/prediction.md#the-simulators-preview). `mean`: the running mean
/// handed to fill() advanced through the preview up to its end (what the model's mean would be
/// there). `force_x_held`: what its last f_x settles to beyond the end, the car's acceleration along
/// its path there (from the preview's velocities) plus gravity's share at its pitch, g·sin θ: the
/// rest of f_x (at the head mostly the lever arm on a rough road's pitch acceleration) does not
/// persist. column = out.cols(): the preview covers the whole horizon, or has no share.
struct PreviewEnd {
  Eigen::Index column = 0;
  double weight = 0.0;
  double tau = 0.0;  ///< the last point's time ahead of the present
  FeltInput last = FeltInput::Zero();
  FeltInput mean = FeltInput::Zero();
  double force_x_held = 0.0;
};

class CarFuture {
 public:
  using Matrix6X = Eigen::Matrix<double, 6, Eigen::Dynamic>;

  void configure(const PredictionSettings& settings, std::shared_ptr<const RouteLaps> route, double dt_s);
  void reset();
  /// One tick, before the algorithm's step: `present` is the algorithm's input (at the head, faded).
  void observe(const VehicleSample& present, const FutureView& view);

  /// The preview's and the route's share of the future (0: the model alone).
  double source_weight() const { return preview_weight_ + (1.0 - preview_weight_) * route_weight(); }
  /// out.col(k) = α_p·preview(τ_k) + (1 − α_p)·α_r·route(τ_k), τ_k = k·dt, k = 0 the present; the
  /// preview's term only as far as it reaches (the returned PreviewEnd says where it stops). `mean`
  /// is advanced through the preview by `mean_gain` per tick (PreviewEnd::mean).
  PreviewEnd fill(const FeltInput& now, Eigen::Ref<Matrix6X> out, const FeltInput& mean = FeltInput::Zero(),
                  double mean_gain = 0.0) const;
  /// The pedal model's share of the model's longitudinal prediction.
  double pedal_weight() const { return pedal_weight_; }
  const PedalModel& pedals() const { return pedals_; }
  Predictor predictor() const;
  double preview_weight() const { return preview_weight_; }
  double route_weight() const { return settings_.use_route ? route_.confidence() : 0.0; }
  double route_confidence() const { return route_.confidence(); }
  PreviewVerdict preview_verdict() const { return verdict_; }
  const std::array<std::uint64_t, kPreviewVerdictCount>& preview_verdicts() const { return verdicts_; }
  const VehiclePreview& preview_in_use() const { return preview_; }

 private:
  PreviewVerdict judge(const VehiclePreview& p, const VehicleSample& present, std::int64_t stamp_ns,
                       std::uint64_t sequence) const;
  PreviewEnd fill_preview(const FeltInput& now, double weight, Eigen::Ref<Matrix6X> out, const FeltInput& mean,
                          double mean_gain) const;
  bool vouched_for(const VehicleSample& present, std::int64_t stamp_ns) const;
  void remember(const VehiclePreview& p);

  // What the previews used lately said about the next moments: their first points (up to
  // kWitnessPoints), newest last. A new preview whose first point the start check cannot vouch for
  // (the drive changes faster over that point's lead than the allowance: a stop, a bump) is used
  // when the newest of them that reaches the present predicted it within the tolerances
  // (docs/design/prediction.md#the-simulators-preview).
  static constexpr std::size_t kWitnessPoints = 8, kWitnesses = 16;
  struct Witness {
    std::int64_t stamp_ns = 0;
    std::size_t count = 0;
    std::array<double, kWitnessPoints> dt_s{};
    std::array<Eigen::Vector3d, kWitnessPoints> force, rate;
  };
  std::array<Witness, kWitnesses> witnesses_;
  std::size_t witness_next_ = 0, witness_count_ = 0;

  PredictionSettings settings_;
  double dt_ = 0.01;
  PedalModel pedals_;
  RouteTracker route_;
  VehiclePreview preview_;  // the last usable preview (a copy: the view's lives one tick)
  bool have_preview_ = false;
  std::uint64_t judged_sequence_ = 0;  // the preview judged last, by its sequence and stamp
  std::int64_t judged_stamp_ = 0;
  bool judged_any_ = false;
  PreviewVerdict arrival_ = PreviewVerdict::kNone;  // the verdict at its arrival
  PreviewVerdict verdict_ = PreviewVerdict::kNone;
  std::array<std::uint64_t, kPreviewVerdictCount> verdicts_{};
  std::int64_t present_stamp_ns_ = 0;
  Vec3 present_velocity_ = Vec3::Zero();  // the present's velocity and pitch, for PreviewEnd::force_x_held
  double present_pitch_ = 0.0;
  double input_fade_ = 1.0, fade_rate_per_s_ = 0.0;
  double preview_weight_ = 0.0, pedal_weight_ = 0.0;
};

}  // namespace otolith::prediction

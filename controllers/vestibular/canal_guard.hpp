// Keeps tilt coordination from being felt as rotation (docs/design/canal-guard.md): the canals feel
// the platform's TOTAL rate, so a tilt rate under the threshold is still felt on top of a rotation
// cue, and a tilt rate reversed from −r to +r is felt as up to ~2r (the canal has adapted to −r). A
// limit on the tilt rate alone cannot prevent either (measured: the classical washout's pitch tilt,
// limited to 2.9 °/s, felt at 4.2 °/s against the 3.6 °/s threshold when it reverses after a stop).
//
// The guard runs the linear canal model (exact ZOH) of one axis on the platform's total Euler rate
// on that axis, and before each step gives the tilt rates r for which the canal's felt rate,
// predicted with the rest of the platform's rate on that axis (`other`) and r held, stays within
// ±fraction·threshold at every one of a few prediction instants (0.05–1 s, covering the peak of
// the canal's held-rate response) — or, where the rest of the motion alone already drives the felt
// rate beyond that, no further out than with r = 0. The interval always contains 0; the tilt is
// only ever slowed or held, never used to cancel a rotation cue.
//
// The canals feel body rates, ω = R(φ, θ)·(φ̇, θ̇, ψ̇) (docs/design/frames.md#body-rates): with the cab pitched, a
// yaw rate is felt in roll (ω_x = φ̇ − ψ̇ sin θ), with it rolled in pitch and yaw. BodyRateTiltGuard
// runs the three canals on those body rates and gives each tilt's Euler rate its band on every axis
// it enters (the roll tilt: ω_x; the pitch tilt: ω_y by cos φ and ω_z by −sin φ), the rest of the
// platform's motion (its rotation cue, its yaw) taking its share first: the evaluator's quantity.
#pragma once

#include <Eigen/Core>
#include <array>

#include "controllers/core/types.hpp"
#include "controllers/lti/discrete_system.hpp"
#include "controllers/vestibular/vestibular_model.hpp"

namespace otolith::vestibular {

class CanalTiltGuard {
 public:
  static constexpr int kPredictions = 6;
  /// The prediction instants [s].
  static constexpr std::array<double, kPredictions> kHorizons = {0.05, 0.1, 0.2, 0.3, 0.5, 1.0};

  struct Interval {
    double lo = 0.0, hi = 0.0;
  };

  CanalTiltGuard() = default;
  /// `fraction` of the canal's threshold bounds what the tilt may make felt (> 0).
  CanalTiltGuard(const CanalParameters& canal, double sample_time_s, double fraction);

  /// Tilt rates [rad/s] allowed for the next step, given the platform's other rate on this axis.
  /// Contains 0. Does not allocate.
  Interval tilt_rate_interval(double other_rate) const;
  /// The same for any felt band: rates r for which the felt rate, predicted with `other_rate` and r
  /// held, stays within [felt_lo, felt_hi] (felt_lo ≤ 0 ≤ felt_hi) at every prediction instant, or
  /// no further out than with r = 0 where `other_rate` alone drives it beyond. Contains 0. (The MPC
  /// bounds its total rate on each axis with it, the band following the car's felt rate.)
  Interval rate_interval(double other_rate, double felt_lo, double felt_hi) const;
  /// A band per prediction instant (kHorizons[j]: felt[j], each lo ≤ 0 ≤ hi), without the stop
  /// check: for a band that moves, as the car's felt rate does. Contains 0.
  using HorizonBands = std::array<Interval, kPredictions>;
  Interval rate_interval(double other_rate, const HorizonBands& felt) const;
  /// The felt rate predicted at each kHorizons instant with `rate` held (the linear model), or, with
  /// `acceleration`, changing at that rate for the first `ramp_s` and held from then on.
  std::array<double, kPredictions> predicted(double rate, double acceleration = 0.0) const;
  /// The ramp's span for predicted() [s] (0, the default: the rate held). Allocates.
  void set_ramp(double ramp_s);
  /// From now on rate_interval also keeps the rate's after-effect in the band: held for `hold_s`
  /// and then stopped, the canal (adapted to it) feels the stop the other way; that felt rate at
  /// kStopHorizons after the stop is bounded too. (A long rotation cue cannot end unfelt: the MPC's
  /// yaw rendering a corner's exit met its bound and stopped, felt the other way for 1.5 s.)
  void set_stop_check(double hold_s);
  static constexpr int kStopPredictions = 4;
  static constexpr std::array<double, kStopPredictions> kStopHorizons = {0.3, 0.5, 1.0, 2.0};
  /// Advances the canal by one step with the platform's total rate on this axis over that step.
  void advance(double total_rate);
  /// Canal at rest (adapted to no rotation).
  void reset() { canal_.reset(); }
  /// The canal's felt rate now [rad/s] (the linear model's output).
  double felt() const { return canal_.output(Eigen::Matrix<double, 1, 1>::Zero())(0); }
  double limit() const { return limit_; }
  /// The canal's threshold [rad/s] (limit() is `fraction` of it).
  double threshold() const { return threshold_; }

 private:
  lti::DiscreteSystem<3> canal_;
  std::array<Eigen::Matrix<double, 1, 3>, kPredictions> c_a_{};  // C·e^{A τ_j}
  std::array<double, kPredictions> gain_{};                      // C·∫₀^τ_j e^{As}ds·B + D
  std::array<double, kPredictions> ramp_gain_{};                 // felt at τ_j of a unit ramp capped at ramp_s
  double limit_ = 0.0, threshold_ = 0.0;
  bool stop_check_ = false;
  std::array<Eigen::Matrix<double, 1, 3>, kStopPredictions> stop_c_a_{};  // C·e^{A(h + τ_j)}
  std::array<double, kStopPredictions> stop_gain_{};                      // C·e^{A τ_j}·∫₀^h e^{As}ds·B
  lti::StateSpaceMatrices continuous_;
};

/// The washouts' guard in body rates: the canals of roll, pitch and yaw on the platform's body
/// rates; bands for the roll and pitch tilt rates (Euler rates, as the washouts command them), and
/// for the rotation channel's Euler rates against a felt band that follows the car's felt rates
/// (docs/design/canal-guard.md#the-washouts-rotation-channel).
class BodyRateTiltGuard {
 public:
  using Interval = CanalTiltGuard::Interval;
  struct Bands {
    Interval roll, pitch;  ///< [rad/s] Euler rates of the roll and pitch tilt; each contains 0
  };
  /// The car's rate is predicted changing at its angular acceleration over this span [s], then held
  /// (with the rate held, the adaptive washout's yaw outlasted a fast reversal of the car's by 40 ms
  /// on a held-out braking-into-turn: docs/results/canal-guard.md#the-rotation-channel-on-held-out-drives).
  static constexpr double kCarRampSpan_s = 0.1;
  /// A felt band [rad/s] per body axis (x, y, z) and prediction instant, each with lo ≤ 0 ≤ hi.
  using FeltBands = std::array<CanalTiltGuard::HorizonBands, 3>;

  BodyRateTiltGuard() = default;
  /// `fraction` of each canal's threshold bounds what the tilt may make felt (> 0).
  BodyRateTiltGuard(const VestibularParameters& vestibular, double sample_time_s, double fraction);

  /// The tilt rates allowed for the next step at attitude `euler` (roll, pitch, yaw), given the
  /// platform's other Euler rates `other_euler_rate` (its rotation cue on roll and pitch, and its
  /// yaw rate): the roll tilt's rate r_φ within the band of ω_x = r_φ + ω_x,other, the pitch tilt's
  /// r_θ within those of ω_y = cos φ·r_θ + ω_y,other and ω_z = −sin φ·r_θ + ω_z,other (ω_other =
  /// R(φ, θ)·other). Does not allocate.
  Bands tilt_rate_intervals(const Vec3& euler, const Vec3& other_euler_rate) const;
  /// Advances the three canals by one step with the platform's body rates at attitude `euler` and
  /// Euler rates `euler_rate` over that step (the command's, as the evaluator computes them).
  void advance(const Vec3& euler, const Vec3& euler_rate);
  void reset();

  /// The Euler rate on `axis` (0 roll, 1 pitch, 2 yaw) allowed for the next step at attitude
  /// `euler`, added to the Euler rates `other_euler_rate`: every body rate it enters (ω = R(φ, θ)·β̇)
  /// stays within that axis' band of `felt`, or no further out than without it. Contains 0. Does not
  /// allocate. (tilt_rate_intervals is this with the bands ±fraction·threshold.)
  Interval euler_rate_interval(int axis, const Vec3& euler, const Vec3& other_euler_rate, const FeltBands& felt) const;
  /// Advances the car's canals (what the car's driver feels) by one step with the car's body rates
  /// (and keeps its angular accelerations for the prediction; a non-finite one counts as 0).
  void observe_car(const Vec3& car_body_rate, const Vec3& car_body_acceleration = Vec3::Zero());
  /// The car's felt body rates now [rad/s].
  Vec3 car_felt() const { return {car_[0].felt(), car_[1].felt(), car_[2].felt()}; }
  /// The felt bands that follow the car, the MPC's rule (docs/design/canal-guard.md), at each
  /// prediction instant with the car's felt rate predicted from its last observed rate, changing at
  /// its angular acceleration for kCarRampSpan_s and then held: on an axis where it is under its threshold,
  /// ±fraction·threshold; where it is perceived, from −fraction·threshold on the other side to it (mirrored for the
  /// other sign). A rotation of the wrong sign is not felt, nor one larger than the car's.
  FeltBands car_bands() const;
  /// The canals' felt body rates now (the linear model's outputs) [rad/s].
  Vec3 felt() const { return {canal_[0].felt(), canal_[1].felt(), canal_[2].felt()}; }

 private:
  std::array<CanalTiltGuard, 3> canal_{};
  std::array<CanalTiltGuard, 3> car_{};   // the car's canals: only their felt rates are used
  Vec3 car_rate_ = Vec3::Zero();          // the car's last observed body rates
  Vec3 car_acceleration_ = Vec3::Zero();  // and angular accelerations
};

}  // namespace otolith::vestibular

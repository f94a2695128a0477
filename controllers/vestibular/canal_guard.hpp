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
#pragma once

#include <Eigen/Core>
#include <array>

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

 private:
  lti::DiscreteSystem<3> canal_;
  std::array<Eigen::Matrix<double, 1, 3>, kPredictions> c_a_{};  // C·e^{A τ_j}
  std::array<double, kPredictions> gain_{};                      // C·∫₀^τ_j e^{As}ds·B + D
  double limit_ = 0.0;
  bool stop_check_ = false;
  std::array<Eigen::Matrix<double, 1, 3>, kStopPredictions> stop_c_a_{};  // C·e^{A(h + τ_j)}
  std::array<double, kStopPredictions> stop_gain_{};                      // C·e^{A τ_j}·∫₀^h e^{As}ds·B
  lti::StateSpaceMatrices continuous_;
};

}  // namespace otolith::vestibular

// The platform's canals tick by tick over the MPC interval that a move commits (docs/design/mpc.md#felt-rotation-rows).
// The canal guard (vestibular::CanalTiltGuard) predicts the felt rate of a rate held from now at 0.05 s
// and later; with Ts 0.02 s the first move is applied, ramped in from the present rate, over the loop
// ticks before its first instant, where the guard looks at nothing. There a platform's felt rate that
// is beyond the band and falling (a cue ending while the car's has fallen under the threshold) can be
// held over the threshold by a rate that the guard allows because the felt rate is back inside the band
// by 0.05 s (measured on a held-out braking-into-turn with a preview: 1.05 × the roll threshold one
// tick after the car's felt roll fell under it, two false roll cues).
//
// TickCanals runs the same linear canal model (exact ZOH at the loop period) on the platform's body rates
// and gives, per axis, the body rates r of the first move for which the felt rate after each loop tick
// of the interval, with the rate ramped from the present body rate to r as the loop ramps the move
// (over ramp_ticks, then held), stays within the band, or no further out than with r = 0 (the rate
// ramped to rest) where that alone is beyond it. The interval contains 0.
#pragma once

#include <Eigen/Core>
#include <array>
#include <vector>

#include "controllers/lti/discrete_system.hpp"
#include "controllers/vestibular/canal_guard.hpp"
#include "controllers/vestibular/vestibular_model.hpp"

namespace otolith::mpc {

class TickCanals {
 public:
  using Interval = vestibular::CanalTiltGuard::Interval;

  /// The canals of `vestibular` at the loop period dt; the interval is ticks loop ticks (the MPC's
  /// steps_per_mpc), the move ramping in over ramp_ticks of them (1 ≤ ramp_ticks ≤ ticks). Allocates.
  void configure(const vestibular::VestibularParameters& vestibular, double dt, int ticks, int ramp_ticks);
  /// The body rates r [rad/s] of axis `axis` for the next interval, from `present` (the body rate the
  /// ramp starts from): the felt rate after each tick within [felt_lo, felt_hi] (felt_lo ≤ 0 ≤ felt_hi),
  /// or no further out than with r = 0. Contains 0. No allocation.
  Interval rate_interval(int axis, double present, double felt_lo, double felt_hi) const;
  /// Advances the canals by one tick with the platform's body rates over it.
  void advance(const Eigen::Vector3d& body_rate);
  void reset();
  /// The canal's felt rate now [rad/s].
  double felt(int axis) const;

 private:
  struct Tick {
    Eigen::Matrix<double, 1, 3> c_a;  // C·A^k
    double held = 0.0;                // Σ_{m<k} C·A^(k−1−m)·B: the felt of a rate held over k ticks
    double ramp = 0.0;  // Σ_{m<k} C·A^(k−1−m)·B·ρ_m: of the ramp's share, ρ_m = min(1, (m+1)/ramp)
  };
  std::array<lti::DiscreteSystem<3>, 3> canal_{};
  std::array<std::vector<Tick>, 3> ticks_{};
};

}  // namespace otolith::mpc

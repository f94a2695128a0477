// The driver's pedals and steering wheel ahead of the car (docs/design/prediction.md#pedals): the
// longitudinal force follows the pedals through the engine's and the brakes' lags, the road-wheel
// angle follows the steering wheel. An observer runs the two lags on the pedals at the loop rate,
// so the force the actuators deliver now and where it is going are both known; the prediction is
// the change of the car's longitudinal acceleration over the horizon with the pedals held (and the
// car coming to rest when the predicted speed reaches zero), and the change of the road-wheel angle
// with the wheel's present rate fading over steering_hold_s. Real-time safe.
#pragma once

#include "controllers/core/types.hpp"

namespace otolith::prediction {

struct PedalModelParameters {
  double mass_kg = 2081.0;
  double max_drive_force_n = 0.45 * 2081.0 * kGravity;  ///< full throttle at low speed
  double max_drive_power_w = 200e3;                     ///< full throttle at speed: P / v
  double max_brake_force_n = 2081.0 * kGravity;         ///< full brake pedal
  double engine_lag_s = 0.3;                            ///< throttle to drive force, first order
  double brake_lag_s = 0.15;                            ///< brake pedal to brake force, first order
  double steering_ratio = 16.0;                         ///< steering wheel per road wheel [-]
  double steering_hold_s = 0.3;                         ///< how long the wheel's present rate goes on
  double steering_rate_filter_s = 0.0;                  ///< the wheel's rate low-passed over this (0: as read)
  double friction_m_s2 = 0.9 * kGravity;                ///< no deceleration beyond the tires' grip
  double standstill_speed_m_s = 0.1;                    ///< below it a braked car is at rest
};

class PedalModel {
 public:
  void configure(const PedalModelParameters& parameters) {
    p_ = parameters;
    reset();
  }
  void reset() { have_ = false; }
  /// One loop tick of dt with these pedals at this forward speed: the actuators' lags advance
  /// (settled at the first observation). Ignored when `driver` is not valid.
  void observe(const DriverControls& driver, double speed_m_s, double dt_s);
  bool observed() const { return have_; }

  /// The change of the longitudinal acceleration at τ = (i + 0.5)·ts, i = 0..steps−1, from now,
  /// the pedals held: (F(τ) − F(0))/m, F the drive less the brake force through their lags, and
  /// where the speed integrated from v and a_now + the change reaches standstill, −a_now (the car
  /// at rest). Writes `steps` values; nothing without an observation (zeros).
  void acceleration_change(double a_now_m_s2, double speed_m_s, double ts_s, int steps, double* out) const;
  /// The change of the road-wheel angle τ ahead: δ̇·T(1 − e^(−τ/T)), δ̇ the wheel's rate / ratio,
  /// the rate low-passed over steering_rate_filter_s (a jittery wheel's rate is mostly noise).
  double steering_change(double tau_s) const;

  /// The drive and brake force the actuators deliver now (the observer's states) [N].
  double drive_force_n() const { return drive_; }
  double brake_force_n() const { return brake_; }
  /// The force demands of the present pedals at speed v [N].
  double drive_demand_n(double speed_m_s) const;
  double brake_demand_n() const;
  const PedalModelParameters& parameters() const { return p_; }

 private:
  PedalModelParameters p_;
  bool have_ = false;
  DriverControls driver_;
  double drive_ = 0.0, brake_ = 0.0;
  double wheel_rate_ = 0.0;  // the steering wheel's rate, low-passed [rad/s]
};

}  // namespace otolith::prediction

#include "controllers/prediction/pedal_model.hpp"

#include <algorithm>
#include <cmath>

namespace otolith::prediction {
namespace {
// x → target with time constant tau over dt (exactly, for a held target).
double lag(double x, double target, double tau, double dt) {
  return tau > 0.0 ? target + (x - target) * std::exp(-dt / tau) : target;
}
}  // namespace

double PedalModel::drive_demand_n(double speed_m_s) const {
  const double full = std::min(p_.max_drive_force_n, p_.max_drive_power_w / std::max(speed_m_s, 1.0));
  return std::clamp(driver_.throttle, 0.0, 1.0) * full;
}

double PedalModel::brake_demand_n() const {
  return std::clamp(driver_.brake, 0.0, 1.0) * p_.max_brake_force_n;
}

void PedalModel::observe(const DriverControls& driver, double speed_m_s, double dt_s) {
  if (!driver.valid) return;
  const double v = std::max(speed_m_s, 0.0);
  if (!have_) {
    driver_ = driver;
    drive_ = drive_demand_n(v);
    brake_ = brake_demand_n();
    wheel_rate_ = driver.steering_wheel_rate;
    have_ = true;
    return;
  }
  // The forces at this sample's instant: the lags' response to the pedals held since the last
  // sample; this sample's pedals act from now on (a sample's pedals are its inputs over the next
  // tick, controllers/vehicle/scenarios.cpp). Was: this sample's pedals already a tick in, which
  // left the prediction a tick of the lag behind the car's.
  drive_ = lag(drive_, drive_demand_n(v), p_.engine_lag_s, dt_s);
  brake_ = lag(brake_, brake_demand_n(), p_.brake_lag_s, dt_s);
  wheel_rate_ = lag(wheel_rate_, driver.steering_wheel_rate, p_.steering_rate_filter_s, dt_s);
  driver_ = driver;
}

void PedalModel::acceleration_change(double a_now, double speed_m_s, double ts, int steps, double* out) const {
  if (!have_) {
    std::fill(out, out + steps, 0.0);
    return;
  }
  const double m = p_.mass_kg;
  const double v0 = std::max(speed_m_s, 0.0);
  const double drive_target = drive_demand_n(v0), brake_target = brake_demand_n();
  const double force_now = drive_ - brake_;
  double v = v0;
  bool at_rest = v0 < p_.standstill_speed_m_s && a_now <= 0.0;
  for (int i = 0; i < steps; ++i) {
    const double tau = (i + 0.5) * ts;
    const double drive = lag(drive_, drive_target, p_.engine_lag_s, tau);
    const double brake = lag(brake_, brake_target, p_.brake_lag_s, tau);
    double a = a_now + (drive - brake - force_now) / m;
    a = std::max(a, -p_.friction_m_s2);
    if (at_rest && a <= 0.0) a = 0.0;  // held by the brake: no motion, no force
    out[i] = a - a_now;
    v += a * ts;
    if (v <= p_.standstill_speed_m_s && a <= 0.0) at_rest = true;
  }
}

double PedalModel::steering_change(double tau_s) const {
  if (!have_ || !(p_.steering_ratio > 0.0)) return 0.0;
  const double rate = wheel_rate_ / p_.steering_ratio;
  const double hold = p_.steering_hold_s;
  return hold > 0.0 ? rate * hold * (1.0 - std::exp(-tau_s / hold)) : 0.0;
}

}  // namespace otolith::prediction

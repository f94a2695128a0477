#include "controllers/platform/safety_limiter.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace otolith::platform {

SafetyLimiter::SafetyLimiter(const WorkspaceLimits& limits, double sample_time_s,
                             SafetyLimiterSettings settings)
    : limits_(limits), dt_(sample_time_s), settings_(settings) {
  validate(limits_);
  if (!(dt_ > 0.0) || !std::isfinite(dt_))
    throw std::invalid_argument("safety limiter: sample time must be > 0");
  if (!(settings_.braking_fraction > 0.0 && settings_.braking_fraction <= 0.25))
    throw std::invalid_argument("safety limiter: braking_fraction must be in (0, 0.25]");
  if (!(settings_.tracking_frequency_rad_s > 0.0) || !std::isfinite(settings_.tracking_frequency_rad_s))
    throw std::invalid_argument("safety limiter: tracking_frequency_rad_s must be finite and > 0");
  // The tracking law's error recursion (h = w·dt) has trace 2 − 2h − 3h²/2 and determinant
  // 1 − 2h − h²/2: stable only for h < √3 − 1 ≈ 0.73. Above h = 0.5 (the bound the YAML applies)
  // the correction is capped, so a slow loop with the default 15 rad/s cannot ring at Nyquist.
  tracking_w_ = std::min(settings_.tracking_frequency_rad_s, kMaxTrackingStep / dt_);
  // Requests are saturated to a generous finite box around the limits first: nothing in the
  // tracking law can then overflow (w² ≤ 0.25/dt², every term stays far below DBL_MAX).
  for (std::size_t i = 0; i < kDofCount; ++i) {
    const DofLimits& l = limits_.dof[i];
    const double span = l.position_max - l.position_min;
    request_bound_[i] = {kRequestMargin * span, kRequestMargin * (l.velocity + span / dt_),
                         kRequestMargin * (l.acceleration + (l.velocity + span / dt_) / dt_)};
  }
  reset();
}

void SafetyLimiter::reset(const PlatformState& state) {
  state_ = state.all_finite() ? state : PlatformState{};
  for (std::size_t i = 0; i < kDofCount; ++i) {
    const auto e = static_cast<Eigen::Index>(i);
    const DofLimits& l = limits_.dof[i];
    state_.pose(e) = std::clamp(state_.pose(e), l.position_min, l.position_max);
    state_.velocity(e) = std::clamp(state_.velocity(e), -l.velocity, l.velocity);
    state_.acceleration(e) = std::clamp(state_.acceleration(e), -l.acceleration, l.acceleration);
  }
  acting_ = false;
  request_finite_ = true;
}

const PlatformState& SafetyLimiter::step(const PlatformState& requested) {
  const double dt = dt_;
  const double w = tracking_w_;
  request_finite_ = requested.all_finite();
  acting_ = !request_finite_;
  bool saturated = false;
  for (std::size_t i = 0; i < kDofCount; ++i) {
    const auto e = static_cast<Eigen::Index>(i);
    const DofLimits& l = limits_.dof[i];
    const double p = state_.pose(e), v = state_.velocity(e);

    // Acceleration that follows the request: its own acceleration plus a critically damped
    // correction of the predicted error. Zero correction when the request is consistent.
    const double brake = std::clamp(-v / dt, -l.acceleration, l.acceleration);  // hold: to rest
    double a = brake;
    if (request_finite_) {
      // Saturate first (see the constructor): huge finite requests cannot make inf − inf.
      const RequestBound& b = request_bound_[i];
      const double p_req = std::clamp(requested.pose(e), l.position_min - b.pose, l.position_max + b.pose);
      const double v_req = std::clamp(requested.velocity(e), -b.velocity, b.velocity);
      const double a_req = std::clamp(requested.acceleration(e), -b.acceleration, b.acceleration);
      saturated = saturated || p_req != requested.pose(e) || v_req != requested.velocity(e) ||
                  a_req != requested.acceleration(e);
      const double p_pred = p + v * dt + 0.5 * a_req * dt * dt;
      const double v_pred = v + a_req * dt;
      a = a_req + w * w * (p_req - p_pred) + 2.0 * w * (v_req - v_pred);
      if (!std::isfinite(a)) a = brake;  // unreachable after the saturation; never trust clamp(NaN)
    }

    double lo = -l.acceleration, hi = l.acceleration;
    // Velocity bound after the step.
    hi = std::min(hi, (l.velocity - v) / dt);
    lo = std::max(lo, (-l.velocity - v) / dt);
    // Braking curve: v' must allow stopping before the bound with braking_fraction·a_max,
    // evaluated at the farthest position this step can reach.
    const double a_brake = settings_.braking_fraction * l.acceleration;
    const double reach_hi = p + v * dt + 0.5 * l.acceleration * dt * dt;
    const double reach_lo = p + v * dt - 0.5 * l.acceleration * dt * dt;
    const double v_up = std::sqrt(2.0 * a_brake * std::max(0.0, l.position_max - reach_hi));
    const double v_dn = -std::sqrt(2.0 * a_brake * std::max(0.0, reach_lo - l.position_min));
    hi = std::min(hi, (v_up - v) / dt);
    lo = std::max(lo, (v_dn - v) / dt);
    // The position itself after the step.
    hi = std::min(hi, 2.0 * (l.position_max - p - v * dt) / (dt * dt));
    lo = std::max(lo, 2.0 * (l.position_min - p - v * dt) / (dt * dt));

    double a_out = a;
    if (!std::isfinite(lo) || !std::isfinite(hi)) {
      a_out = brake;  // unreachable: p and v are always finite and inside their bounds
    } else if (lo <= hi) {
      a_out = std::clamp(a, lo, hi);
    } else {
      // Only reachable from a state that started outside the braking envelope: brake hardest
      // towards the inside.
      a_out = (l.position_max - p) < (p - l.position_min) ? -l.acceleration : l.acceleration;
    }
    a_out = std::clamp(a_out, -l.acceleration, l.acceleration);
    if (a_out != a) acting_ = true;

    double p_new = p + v * dt + 0.5 * a_out * dt * dt;
    double v_new = v + a_out * dt;
    // Last line of defence (unreachable from inside the envelope): never report a violation.
    if (p_new > l.position_max) { p_new = l.position_max; v_new = std::min(v_new, 0.0); acting_ = true; }
    if (p_new < l.position_min) { p_new = l.position_min; v_new = std::max(v_new, 0.0); acting_ = true; }
    v_new = std::clamp(v_new, -l.velocity, l.velocity);
    state_.pose(e) = p_new;
    state_.velocity(e) = v_new;
    state_.acceleration(e) = a_out;
  }
  if (saturated) acting_ = true;
  return state_;
}

std::optional<LimitExcess> check_command(const PlatformState& command, const PlatformState& previous,
                                         const WorkspaceLimits& limits, double dt) {
  if (auto excess = check(command, limits)) return excess;
  for (std::size_t i = 0; i < kDofCount; ++i) {
    const auto e = static_cast<Eigen::Index>(i);
    const double step = command.velocity(e) - previous.velocity(e);
    const double a_max = limits.dof[i].acceleration;
    if (!(std::abs(step) <= a_max * dt * (1.0 + 1e-9) + 1e-12))
      return LimitExcess{static_cast<Dof>(i), LimitKind::kAcceleration, step / dt, std::copysign(a_max, step)};
  }
  return std::nullopt;
}

PlatformState neutral_return_step(const PlatformState& current, double dt,
                                  const NeutralReturnSettings& s) {
  PlatformState next;
  for (Eigen::Index i = 0; i < static_cast<Eigen::Index>(kDofCount); ++i) {
    const bool rotation = i >= 3;
    const double v_cap = rotation ? s.rotation_speed_rad_s : s.translation_speed_m_s;
    const double a_cap = rotation ? s.rotation_acceleration_rad_s2 : s.translation_acceleration_m_s2;
    const double p = std::isfinite(current.pose(i)) ? current.pose(i) : 0.0;
    const double v = std::isfinite(current.velocity(i)) ? current.velocity(i) : 0.0;
    // Desired speed towards zero, limited so the approach can still brake at a_cap.
    const double v_stop = std::sqrt(2.0 * 0.5 * a_cap * std::abs(p));
    const double v_des = std::clamp(-s.gain_1_s * p, -std::min(v_cap, v_stop), std::min(v_cap, v_stop));
    const double a = std::clamp(4.0 * s.gain_1_s * (v_des - v), -a_cap, a_cap);
    next.acceleration(i) = a;
    next.velocity(i) = v + a * dt;
    next.pose(i) = p + v * dt + 0.5 * a * dt * dt;
  }
  return next;
}

bool is_neutral(const PlatformState& state, double position_tolerance, double velocity_tolerance) {
  return state.pose.cwiseAbs().maxCoeff() <= position_tolerance &&
         state.velocity.cwiseAbs().maxCoeff() <= velocity_tolerance;
}

}  // namespace otolith::platform

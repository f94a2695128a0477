#include "controllers/platform/safety_limiter.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace otolith::platform {

namespace {

// One axis of the limiter's law (a DOF of the box, or a leg): the accelerations that keep
// |v| ≤ v_max, the braking curve (v after the step lets the axis stop before a bound at a_brake,
// evaluated at the farthest position this step can reach) and the position after the step.
struct AxisInterval {
  double lo, hi;
};
AxisInterval axis_interval(double p, double v, double p_min, double p_max, double v_max, double a_max, double a_brake,
                           double dt) {
  double lo = -a_max, hi = a_max;
  hi = std::min(hi, (v_max - v) / dt);
  lo = std::max(lo, (-v_max - v) / dt);
  const double reach_hi = p + v * dt + 0.5 * a_max * dt * dt;
  const double reach_lo = p + v * dt - 0.5 * a_max * dt * dt;
  const double v_up = std::sqrt(2.0 * a_brake * std::max(0.0, p_max - reach_hi));
  const double v_dn = -std::sqrt(2.0 * a_brake * std::max(0.0, reach_lo - p_min));
  hi = std::min(hi, (v_up - v) / dt);
  lo = std::max(lo, (v_dn - v) / dt);
  hi = std::min(hi, 2.0 * (p_max - p - v * dt) / (dt * dt));
  lo = std::max(lo, 2.0 * (p_min - p - v * dt) / (dt * dt));
  return {lo, hi};
}

}  // namespace

std::vector<BrakingSecant> braking_secants(double v_max, double braking_deceleration, int segments) {
  if (!(v_max > 0.0) || !(braking_deceleration > 0.0) || segments < 1)
    throw std::invalid_argument("braking_secants: needs v_max > 0, a braking deceleration > 0 and a segment");
  const double m = segments, d_stop = v_max * v_max / (2.0 * braking_deceleration);
  std::vector<BrakingSecant> out(static_cast<std::size_t>(segments));
  for (int i = 0; i < segments; ++i) {
    BrakingSecant& s = out[static_cast<std::size_t>(i)];
    s.d0 = d_stop * (i * i) / (m * m);
    s.v0 = v_max * i / m;
    const double d1 = d_stop * ((i + 1) * (i + 1)) / (m * m), v1 = v_max * (i + 1) / m;
    s.slope = (v1 - s.v0) / (d1 - s.d0);
  }
  return out;
}

WorkspaceLimits sanity_box(const WorkspaceLimits& box) {
  constexpr double kAngle = 60.0 * 3.14159265358979323846 / 180.0;
  WorkspaceLimits s = box;
  for (std::size_t i = 0; i < kDofCount; ++i) {
    DofLimits& l = s.dof[i];
    l.position_min = i < 3 ? -5.0 : -kAngle;
    l.position_max = i < 3 ? 5.0 : kAngle;
    l.velocity *= 4.0;
    l.acceleration *= 4.0;
  }
  return s;
}

void validate_leg_space(const kinematics::HexapodGeometry& hexapod) {
  const double rcond = kinematics::jacobian(hexapod, kinematics::Vec6::Zero()).partialPivLu().rcond();
  if (!(rcond >= 2.0 * kLegSpaceMinRcond)) {
    std::ostringstream s;
    s << "actuators needs a Jacobian at the neutral pose with reciprocal condition >= " << 2.0 * kLegSpaceMinRcond
      << " (this geometry's: " << rcond << "): use both or box, or joints spread wider";
    throw std::invalid_argument(s.str());
  }
}

SafetyLimiter::SafetyLimiter(const WorkspaceLimits& limits, double sample_time_s, SafetyLimiterSettings settings,
                             WorkspaceMode mode, const kinematics::HexapodGeometry& hexapod)
    : limits_(limits), dt_(sample_time_s), mode_(mode), hexapod_(hexapod), settings_(settings) {
  validate(limits_);
  if (enforces_legs(mode_)) kinematics::validate(hexapod_);
  if (mode_ == WorkspaceMode::kActuators) validate_leg_space(hexapod_);
  dof_limits_ = mode_ == WorkspaceMode::kActuators ? sanity_box(limits_) : limits_;
  // The leg's rate and acceleration vary inside a tick (nonlinear kinematics): at slow loop rates
  // the margin grows so that the average over the tick stays within the limit too.
  rate_margin_ = kRateMargin + 0.5 * std::max(0.0, dt_ - 0.01);
  if (!(dt_ > 0.0) || !std::isfinite(dt_)) throw std::invalid_argument("safety limiter: sample time must be > 0");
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
  // Under actuators the DOF rates are bounded by the legs, not by a box: clamping them here would
  // step the engine's last valid command.
  for (std::size_t i = 0; i < kDofCount && mode_ != WorkspaceMode::kActuators; ++i) {
    const auto e = static_cast<Eigen::Index>(i);
    const DofLimits& l = dof_limits_.dof[i];
    state_.pose(e) = std::clamp(state_.pose(e), l.position_min, l.position_max);
    state_.velocity(e) = std::clamp(state_.velocity(e), -l.velocity, l.velocity);
    state_.acceleration(e) = std::clamp(state_.acceleration(e), -l.acceleration, l.acceleration);
  }
  if (enforces_legs(mode_)) {
    // A state the legs cannot hold (outside the stroke or too fast) is replaced by neutral.
    const kinematics::LegState l = kinematics::legs(hexapod_, state_);
    const kinematics::ActuatorLimits& act = hexapod_.actuator;
    if (!(l.length.minCoeff() >= act.min_length_m && l.length.maxCoeff() <= act.max_length_m &&
          l.velocity.cwiseAbs().maxCoeff() <= act.velocity_m_s &&
          l.acceleration.cwiseAbs().maxCoeff() <= act.acceleration_m_s2))
      state_ = PlatformState{};
  }
  if (mode_ == WorkspaceMode::kActuators) {
    // ... and one whose angles are beyond the sanity box's by more than any braking overshoot, or
    // whose Jacobian is near-singular.
    const double rcond = kinematics::jacobian(hexapod_, state_.pose).partialPivLu().rcond();
    if (!(rcond >= kMinFallbackRcond) || !(state_.euler().cwiseAbs().maxCoeff() <= kMaxResetAngle))
      state_ = PlatformState{};
    leg_state_ = kinematics::legs(hexapod_, state_);
    rcond_ = kinematics::jacobian(hexapod_, state_.pose).partialPivLu().rcond();
  }
  legs_ = kinematics::legs(hexapod_, state_);
  acting_ = false;
  request_finite_ = true;
}

void SafetyLimiter::integrate(const kinematics::Vec6& a, PlatformState& out) const {
  out.pose = state_.pose + state_.velocity * dt_ + 0.5 * a * dt_ * dt_;
  out.velocity = state_.velocity + a * dt_;
  out.acceleration = a;
}

bool SafetyLimiter::legs_feasible(const kinematics::Vec6& a, kinematics::LegState& legs) const {
  if (!a.allFinite()) return false;
  PlatformState next;
  integrate(a, next);
  legs = kinematics::legs(hexapod_, next);
  if (check(next, dof_limits_, 0.0)) return false;  // the box (both) or the sanity box (actuators)
  const kinematics::ActuatorLimits& act = hexapod_.actuator;
  const double l_min = act.min_length_m + kLengthMarginM, l_max = act.max_length_m - kLengthMarginM;
  const double v_max = act.velocity_m_s * (1.0 - rate_margin_);
  const double a_max = act.acceleration_m_s2 * (1.0 - rate_margin_);
  const double a_brake = settings_.braking_fraction * a_max;
  for (Eigen::Index i = 0; i < 6; ++i) {
    const double l = legs.length(i), v = legs.velocity(i);
    if (!(l >= l_min && l <= l_max)) return false;
    if (!(std::abs(v) <= v_max) || !(std::abs(legs.acceleration(i)) <= a_max)) return false;
    // No leg-velocity step either: the average leg acceleration over the tick within the limit
    // (l̈ varies inside a tick; the end-point values alone do not bound it).
    if (!(std::abs(v - legs_.velocity(i)) <= act.acceleration_m_s2 * dt_)) return false;
    // Braking curve: the leg can stop inside its stroke at braking_fraction·a_max.
    if (v > 0.0 && v * v > 2.0 * a_brake * (l_max - l)) return false;
    if (v < 0.0 && v * v > 2.0 * a_brake * (l - l_min)) return false;
  }
  return true;
}

kinematics::Vec6 SafetyLimiter::leg_fallback() const {
  const double dt = dt_;
  const kinematics::ActuatorLimits& act = hexapod_.actuator;
  const double l_min = act.min_length_m + kLengthMarginM, l_max = act.max_length_m - kLengthMarginM;
  const double v_max = act.velocity_m_s * (1.0 - rate_margin_);
  const double a_max = act.acceleration_m_s2 * (1.0 - rate_margin_);
  const double a_brake = settings_.braking_fraction * a_max;
  PlatformState coasting = state_;
  coasting.acceleration.setZero();
  const kinematics::LegState now = kinematics::legs(hexapod_, coasting);
  kinematics::Vec6 target;
  for (Eigen::Index i = 0; i < 6; ++i) {
    // The per-DOF law of step(), on leg i: to rest, within speed, braking curve and stroke.
    const double p = now.length(i), v = now.velocity(i);
    const double rest = std::clamp(-v / dt, -a_max, a_max);
    const auto [lo, hi] = axis_interval(p, v, l_min, l_max, v_max, a_max, a_brake, dt);
    double a = lo <= hi ? std::clamp(rest, lo, hi) : ((l_max - p) < (p - l_min) ? -a_max : a_max);
    target(i) = std::clamp(a, -a_max, a_max);
  }
  // l̈ = J·q̈ + J̇q̇: solve for q̈ at the current state, then once more at the state it leads to
  // (the published leg acceleration is evaluated there).
  kinematics::Vec6 a = kinematics::jacobian(hexapod_, state_.pose).partialPivLu().solve(target - now.acceleration);
  PlatformState next;
  integrate(a, next);
  const kinematics::Vec6 bias = kinematics::velocity_product(hexapod_, next.pose, next.velocity);
  const kinematics::Vec6 refined = kinematics::jacobian(hexapod_, next.pose).partialPivLu().solve(target - bias);
  if (refined.allFinite()) a = refined;
  if (!a.allFinite()) a = -state_.velocity / dt;  // unreachable with a well-conditioned J
  return a;
}

SafetyLimiter::LegBounds SafetyLimiter::leg_bounds() const {
  const kinematics::ActuatorLimits& act = hexapod_.actuator;
  LegBounds b;
  b.min_length = act.min_length_m + kLengthMarginM;
  b.max_length = act.max_length_m - kLengthMarginM;
  b.velocity = act.velocity_m_s * (1.0 - rate_margin_);
  b.acceleration = act.acceleration_m_s2 * (1.0 - rate_margin_);
  b.braking = settings_.braking_fraction * b.acceleration;
  return b;
}

bool SafetyLimiter::follow_legs(const kinematics::Vec6& pose, const kinematics::Vec6& lengths,
                                const kinematics::Vec6& target, kinematics::ForwardResult& out) const {
  // Newton on the six lengths, by continuation along the straight leg path in steps of at most
  // kFkStepM. The rig has other assembly modes and Euler angles repeat every 2π: each step's
  // solution is taken only if each DOF moved at most twice what the legs' change maps to through
  // J⁻¹ at the current pose, |Δq_i| ≤ 2·Σ_j |J⁻¹_ij|·max_j |Δl_j|.
  const double change = (target - lengths).cwiseAbs().maxCoeff();
  if (!std::isfinite(change)) return false;
  const int steps = std::clamp(static_cast<int>(std::ceil(change / kFkStepM)), 1, kFkMaxSteps);
  out.pose = pose;
  for (int k = 1; k <= steps; ++k) {
    const kinematics::Vec6 from = out.pose;
    const double s = static_cast<double>(k) / steps;
    out =
        kinematics::forward_kinematics(hexapod_, lengths + s * (target - lengths), from, kFkIterations, kFkToleranceM);
    if (!out.converged || !out.pose.allFinite() ||
        !((out.pose - from).cwiseAbs().array() <= 2.0 * dof_reach_.array() * (change / steps) + 1e-9).all())
      return false;
  }
  return true;
}

bool SafetyLimiter::leg_space_candidate(const kinematics::Vec6& a, const kinematics::Vec6* max_velocity_step,
                                        PlatformState& out, kinematics::LegState& legs_out, double& rcond_out) const {
  const double dt = dt_;
  // The legs, integrated exactly: every bound of the leg law holds for them by construction.
  legs_out.length = leg_state_.length + leg_state_.velocity * dt + 0.5 * a * dt * dt;
  legs_out.velocity = leg_state_.velocity + a * dt;
  legs_out.acceleration = a;
  kinematics::ForwardResult fk;
  if (!follow_legs(state_.pose, leg_state_.length, legs_out.length, fk)) return false;
  // DOF rates: q̇ = J⁻¹·l̇, q̈ = J⁻¹·(l̈ − J̇q̇), so the command's legs are the integrated ones.
  const Eigen::PartialPivLU<kinematics::Mat6> lu = kinematics::jacobian(hexapod_, fk.pose).partialPivLu();
  rcond_out = lu.rcond();
  if (!(rcond_out >= kMinFallbackRcond)) return false;
  out.pose = fk.pose;
  out.velocity = lu.solve(legs_out.velocity);
  out.acceleration = lu.solve(a - kinematics::velocity_product(hexapod_, out.pose, out.velocity));
  if (!out.all_finite()) return false;
  if (max_velocity_step == nullptr) return true;
  // The guard of a tracking step (the braking fallback is never refused). The DOF motion stays
  // sane: no DOF velocity beyond the sanity box's unless it slows down, and no DOF velocity change
  // beyond `max_velocity_step` (the sanity box's acceleration, or what the legs' acceleration
  // allows through J⁻¹). At such rates the velocity-product terms J̇q̇ stay small, so braking too
  // changes the DOF velocities by little more than J⁻¹·a_max·dt. And where every leg stops
  // when all brake at a_max from the new state, the pose must exist (forward kinematics
  // converges), J there may not be conditioned worse than kMinRcond unless it is better than
  // now, and no DOF may be beyond the sanity box (angles ±60°) further out than now. The braking
  // path between is at most v_max²/(2·a_max) of leg travel
  // (docs/design/safety-limiter.md#leg-space-limiter-actuators).
  for (std::size_t i = 0; i < kDofCount; ++i) {
    const auto e = static_cast<Eigen::Index>(i);
    const double v = out.velocity(e), v_now = state_.velocity(e);
    if (std::abs(v) > dof_limits_.dof[i].velocity && std::abs(v) > std::abs(v_now)) return false;
    if (!(std::abs(v - v_now) <= (*max_velocity_step)(e))) return false;
  }
  // Where braking at a_max stops each leg, in ticks: n full ticks, then the rest r in one tick
  // (which travels ½·r·dt, more than r²/2a: up to a_max·dt²/8 beyond the continuous v²/2a).
  const double a_stop = leg_bounds().acceleration;
  kinematics::Vec6 stop;
  for (Eigen::Index i = 0; i < 6; ++i) {
    const double v = std::abs(legs_out.velocity(i));
    const double n = std::floor(v / (a_stop * dt));
    const double r = v - n * a_stop * dt;
    const double distance = v * n * dt - 0.5 * a_stop * n * n * dt * dt + 0.5 * r * dt;
    stop(i) = legs_out.length(i) + std::copysign(distance, legs_out.velocity(i));
  }
  kinematics::ForwardResult at_stop;
  if (!follow_legs(out.pose, legs_out.length, stop, at_stop)) return false;
  const double rcond_stop = kinematics::jacobian(hexapod_, at_stop.pose).partialPivLu().rcond();
  // Both the new state and where it stops: conditioned at least kMinRcond, or better than now.
  for (const double rc : {rcond_out, rcond_stop})
    if (!(rc >= kMinRcond) && !(rc >= rcond_)) return false;
  for (std::size_t i = 0; i < kDofCount; ++i) {
    const auto e = static_cast<Eigen::Index>(i);
    const DofLimits& l = dof_limits_.dof[i];
    for (const double q : {out.pose(e), at_stop.pose(e)})
      if ((q > l.position_max && q > state_.pose(e)) || (q < l.position_min && q < state_.pose(e))) return false;
  }
  return true;
}

const PlatformState& SafetyLimiter::step_actuators(const PlatformState& requested) {
  const double dt = dt_;
  const double w = tracking_w_;
  request_finite_ = requested.all_finite();
  acting_ = !request_finite_;
  const LegBounds b = leg_bounds();
  // The request's legs. Saturated first: poses into the sanity box (inverse kinematics of a
  // sensible pose, no angle wrap-around), rates into the request bounds (nothing can overflow).
  kinematics::LegState target;
  bool track = request_finite_;
  if (track) {
    PlatformState request;
    for (std::size_t i = 0; i < kDofCount; ++i) {
      const auto e = static_cast<Eigen::Index>(i);
      const DofLimits& l = dof_limits_.dof[i];
      const RequestBound& rb = request_bound_[i];
      request.pose(e) = std::clamp(requested.pose(e), l.position_min, l.position_max);
      request.velocity(e) = std::clamp(requested.velocity(e), -rb.velocity, rb.velocity);
      request.acceleration(e) = std::clamp(requested.acceleration(e), -rb.acceleration, rb.acceleration);
    }
    if (request.pose != requested.pose || request.velocity != requested.velocity ||
        request.acceleration != requested.acceleration)
      acting_ = true;
    target = kinematics::legs(hexapod_, request);
  }
  // Per leg, the law of the box (tracking, then velocity, braking curve and stroke), and its
  // braking fallback: to rest at a_max within the same interval. The interval always contains
  // the braking acceleration from a state inside the braking curve (docs/design/safety-limiter.md),
  // so the fallback is feasible for the legs by construction.
  kinematics::Vec6 a_track, a_stop;
  for (Eigen::Index i = 0; i < 6; ++i) {
    const double p = leg_state_.length(i), v = leg_state_.velocity(i);
    const double brake = std::clamp(-v / dt, -b.acceleration, b.acceleration);
    double a = brake;
    if (track) {
      const double a_req = target.acceleration(i);
      const double p_pred = p + v * dt + 0.5 * a_req * dt * dt;
      const double v_pred = v + a_req * dt;
      a = a_req + w * w * (target.length(i) - p_pred) + 2.0 * w * (target.velocity(i) - v_pred);
      if (!std::isfinite(a)) a = brake;
    }
    const auto [lo, hi] = axis_interval(p, v, b.min_length, b.max_length, b.velocity, b.acceleration, b.braking, dt);
    // lo > hi only from a state outside the braking curve (never produced here): brake hardest
    // towards the inside.
    const double inward = (b.max_length - p) < (p - b.min_length) ? -b.acceleration : b.acceleration;
    a_track(i) = std::clamp(lo <= hi ? std::clamp(a, lo, hi) : inward, -b.acceleration, b.acceleration);
    a_stop(i) = std::clamp(lo <= hi ? std::clamp(brake, lo, hi) : inward, -b.acceleration, b.acceleration);
    if (a_track(i) != a) acting_ = true;
  }
  // Σ_j |J⁻¹_ij| at the current pose (NaN where J is singular: every candidate is then refused),
  // and the guard's bound on a DOF velocity change: max(sanity box acceleration, that·a_max)·dt.
  dof_reach_ = kinematics::jacobian(hexapod_, state_.pose).inverse().cwiseAbs().rowwise().sum();
  kinematics::Vec6 max_step;
  for (Eigen::Index i = 0; i < 6; ++i)
    max_step(i) =
        std::max(dof_limits_.dof[static_cast<std::size_t>(i)].acceleration, dof_reach_(i) * b.acceleration) * dt;
  PlatformState next;
  kinematics::LegState next_legs;
  double rcond = 0.0;
  if (!leg_space_candidate(a_track, &max_step, next, next_legs, rcond)) {
    acting_ = true;
    // Bisection on s in a = a_stop + s·(a_track − a_stop), every such a inside each leg's
    // interval: the largest s that passes the guard found, s = 0 (braking) taken unguarded.
    double lo = 0.0, hi = 1.0;
    for (int k = 0; k < kLegBisections; ++k) {
      const double mid = 0.5 * (lo + hi);
      (leg_space_candidate(a_stop + mid * (a_track - a_stop), &max_step, next, next_legs, rcond) ? lo : hi) = mid;
    }
    if (!leg_space_candidate(a_stop + lo * (a_track - a_stop), lo > 0.0 ? &max_step : nullptr, next, next_legs,
                             rcond)) {
      // Forward kinematics failed or J is singular even for braking (the guard keeps a margin for
      // this; no test stream reaches it on the default rig). Brake per DOF, finite and
      // velocity-continuous; the engine's leg check then decides (fault and park).
      const DofLimits* l = dof_limits_.dof.data();
      kinematics::Vec6 a;
      for (Eigen::Index i = 0; i < 6; ++i)
        a(i) = std::clamp(-state_.velocity(i) / dt, -l[i].acceleration, l[i].acceleration);
      integrate(a, next);
      next_legs = kinematics::legs(hexapod_, next);
      rcond = kinematics::jacobian(hexapod_, next.pose).partialPivLu().rcond();
    }
  }
  state_ = next;
  leg_state_ = next_legs;
  rcond_ = rcond;
  legs_ = kinematics::legs(hexapod_, state_);
  return state_;
}

const PlatformState& SafetyLimiter::step(const PlatformState& requested) {
  if (mode_ == WorkspaceMode::kActuators) return step_actuators(requested);
  const double dt = dt_;
  const double w = tracking_w_;
  request_finite_ = requested.all_finite();
  acting_ = !request_finite_;
  bool saturated = false;
  const bool box_only = mode_ == WorkspaceMode::kBox;
  kinematics::Vec6 a_wanted, a_box, box_lo, box_hi;
  for (std::size_t i = 0; i < kDofCount; ++i) {
    const auto e = static_cast<Eigen::Index>(i);
    const DofLimits& l = dof_limits_.dof[i];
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

    // Velocity bound, braking curve (stopping before a bound with braking_fraction·a_max) and
    // the position itself after the step.
    const AxisInterval bound = axis_interval(p, v, l.position_min, l.position_max, l.velocity, l.acceleration,
                                             settings_.braking_fraction * l.acceleration, dt);
    const double lo = bound.lo, hi = bound.hi;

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
    if (!box_only) {
      a_wanted(e) = a;
      a_box(e) = a_out;
      box_lo(e) = std::max(-l.acceleration, std::min(lo, hi));
      box_hi(e) = std::min(l.acceleration, std::max(lo, hi));
      continue;
    }
    if (a_out != a) acting_ = true;

    double p_new = p + v * dt + 0.5 * a_out * dt * dt;
    double v_new = v + a_out * dt;
    // Last line of defence (unreachable from inside the envelope): never report a violation.
    if (p_new > l.position_max) {
      p_new = l.position_max;
      v_new = std::min(v_new, 0.0);
      acting_ = true;
    }
    if (p_new < l.position_min) {
      p_new = l.position_min;
      v_new = std::max(v_new, 0.0);
      acting_ = true;
    }
    v_new = std::clamp(v_new, -l.velocity, l.velocity);
    state_.pose(e) = p_new;
    state_.velocity(e) = v_new;
    state_.acceleration(e) = a_out;
  }
  if (saturated) acting_ = true;
  if (box_only) {
    legs_ = kinematics::legs(hexapod_, state_);
    return state_;
  }

  // Leg space. The candidate: the box-limited acceleration (the sanity box under actuators).
  const kinematics::Vec6 wanted = a_box;
  if (a_box != a_wanted) acting_ = true;
  kinematics::Vec6 chosen = wanted;
  kinematics::LegState legs;
  if (!legs_feasible(wanted, legs)) {
    acting_ = true;
    kinematics::Vec6 fallback = leg_fallback();
    const kinematics::Vec6 inside_box = fallback.cwiseMax(box_lo).cwiseMin(box_hi);
    if (legs_feasible(inside_box, legs)) fallback = inside_box;  // else the legs win over the box
    // Bisection on s in a = fallback + s·(wanted − fallback): the largest feasible s found.
    double lo = 0.0, hi = 1.0;
    for (int k = 0; k < kBisections; ++k) {
      const double mid = 0.5 * (lo + hi);
      (legs_feasible(fallback + mid * (wanted - fallback), legs) ? lo : hi) = mid;
    }
    chosen = fallback + lo * (wanted - fallback);
  }
  PlatformState next;
  integrate(chosen, next);
  state_ = next;
  legs_ = kinematics::legs(hexapod_, state_);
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

std::string LegExcess::describe() const {
  const char* what = kind == LimitKind::kPosition   ? "length"
                     : kind == LimitKind::kVelocity ? "velocity"
                                                    : "acceleration";
  const char* unit = kind == LimitKind::kPosition ? "m" : kind == LimitKind::kVelocity ? "m/s" : "m/s^2";
  std::ostringstream s;
  s << "leg " << leg + 1 << ' ' << what << ' ' << value << ' ' << unit << " exceeds the limit " << limit << ' ' << unit;
  return s.str();
}

std::optional<LegExcess> check_leg_command(const PlatformState& command, const PlatformState& previous,
                                           const kinematics::HexapodGeometry& hexapod, double dt, double tolerance) {
  const kinematics::ActuatorLimits& a = hexapod.actuator;
  if (!command.all_finite()) return LegExcess{0, LimitKind::kPosition, NAN, a.max_length_m};
  const kinematics::LegState now = kinematics::legs(hexapod, command);
  const kinematics::LegState before = kinematics::legs(hexapod, previous);
  for (std::size_t i = 0; i < kinematics::kLegCount; ++i) {
    const auto e = static_cast<Eigen::Index>(i);
    const double l = now.length(e), v = now.velocity(e), acc = now.acceleration(e);
    if (!(l <= a.max_length_m * (1 + tolerance))) return LegExcess{i, LimitKind::kPosition, l, a.max_length_m};
    if (!(l >= a.min_length_m * (1 - tolerance))) return LegExcess{i, LimitKind::kPosition, l, a.min_length_m};
    if (!(std::abs(v) <= a.velocity_m_s * (1 + tolerance)))
      return LegExcess{i, LimitKind::kVelocity, v, std::copysign(a.velocity_m_s, v)};
    if (!(std::abs(acc) <= a.acceleration_m_s2 * (1 + tolerance)))
      return LegExcess{i, LimitKind::kAcceleration, acc, std::copysign(a.acceleration_m_s2, acc)};
    const double step = v - before.velocity(e);
    if (!(std::abs(step) <= a.acceleration_m_s2 * dt * (1 + tolerance) + 1e-12))
      return LegExcess{i, LimitKind::kAcceleration, step / dt, std::copysign(a.acceleration_m_s2, step)};
  }
  return std::nullopt;
}

PlatformState neutral_return_step(const PlatformState& current, double dt, const NeutralReturnSettings& s) {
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

#include "controllers/vehicle/driver.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <utility>

namespace otolith::vehicle {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kPathResolution_m = 0.1;
/// Below this speed v_ref = 0 means "stopped": the driver switches from the PI to the holding
/// brake instead of chasing an asymptotically vanishing speed error.
constexpr double kStopSpeed_m_s = 0.3;
/// Bound on the acceleration controller's integral correction [m/s^2].
constexpr double kAccelIntegralLimit_m_s2 = 2.0;

double wrap_angle(double angle_rad) {
  return std::remainder(angle_rad, 2.0 * kPi);
}

double lerp(double a, double b, double u) {
  return a + (b - a) * u;
}

}  // namespace

// ------------------------------------------------------------------------------------------------
// Path

Path::Path(double x_m, double y_m, double heading_rad) {
  points_.push_back(PathPoint{0.0, x_m, y_m, heading_rad, 0.0});
}

void Path::curvature_segment(double length_m, double curvature_start, double curvature_end) {
  if (!(length_m > 0.0)) return;
  const int n = std::max(1, static_cast<int>(std::ceil(length_m / kPathResolution_m)));
  const double ds = length_m / n;
  PathPoint p = points_.back();
  for (int i = 0; i < n; ++i) {
    const double ka = lerp(curvature_start, curvature_end, static_cast<double>(i) / n);
    const double kb = lerp(curvature_start, curvature_end, static_cast<double>(i + 1) / n);
    // Curvature is linear within the step, so the heading is quadratic: exact heading at the
    // midpoint, midpoint rule for the position.
    const double heading_mid = p.heading_rad + ds * (3.0 * ka + kb) / 8.0;
    p.x_m += ds * std::cos(heading_mid);
    p.y_m += ds * std::sin(heading_mid);
    p.heading_rad += ds * 0.5 * (ka + kb);
    p.s_m += ds;
    p.curvature_per_m = kb;
    points_.push_back(p);
  }
}

Path& Path::straight(double length_m) {
  curvature_segment(length_m, 0.0, 0.0);
  return *this;
}

Path& Path::turn(double radius_m, double angle_rad, double transition_m) {
  if (!(radius_m > 0.0) || transition_m < 0.0) {
    throw std::invalid_argument("Path::turn: radius must be > 0 and transition >= 0");
  }
  const double curvature = std::copysign(1.0 / radius_m, angle_rad);
  // Each clothoid turns the heading by κ L_t / 2, so both together by κ L_t.
  const double arc_m = std::abs(angle_rad) * radius_m - transition_m;
  if (arc_m < -1e-9) throw std::invalid_argument("Path::turn: transitions exceed the angle");
  curvature_segment(transition_m, 0.0, curvature);
  curvature_segment(arc_m, curvature, curvature);
  curvature_segment(transition_m, curvature, 0.0);
  return *this;
}

Path& Path::lateral_shift(double length_m, const std::function<double(double)>& offset_m) {
  if (!(length_m > 0.0)) return *this;
  const PathPoint base = points_.back();
  const double c = std::cos(base.heading_rad);
  const double s = std::sin(base.heading_rad);
  const int n = std::max(1, static_cast<int>(std::ceil(length_m / kPathResolution_m)));
  constexpr double kStep = 1e-3;  // finite-difference step for the offset's derivatives [m]
  for (int i = 1; i <= n; ++i) {
    const double xi = length_m * i / n;
    const double o = offset_m(xi);
    const double o_plus = offset_m(xi + kStep);
    const double o_minus = offset_m(xi - kStep);
    const double slope = (o_plus - o_minus) / (2.0 * kStep);
    const double second = (o_plus - 2.0 * o + o_minus) / (kStep * kStep);
    PathPoint p;
    p.x_m = base.x_m + xi * c - o * s;
    p.y_m = base.y_m + xi * s + o * c;
    p.heading_rad = base.heading_rad + std::atan(slope);
    p.curvature_per_m = second / std::pow(1.0 + slope * slope, 1.5);
    const PathPoint& previous = points_.back();
    p.s_m = previous.s_m + std::hypot(p.x_m - previous.x_m, p.y_m - previous.y_m);
    points_.push_back(p);
  }
  return *this;
}

Path& Path::lane_change(double offset_m, double length_m) {
  return lateral_shift(length_m, [offset_m, length_m](double xi) {
    const double u = std::clamp(xi / length_m, 0.0, 1.0);
    return offset_m * (u - std::sin(2.0 * kPi * u) / (2.0 * kPi));
  });
}

PathPoint Path::at(double s_m) const {
  const PathPoint& last = points_.back();
  if (s_m >= last.s_m) {
    PathPoint p = last;
    const double extra = s_m - last.s_m;
    p.x_m += extra * std::cos(last.heading_rad);
    p.y_m += extra * std::sin(last.heading_rad);
    p.s_m = s_m;
    p.curvature_per_m = 0.0;
    return p;
  }
  if (s_m <= 0.0) return points_.front();
  const auto upper =
      std::upper_bound(points_.begin(), points_.end(), s_m, [](double s, const PathPoint& p) { return s < p.s_m; });
  const PathPoint& b = *upper;
  const PathPoint& a = *(upper - 1);
  const double u = (s_m - a.s_m) / (b.s_m - a.s_m);
  return PathPoint{s_m, lerp(a.x_m, b.x_m, u), lerp(a.y_m, b.y_m, u), lerp(a.heading_rad, b.heading_rad, u),
                   lerp(a.curvature_per_m, b.curvature_per_m, u)};
}

PathProjection Path::project(double x_m, double y_m, std::size_t hint) const {
  // Local descent from the hint: the car moves a few points per sample and the paths have radii
  // of tens of metres, so the nearest vertex is found by walking downhill.
  const auto distance_sq = [&](std::size_t i) {
    const double dx = x_m - points_[i].x_m;
    const double dy = y_m - points_[i].y_m;
    return dx * dx + dy * dy;
  };
  std::size_t i = std::min(hint, points_.size() - 1);
  double best = distance_sq(i);
  while (i + 1 < points_.size() && distance_sq(i + 1) <= best) best = distance_sq(++i);
  while (i > 0 && distance_sq(i - 1) < best) best = distance_sq(--i);

  // Project on the better of the two adjacent segments; the first and last segments extend
  // beyond the path's ends.
  PathProjection result;
  double best_sq = 1e300;
  const std::size_t first = i > 0 ? i - 1 : 0;
  const std::size_t last = std::min(i, points_.size() - 2);
  if (points_.size() < 2) {
    const PathPoint& p = points_.front();
    const double c = std::cos(p.heading_rad);
    const double s = std::sin(p.heading_rad);
    result.s_m = (x_m - p.x_m) * c + (y_m - p.y_m) * s;
    result.lateral_offset_m = -(x_m - p.x_m) * s + (y_m - p.y_m) * c;
    result.heading_rad = p.heading_rad;
    return result;
  }
  for (std::size_t k = first; k <= last; ++k) {
    const PathPoint& a = points_[k];
    const PathPoint& b = points_[k + 1];
    const double dx = b.x_m - a.x_m;
    const double dy = b.y_m - a.y_m;
    const double length_sq = dx * dx + dy * dy;
    const double ex = x_m - a.x_m;
    const double ey = y_m - a.y_m;
    double u = (ex * dx + ey * dy) / length_sq;
    const double lower = k == 0 ? -1e300 : 0.0;
    const double upper = k + 2 == points_.size() ? 1e300 : 1.0;
    u = std::clamp(u, lower, upper);
    const double fx = ex - u * dx;
    const double fy = ey - u * dy;
    const double d_sq = fx * fx + fy * fy;
    if (d_sq < best_sq) {
      best_sq = d_sq;
      const double length = std::sqrt(length_sq);
      result.s_m = a.s_m + u * (b.s_m - a.s_m);
      result.lateral_offset_m = (-ex * dy + ey * dx) / length;
      result.heading_rad = lerp(a.heading_rad, b.heading_rad, std::clamp(u, 0.0, 1.0));
      result.index = k;
    }
  }
  return result;
}

// ------------------------------------------------------------------------------------------------
// Driver

DriverObservation observe(const VehicleState& state, double t_s, double accel_x_m_s2) {
  DriverObservation o;
  o.t_s = t_s;
  o.x_m = state.x_m;
  o.y_m = state.y_m;
  o.yaw_rad = state.yaw_rad;
  o.vx_m_s = state.vx_m_s;
  o.vy_m_s = state.vy_m_s;
  o.accel_x_m_s2 = accel_x_m_s2;
  return o;
}

Driver::Driver(Path path, std::vector<LongitudinalPhase> phases, const VehicleParams& vehicle,
               const DriverParams& params)
    : path_(std::move(path)),
      phases_(std::move(phases)),
      vehicle_(vehicle),
      params_(params),
      understeer_(understeer_gradient(vehicle)),
      noise_generator_(params.noise_seed) {
  if (phases_.empty()) throw std::invalid_argument("Driver: no longitudinal phases");
}

double Driver::max_drive_force_n(double speed_m_s) const {
  const double grip_limited = params_.max_drive_accel_g * vehicle_.mass_kg * kGravity;
  return std::min(grip_limited, params_.max_drive_power_w / std::max(speed_m_s, 1.0));
}

void Driver::initialize(const DriverObservation& observation) {
  started_ = true;
  projection_ = path_.project(observation.x_m, observation.y_m, 0);
  speed_reference_ = observation.vx_m_s;
  speed_integral_ = 0.0;
  accel_integral_ = 0.0;
  const LongitudinalMode mode = phases_.front().mode;
  net_force_ = mode == LongitudinalMode::kHold ? -params_.hold_brake_accel_g * vehicle_.mass_kg * kGravity
                                               : driving_resistance_n(vehicle_, observation.vx_m_s);
  steering_ = std::clamp(desired_steering(observation, 0.0), -params_.max_steering_rad, params_.max_steering_rad);
}

double Driver::feedforward_steering(double lateral_accel_m_s2, double speed_m_s, double dt_s) {
  // Inverse of the linear single-track model (Rajamani 2012, sec. 2.3): states (v_y, r), output
  // a_y = v̇_y + r v = C x + D δ with D = C_f/m > 0, so δ = (a_des − C x)/D makes the internal
  // model's a_y exactly the demand. Its zero dynamics are stable (lightly damped at speed), so the
  // internal states stay bounded. Below 5 m/s the coefficients are frozen at 5 m/s.
  const double v = std::max(speed_m_s, 5.0);
  const double m = vehicle_.mass_kg;
  const double iz = vehicle_.yaw_inertia_kg_m2;
  const double df = vehicle_.cog_to_front_axle_m;
  const double dr = vehicle_.cog_to_rear_axle_m;
  const double cf = vehicle_.cornering_stiffness_front_n_per_rad;
  const double cr = vehicle_.cornering_stiffness_rear_n_per_rad;
  const double a11 = -(cf + cr) / (m * v);
  const double a12 = -v + (cr * dr - cf * df) / (m * v);
  const double a21 = (cr * dr - cf * df) / (iz * v);
  const double a22 = -(cf * df * df + cr * dr * dr) / (iz * v);
  const double b1 = cf / m;
  const double b2 = cf * df / iz;
  const double steering = (lateral_accel_m_s2 - a11 * model_vy_ - (a12 + v) * model_r_) / b1;
  const double vy_dot = a11 * model_vy_ + a12 * model_r_ + b1 * steering;
  const double r_dot = a21 * model_vy_ + a22 * model_r_ + b2 * steering;
  model_vy_ += dt_s * vy_dot;
  model_r_ += dt_s * r_dot;
  return steering;
}

double Driver::desired_steering(const DriverObservation& o, double dt_s) {
  const double v = std::max(o.vx_m_s, 0.0);
  projection_ = path_.project(o.x_m, o.y_m, projection_.index);
  // Course angle (direction of the CoG velocity): the lateral error obeys ė = v sin(χ − ψ_path).
  const double course = o.yaw_rad + std::atan2(o.vy_m_s, std::max(o.vx_m_s, 1.0));
  const double heading_error = wrap_angle(course - projection_.heading_rad);
  const double lookahead = std::max(params_.min_lookahead_m, v * params_.lookahead_time_s);
  const double preview_curvature = path_.at(projection_.s_m + v * params_.preview_time_s).curvature_per_m;
  // The demand is smoothed by two first-order lags before the inverse (whose high-frequency gain
  // is three times its static one), and the preview time makes up for their delay of 2τ.
  const double smoothing = dt_s / (params_.feedforward_smoothing_s + dt_s);
  demand_lag1_ += smoothing * (v * v * preview_curvature - demand_lag1_);
  demand_lag2_ += smoothing * (demand_lag1_ - demand_lag2_);
  const double feedforward = feedforward_steering(demand_lag2_, v, dt_s);
  const double feedback_curvature =
      -2.0 * projection_.lateral_offset_m / (lookahead * lookahead) - 2.0 * heading_error / lookahead;
  // Feedback curvature through the steady-state steering characteristic: kinematic part plus the
  // understeer K·a_y (Gillespie 1992, ch. 6).
  return feedforward + (vehicle_.wheelbase_m() + understeer_ * v * v) * feedback_curvature;
}

void Driver::enter_phase(std::size_t index, const DriverObservation& o) {
  const LongitudinalMode previous = phases_[phase_].mode;
  phase_ = index;
  const LongitudinalMode mode = phases_[phase_].mode;
  if (mode == LongitudinalMode::kSpeed && previous != LongitudinalMode::kSpeed) {
    speed_reference_ = std::max(o.vx_m_s, 0.0);
    speed_integral_ = 0.0;
  }
  if (mode == LongitudinalMode::kAcceleration) accel_integral_ = 0.0;
}

void Driver::advance_phase(const DriverObservation& o, double dt_s) {
  if (o.vx_m_s < params_.standstill_speed_m_s) {
    stopped_time_ += dt_s;
  } else {
    stopped_time_ = 0.0;
  }
  while (phase_ + 1 < phases_.size()) {
    const LongitudinalPhase& next = phases_[phase_ + 1];
    bool fire = false;
    switch (next.trigger) {
      case PhaseTrigger::kTime:
        fire = o.t_s >= next.trigger_value;
        break;
      case PhaseTrigger::kDistance:
        fire = projection_.s_m >= next.trigger_value;
        break;
      case PhaseTrigger::kStoppedFor:
        fire = stopped_time_ >= next.trigger_value;
        break;
    }
    if (!fire) break;
    if (params_.reaction_delay_s > 0.0) {
      // Another driver reacts later: the phase begins reaction_delay_s after its trigger.
      triggered_for_ = triggered_for_ < 0.0 ? 0.0 : triggered_for_ + dt_s;
      if (triggered_for_ < params_.reaction_delay_s) break;
      triggered_for_ = -1.0;
    }
    enter_phase(phase_ + 1, o);
  }
}

double Driver::desired_net_force(const DriverObservation& o, double dt_s) {
  const double m = vehicle_.mass_kg;
  const double v = std::max(o.vx_m_s, 0.0);
  const double hold = params_.hold_brake_accel_g * m * kGravity;
  const double max_drive = max_drive_force_n(v);
  const double max_brake = params_.max_brake_accel_g * m * kGravity;
  const double resistance = driving_resistance_n(vehicle_, v);
  const LongitudinalPhase& phase = phases_[phase_];
  // The integrators only run while the previous command was not rate-limited and the new one is
  // not saturated, so neither the pedal build-up nor a force bound winds them up.
  const bool free_pedal = !rate_limited_;
  switch (phase.mode) {
    case LongitudinalMode::kHold:
      return -hold;
    case LongitudinalMode::kFullThrottle:
      return max_drive;
    case LongitudinalMode::kSpeed: {
      const double ramp = std::abs(phase.ramp_m_s2) * dt_s;
      const double dv = std::clamp(phase.target - speed_reference_, -ramp, ramp);
      speed_reference_ += dv;
      if (phase.target <= 0.0 && speed_reference_ <= 0.0 && v < kStopSpeed_m_s) {
        speed_integral_ = 0.0;
        return -hold;
      }
      const double error = speed_reference_ - v;
      const double force =
          m * (dv / dt_s + params_.speed_gain_per_s * error + params_.speed_integral_gain_per_s2 * speed_integral_) +
          resistance;
      const bool pushing_limit = (force > max_drive && error > 0.0) || (force < -max_brake && error < 0.0);
      if (!pushing_limit && free_pedal) speed_integral_ += error * dt_s;
      return force;
    }
    case LongitudinalMode::kAcceleration: {
      const double command = phase.target;
      if (command < 0.0 && v < params_.standstill_speed_m_s) {
        return -std::max(hold, m * std::abs(command));
      }
      const double force = m * (command + params_.accel_integral_gain_per_s * accel_integral_) + resistance;
      const bool saturated = force > max_drive || force < -max_brake;
      // Below ~1 m/s the brake fades (standstill), which is not an error to integrate.
      if (v > 1.0 && free_pedal && !saturated) {
        const double bound = kAccelIntegralLimit_m_s2 / params_.accel_integral_gain_per_s;
        accel_integral_ = std::clamp(accel_integral_ + (command - o.accel_x_m_s2) * dt_s, -bound, bound);
      }
      return force;
    }
  }
  return 0.0;
}

VehicleInputs Driver::update(const DriverObservation& o, double dt_s) {
  if (!(dt_s > 0.0)) throw std::invalid_argument("Driver::update: dt must be > 0");
  if (!started_) {
    started_ = true;
    projection_ = path_.project(o.x_m, o.y_m, 0);
    speed_reference_ = std::max(o.vx_m_s, 0.0);
  }
  // Steering: desired angle, then the angle and rate limits of a human driver.
  const double steer_step = params_.max_steering_rate_rad_s * dt_s;
  const double steer = std::clamp(desired_steering(o, dt_s), -params_.max_steering_rad, params_.max_steering_rad);
  const double steering_before = steering_;
  steering_ += std::clamp(steer - steering_, -steer_step, steer_step);
  if (params_.steering_noise_rad > 0.0) {
    // Gaussian white noise through a 1 Hz first-order low-pass, scaled to the RMS asked for
    // (stationary variance of the filtered noise σ²·a/(2 − a), a the filter's gain per step).
    const double a = 1.0 - std::exp(-2.0 * kPi * 1.0 * dt_s);
    // Box-Muller on raw mt19937_64 output (53 bits each), the same on every platform.
    const double u1 = (static_cast<double>(noise_generator_() >> 11) + 1.0) * 0x1.0p-53;
    const double u2 = static_cast<double>(noise_generator_() >> 11) * 0x1.0p-53;
    const double white = std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * kPi * u2);
    const double noise = noise_ + a * (white * std::sqrt((2.0 - a) / a) * params_.steering_noise_rad - noise_);
    steering_ += noise - noise_;
    noise_ = noise;
  }

  advance_phase(o, dt_s);

  // Pedals: one signed net force (drive > 0, brake < 0) with bounds and a rate limit.
  const double m = vehicle_.mass_kg;
  const double v = std::max(o.vx_m_s, 0.0);
  const double force =
      std::clamp(desired_net_force(o, dt_s), -params_.max_brake_accel_g * m * kGravity, max_drive_force_n(v));
  const double force_step = params_.force_rate_g_per_s * m * kGravity * dt_s;
  net_force_ += std::clamp(force - net_force_, -force_step, force_step);
  rate_limited_ = std::abs(force - net_force_) > 1e-6;

  VehicleInputs u;
  u.steering_angle_rad = steering_;
  u.steering_rate_rad_s = (steering_ - steering_before) / dt_s;
  u.drive_force_n = std::max(net_force_, 0.0);
  u.brake_force_n = std::max(-net_force_, 0.0);
  return u;
}

}  // namespace otolith::vehicle

#include "controllers/classical/classical_washout.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "controllers/frames/frames.hpp"
#include "controllers/washout/tilt_block.hpp"

namespace otolith::cueing {
namespace {
constexpr double kDeg = 3.14159265358979323846 / 180.0;
constexpr const char* kAxes[6] = {"x", "y", "z", "roll", "pitch", "yaw"};

Eigen::Vector3d vec3(const std::vector<double>& v) {
  return {v[0], v[1], v[2]};
}

std::string number(double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.3g", v);
  return buffer;
}

// A filter's discrete matrix at the loop period: stable and without Nyquist ringing (lti.hpp).
void check_filter(const char* parameter, const char* axis, const Eigen::MatrixXd& a, double dt) {
  const lti::DiscreteStability s = lti::discrete_stability(a);
  if (!s.acceptable())
    throw ParameterError(parameter,
                         std::string(axis) + ": the filter discretized at " + number(1.0 / dt) + " Hz " +
                             (s.spectral_radius >= 1.0 ? "is unstable" : "rings at the Nyquist frequency") +
                             " (discrete pole |z| = " + number(std::max(s.spectral_radius, s.nyquist_ringing)) +
                             "); lower the frequency or raise the damping or loop.rate_hz");
}
}  // namespace

// Defaults: chosen by running every built-in scenario (tests/unit/classical_washout_test.cpp
// repeats the check) and keeping the largest onset cues for which the safety limiter never acts,
// with at least ~10 % margin on every displacement, velocity and acceleration. See
// docs/results/washout-defaults.md.
const std::vector<ParameterSpec>& ClassicalWashout::specs() {
  static const std::vector<ParameterSpec> kSpecs = [] {
    std::vector<ParameterSpec> specs = {
        vector_parameter("translation_scale", {0.4, 0.4, 0.4}, 0.0, 2.0, "-",
                         "gain k_t on the specific force (x, y, z−g) fed to the translational channel",
                         {"x", "y", "z"}),
        vector_parameter("translation_limit_m_s2", {2.0, 2.0, 2.5}, 0.0, 50.0, "m/s^2",
                         "saturation of the scaled translational input (x, y, z)", {"x", "y", "z"}),
        vector_parameter("translation_hp_frequency_rad_s", {4.0, 4.0, 3.0}, 0.05, 50.0, "rad/s",
                         "ω_n of the second-order high-pass of the translational channel", {"x", "y", "z"}),
        vector_parameter("translation_hp_damping", {1.0, 1.0, 1.0}, 0.1, 5.0, "-",
                         "ζ of the second-order high-pass of the translational channel", {"x", "y", "z"}),
        vector_parameter("translation_hp_break_frequency_rad_s", {1.0, 1.0, 0.8}, 0.01, 50.0, "rad/s",
                         "ω_b of the first-order high-pass that returns position to zero", {"x", "y", "z"}),
        reordered(vector_parameter("tilt_scale", {0.6, 0.6}, 0.0, 2.0, "-",
                                   "gain on f_y (roll) and f_x (pitch) for tilt coordination", {"roll", "pitch"}),
                  washout::kOldOrder),
        reordered(vector_parameter("tilt_lp_frequency_rad_s", {1.0, 1.0}, 0.05, 50.0, "rad/s",
                                   "ω_lp of the tilt low-pass (roll, pitch)", {"roll", "pitch"}),
                  washout::kOldOrder),
        reordered(vector_parameter("tilt_lp_damping", {1.0, 1.0}, 0.1, 5.0, "-",
                                   "ζ_lp of the tilt low-pass (roll, pitch)", {"roll", "pitch"}),
                  washout::kOldOrder),
        number_parameter("tilt_tracking_gain_1_s", 5.0, 0.1, 100.0, "1/s",
                         "how fast the rate-limited tilt follows the low-passed target"),
        vector_parameter("rotation_scale", {0.5, 0.5, 0.23}, 0.0, 2.0, "-",
                         "gain on the vehicle's Euler rates (roll, pitch, yaw)", {"roll", "pitch", "yaw"}),
        vector_parameter("rotation_limit_deg_s", {20.0, 20.0, 25.0}, 0.0, 200.0, "deg/s",
                         "saturation of the scaled Euler rates (roll, pitch, yaw)", {"roll", "pitch", "yaw"}),
        vector_parameter("rotation_hp_frequency_rad_s", {1.0, 1.0, 0.5}, 0.01, 50.0, "rad/s",
                         "ω of the second-order high-pass on the Euler rates (roll, pitch, yaw)",
                         {"roll", "pitch", "yaw"}),
        vector_parameter("rotation_hp_damping", {1.0, 1.0, 0.9}, 0.1, 5.0, "-",
                         "ζ of the second-order high-pass on the Euler rates (roll, pitch, yaw)",
                         {"roll", "pitch", "yaw"}),
    };
    const auto& tilt = washout::tilt_block_specs();  // declared once for the washouts
    specs.insert(specs.end(), tilt.begin(), tilt.end());
    return specs;
  }();
  return kSpecs;
}

ClassicalWashout::ClassicalWashout() = default;

const std::vector<ParameterSpec>& ClassicalWashout::parameter_specs() const {
  return specs();
}

void ClassicalWashout::configure(const CueingContext& context, const ParameterValues& p) {
  configured_ = false;
  dt_ = context.sample_time_s;
  translation_scale_ = vec3(p.vector("translation_scale"));
  translation_limit_ = vec3(p.vector("translation_limit_m_s2"));
  rotation_scale_ = vec3(p.vector("rotation_scale"));
  rotation_limit_ = vec3(p.vector("rotation_limit_deg_s")) * kDeg;
  const auto& tilt_scale = p.vector("tilt_scale");
  tilt_scale_ = {tilt_scale[0], tilt_scale[1]};  // (roll, pitch), as the tilt channels
  tilt_tracking_gain_ = p.number("tilt_tracking_gain_1_s");

  const Eigen::Vector3d wn = vec3(p.vector("translation_hp_frequency_rad_s"));
  const Eigen::Vector3d zeta = vec3(p.vector("translation_hp_damping"));
  const Eigen::Vector3d wb = vec3(p.vector("translation_hp_break_frequency_rad_s"));
  for (int i = 0; i < 3; ++i) {
    // position/input = s / ((s² + 2ζω_n s + ω_n²)(s + ω_b)): HP3 on acceleration, integrated twice.
    const auto den = lti::poly_multiply({1.0, 2.0 * zeta(i) * wn(i), wn(i) * wn(i)}, {1.0, wb(i)});
    translation_[static_cast<std::size_t>(i)] = lti::KinematicFilter<3>({1.0, 0.0}, den, dt_);
    check_filter("translation_hp_frequency_rad_s", kAxes[i], translation_[static_cast<std::size_t>(i)].discrete_a(),
                 dt_);
  }
  const Eigen::Vector3d wr = vec3(p.vector("rotation_hp_frequency_rad_s"));
  const Eigen::Vector3d zr = vec3(p.vector("rotation_hp_damping"));
  for (int i = 0; i < 3; ++i) {
    // angle/rate = s / (s² + 2ζω s + ω²): HP2 on the Euler rate, integrated once.
    rotation_[static_cast<std::size_t>(i)] =
        lti::KinematicFilter<2>({1.0, 0.0}, {1.0, 2.0 * zr(i) * wr(i), wr(i) * wr(i)}, dt_);
    check_filter("rotation_hp_frequency_rad_s", kAxes[3 + i], rotation_[static_cast<std::size_t>(i)].discrete_a(), dt_);
  }
  // The rate-limited tilt follows its target by r_n = k·(θ* − θ_n), θ_{n+1} = θ_n + ½(r_{n−1} + r_n)·dt
  // (trapezoid). Its error recursion z² − (1 − k·dt/2)·z + k·dt/2 is unstable for k·dt ≥ 2 and
  // rings (|z| > 0.7, a tilt chatter at a quarter of the loop rate) above k·dt = 1: require ≤ 1.
  if (tilt_tracking_gain_ * dt_ > 1.0)
    throw ParameterError("tilt_tracking_gain_1_s",
                         "k·dt = " + number(tilt_tracking_gain_ * dt_) + " at " + number(1.0 / dt_) +
                             " Hz: the tilt tracking step is unstable from 2 and rings above 1; use at most " +
                             number(1.0 / dt_) + " 1/s or raise loop.rate_hz");
  const auto& w_lp = p.vector("tilt_lp_frequency_rad_s");  // (roll, pitch), as the tilt channels
  const auto& z_lp = p.vector("tilt_lp_damping");
  const washout::TiltBlock block = washout::tilt_block(p, context.limits);
  for (std::size_t c = 0; c < 2; ++c) {
    TiltChannel& t = tilt_[c];
    t.low_pass = lti::KinematicFilter<2>({w_lp[c] * w_lp[c]}, {1.0, 2.0 * z_lp[c] * w_lp[c], w_lp[c] * w_lp[c]}, dt_);
    check_filter("tilt_lp_frequency_rad_s", c == 0 ? "roll" : "pitch", t.low_pass.discrete_a(), dt_);
    const washout::TiltAxisLimits& l = c == 0 ? block.roll : block.pitch;
    t.rate_limit = l.rate;
    t.acceleration_limit = l.acceleration;
    t.angle_max = l.angle_max;
    t.angle_min = l.angle_min;
    t.sign = c == 0 ? -1.0 : 1.0;  // φ = −asin(f_y/g), θ = +asin(f_x/g)
  }
  guard_ = vestibular::BodyRateTiltGuard(context.vestibular, dt_, block.felt_rate_fraction);
  // A quarter of the platform's: a band that binds is followed within a few ticks (at the tilts'
  // 10 °/s² the yaw's correction lagged a slalom's reversal and was felt), and a rate change of a
  // tick stays far inside what the limiter allows.
  correction_acceleration_limit_ = {0.25 * context.limits[Dof::kRoll].acceleration,
                                    0.25 * context.limits[Dof::kPitch].acceleration,
                                    0.25 * context.limits[Dof::kYaw].acceleration};
  configured_ = true;
  activate(PlatformState{}, CueInput{});
}

void ClassicalWashout::scaled_inputs(const CueInput& input, Eigen::Vector3d& translation, Eigen::Vector3d& euler_rate,
                                     Eigen::Vector3d& euler_acceleration, Eigen::Vector2d& tilt_force) const {
  const Eigen::Vector3d f_dev = input.specific_force + Eigen::Vector3d(0.0, 0.0, kGravity);
  translation =
      (translation_scale_.array() * f_dev.array()).max(-translation_limit_.array()).min(translation_limit_.array());
  const Eigen::Vector3d beta_dot = frames::euler_rates(input.euler, input.angular_velocity);
  euler_rate = rotation_scale_.cwiseProduct(beta_dot);
  // Small-angle Euler acceleration ≈ body angular acceleration; zero where the input saturates.
  euler_acceleration = rotation_scale_.cwiseProduct(input.angular_acceleration);
  for (int i = 0; i < 3; ++i) {
    if (std::abs(euler_rate(i)) > rotation_limit_(i)) {
      euler_rate(i) = std::copysign(rotation_limit_(i), euler_rate(i));
      euler_acceleration(i) = 0.0;
    }
  }
  tilt_force = {tilt_scale_(0) * input.specific_force.y(), tilt_scale_(1) * input.specific_force.x()};
}

void ClassicalWashout::activate(const PlatformState& current, const CueInput& input) {
  Eigen::Vector3d translation, euler_rate, euler_acceleration;
  Eigen::Vector2d tilt_force;
  scaled_inputs(input, translation, euler_rate, euler_acceleration, tilt_force);
  for (std::size_t i = 0; i < 3; ++i) {
    const auto e = static_cast<Eigen::Index>(i);
    translation_[i].set_kinematics({current.pose(e), current.velocity(e), current.acceleration(e)}, translation(e));
  }
  // The present roll and pitch are taken over by the (unfelt) tilt channel; the rotational
  // high-pass starts at rest, so it does not wash the present attitude out at a felt rate.
  for (std::size_t c = 0; c < 2; ++c) {
    TiltChannel& t = tilt_[c];
    const auto e = static_cast<Eigen::Index>(3 + c);
    t.low_pass.set_kinematics({tilt_force(static_cast<Eigen::Index>(c)), 0.0, 0.0},
                              tilt_force(static_cast<Eigen::Index>(c)));
    t.angle = current.pose(e);
    t.rate = std::clamp(current.velocity(e), -t.rate_limit, t.rate_limit);
    previous_tilt_rate_[c] = t.rate;
  }
  guard_.reset();
  for (std::size_t i = 0; i < 3; ++i) {
    const auto e = static_cast<Eigen::Index>(i);
    const double angle = i == 2 ? current.pose(5) : 0.0;  // yaw has no tilt part
    const double rate = i == 2 ? current.velocity(5) : 0.0;
    rotation_[i].set_kinematics({angle, rate, 0.0}, euler_rate(e), euler_acceleration(e));
  }
  previous_rotation_output_rate_.setZero();
  correction_ = {};
}

double ClassicalWashout::step_tilt(TiltChannel& t, double force, const vestibular::CanalTiltGuard::Interval& felt,
                                   double dt) {
  const lti::Kinematics lp = t.low_pass.step(force);
  const double ratio = std::clamp(lp.position / kGravity, -0.99, 0.99);
  double target = t.sign * std::asin(ratio);
  double target_rate = t.sign * (lp.velocity / kGravity) / std::sqrt(1.0 - ratio * ratio);
  if (target > t.angle_max || target < t.angle_min) {
    target = std::clamp(target, t.angle_min, t.angle_max);
    target_rate = 0.0;
  }
  const double previous_rate = t.rate;
  // Follow the target: proportional near it, and never faster than can be braked at the
  // acceleration limit; then limit the rate (canal threshold) and its change (acceleration).
  const double error = target - t.angle;
  const double approach =
      std::min(tilt_tracking_gain_ * std::abs(error), std::sqrt(2.0 * t.acceleration_limit * std::abs(error)));
  // The canal guard's band (`felt`) keeps the tilt from being felt on top of the rest of the motion
  // (the rotation channel, the yaw when tilted), nor when it reverses; it always contains 0.
  const double desired = std::clamp(target_rate + std::copysign(approach, error), std::max(-t.rate_limit, felt.lo),
                                    std::min(t.rate_limit, felt.hi));
  const double max_change = t.acceleration_limit * dt;
  t.rate = std::clamp(desired, previous_rate - max_change, previous_rate + max_change);
  t.angle += 0.5 * (previous_rate + t.rate) * dt;  // trapezoid: consistent with constant accel
  return (t.rate - previous_rate) / dt;
}

StepResult ClassicalWashout::update(const CueInput& input, double dt, PlatformState& command) {
  if (!configured_ || std::abs(dt - dt_) > 1e-9 * dt_) return StepResult::kError;
  Eigen::Vector3d translation, euler_rate, euler_acceleration;
  Eigen::Vector2d tilt_force;
  scaled_inputs(input, translation, euler_rate, euler_acceleration, tilt_force);
  if (!translation.allFinite() || !euler_rate.allFinite() || !tilt_force.allFinite()) return StepResult::kError;

  for (std::size_t i = 0; i < 3; ++i) {
    const auto e = static_cast<Eigen::Index>(i);
    const lti::Kinematics k = translation_[i].step(translation(e));
    command.pose(e) = k.position;
    command.velocity(e) = k.velocity;
    command.acceleration(e) = k.acceleration;
  }
  // The rotation channel: the high-passed car rates, each Euler rate kept within what the felt
  // bands that follow the car allow (vestibular/canal_guard: no rotation felt the wrong way, none
  // beyond the car's), yaw first, then roll and pitch, the tilts' present rates and the rates
  // chosen before taking their share. What a band takes off accumulates in a correction angle
  // that returns to the filter's path at the tilt tracking gain where the bands allow.
  guard_.observe_car(input.angular_velocity, input.angular_acceleration);
  const vestibular::BodyRateTiltGuard::FeltBands felt = guard_.car_bands();
  std::array<lti::Kinematics, 3> rotation;
  for (std::size_t i = 0; i < 3; ++i) {
    const auto e = static_cast<Eigen::Index>(i);
    rotation[i] = rotation_[i].step(euler_rate(e), euler_acceleration(e));
  }
  const Vec3 rotation_attitude(rotation[0].position + correction_[0].angle + tilt_[0].angle,
                               rotation[1].position + correction_[1].angle + tilt_[1].angle,
                               rotation[2].position + correction_[2].angle);
  Vec3 rates(tilt_[0].rate, tilt_[1].rate, 0.0);
  for (const int axis : {2, 0, 1}) {
    const auto i = static_cast<std::size_t>(axis);
    const lti::Kinematics& k = rotation[i];
    Correction& c = correction_[i];
    const vestibular::CanalTiltGuard::Interval band = guard_.euler_rate_interval(axis, rotation_attitude, rates, felt);
    const double guarded = std::clamp(k.velocity - tilt_tracking_gain_ * c.angle, band.lo, band.hi);
    const double max_change = correction_acceleration_limit_[i] * dt;
    const double previous = c.rate;
    c.rate = std::clamp(guarded - k.velocity, previous - max_change, previous + max_change);
    c.angle += 0.5 * (previous + c.rate) * dt;
    command.pose(3 + axis) = k.position + c.angle;
    command.velocity(3 + axis) = k.velocity + c.rate;
    command.acceleration(3 + axis) = k.acceleration + (c.rate - previous) / dt;
    rates(axis) += command.velocity(3 + axis);
  }
  // The tilts' bands in body rates: at the attitude of the start of the step (the rotation channel's
  // new angles with the tilts' present ones), the rotation channel's rates and the yaw taking their
  // share first.
  const Vec3 attitude(command.pose(3) + tilt_[0].angle, command.pose(4) + tilt_[1].angle, command.pose(5));
  const vestibular::BodyRateTiltGuard::Bands bands =
      guard_.tilt_rate_intervals(attitude, command.velocity.segment<3>(3));
  for (std::size_t c = 0; c < 2; ++c) {
    TiltChannel& t = tilt_[c];
    const auto e = static_cast<Eigen::Index>(3 + c);
    const double tilt_acceleration =
        step_tilt(t, tilt_force(static_cast<Eigen::Index>(c)), c == 0 ? bands.roll : bands.pitch, dt);
    command.pose(e) += t.angle;
    command.velocity(e) += t.rate;
    command.acceleration(e) += tilt_acceleration;
  }
  guard_.advance(command.pose.segment<3>(3), command.velocity.segment<3>(3));
  return command.all_finite() ? StepResult::kOk : StepResult::kError;
}

}  // namespace otolith::cueing

#include "controllers/adaptive/adaptive_washout.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "controllers/lti/discretize.hpp"
#include "controllers/washout/tilt_block.hpp"

namespace otolith::cueing {
namespace {
constexpr double kDeg = 3.14159265358979323846 / 180.0;

Eigen::Vector3d vec3(const std::vector<double>& v) {
  return {v[0], v[1], v[2]};
}
// A (roll, pitch) parameter in the tilt channels' order: (pitch from f_x, roll from f_y).
Eigen::Vector2d tilt_pair(const ParameterValues& p, const std::string& name) {
  const auto c = washout::tilt_channels(p, name);
  return {c[0], c[1]};
}
constexpr const char* kAxes[6] = {"x", "y", "z", "roll", "pitch", "yaw"};

std::string number(double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.3g", v);
  return buffer;
}

// A first-order return θ̇ = u − k θ integrated by the trapezoid with the rate of the previous
// step, θ_{n+1} = θ_n + ½(r_{n−1} + r_n)·h, r_n = u − k θ_n: z² − (1 − k h/2)·z + k h/2, unstable for
// k h ≥ 2 and ringing above k h = 1 (|z| > 0.7); its sensitivity s⁺ = (1 − k h) s + h u flips sign
// above k h = 1. Required: k h ≤ 1 (the parameter bounds keep that down to 10 Hz; checked anyway).
void check_first_order_return(const char* parameter, double k, double h) {
  if (k * h > 1.0)
    throw ParameterError(parameter, number(k) + " 1/s is too fast for " + number(1.0 / h) +
                                        " Hz: k·dt = " + number(k * h) + " must be at most 1 (raise loop.rate_hz)");
}

// Steepest descent p⁺ = (p + G h (W_p p₀ − ∂J/∂p)) / (1 + G h W_p). The gradient's same-step
// dependence on p is ∂²J/∂p² = H (H = f² for a translation gain, W_θ ω² for a rotation gain,
// W_θ f² for a tilt gain, ω² for yaw; f, ω up to their saturation), so a deviation of p is
// multiplied by (1 − G h H)/(1 + G h W_p) per tick: unstable when G h (H − W_p) ≥ 2, and it flips
// between its bounds every tick (a full-authority bang-bang of p·f) long before. Required: the
// factor ≥ −½, i.e. G h (H − W_p/2) ≤ 3/2.
void check_adaptation(const char* parameter, const char* axis, double rate, double curvature, double return_weight,
                      double h) {
  const double factor = (1.0 - rate * h * curvature) / (1.0 + rate * h * return_weight);
  if (!(factor >= -0.5))
    throw ParameterError(
        parameter,
        std::string(axis) + ": G = " + number(rate) + " at " + number(1.0 / h) + " Hz makes the gain adaptation " +
            (factor <= -1.0 ? "unstable" : "ring at the Nyquist frequency") +
            " (G·dt·(H − W_p/2) must be ≤ 1.5 with the worst-case curvature H = " + number(curvature) +
            " from the input saturation); lower it to at most " +
            number(1.5 / (h * std::max(1e-300, curvature - 0.5 * return_weight))) + " or raise loop.rate_hz");
}

template <int N>
void check_interval(const char* name, const Eigen::Matrix<double, N, 1>& lo, const Eigen::Matrix<double, N, 1>& nominal,
                    const Eigen::Matrix<double, N, 1>& hi) {
  for (int i = 0; i < N; ++i)
    if (!(lo(i) <= nominal(i) && nominal(i) <= hi(i)))
      throw ParameterError(name, "the nominal gain must lie inside [min, max]");
}
}  // namespace

// Defaults: chosen with evaluation::evaluate on every built-in scenario (the tests repeat the
// check), see config/otolith.yaml for the reasoning per parameter.
const std::vector<ParameterSpec>& AdaptiveWashout::specs() {
  static const std::vector<ParameterSpec> kSpecs = [] {
    std::vector<ParameterSpec> specs = {
        vector_parameter("translation_damping_1_s", {7.0, 6.0, 6.0}, 0.01, 100.0, "1/s",
                         "d: ẍ = p f − d ẋ − e x (x, y, z)", {"x", "y", "z"}),
        vector_parameter("translation_stiffness_1_s2", {12.0, 9.0, 9.0}, 0.01, 1000.0, "1/s^2",
                         "e: ẍ = p f − d ẋ − e x (x, y, z)", {"x", "y", "z"}),
        reordered(vector_parameter("tilt_washout_1_s", {0.5, 0.5}, 0.0, 10.0, "1/s",
                                   "e_φ, e_θ (roll, pitch): first-order return of the tilt; 0 = the standard form",
                                   {"roll", "pitch"}),
                  washout::kOldOrder),
        number_parameter("yaw_washout_1_s", 0.5, 0.0, 10.0, "1/s", "e_ψ: ψ̇ = p_ψ ω − e_ψ ψ"),
        vector_parameter("translation_gain", {0.25, 0.3, 0.3}, 0.0, 2.0, "-", "nominal p_x, p_y, p_z (p₀)",
                         {"x", "y", "z"}),
        vector_parameter("translation_gain_min", {0.0, 0.0, 0.0}, 0.0, 2.0, "-", "lower bound of p_x, p_y, p_z",
                         {"x", "y", "z"}),
        vector_parameter("translation_gain_max", {0.6, 0.6, 0.6}, 0.0, 2.0, "-", "upper bound of p_x, p_y, p_z",
                         {"x", "y", "z"}),
        vector_parameter("rotation_gain", {0.5, 0.5, 0.5}, 0.0, 2.0, "-",
                         "nominal p_φ, p_θ, p_ψ (p₀) on the body rates", {"roll", "pitch", "yaw"}),
        vector_parameter("rotation_gain_min", {0.0, 0.0, 0.0}, 0.0, 2.0, "-", "lower bound of p_φ, p_θ, p_ψ",
                         {"roll", "pitch", "yaw"}),
        vector_parameter("rotation_gain_max", {1.0, 1.0, 1.0}, 0.0, 2.0, "-", "upper bound of p_φ, p_θ, p_ψ",
                         {"roll", "pitch", "yaw"}),
        reordered(
            vector_parameter("tilt_gain", {0.05, 0.05}, 0.0, 1.0, "rad/s/(m/s^2)",
                             "nominal p_yφ, p_xθ (roll, pitch): e_θ/g makes the sustained tilt f/g", {"roll", "pitch"}),
            washout::kOldOrder),
        reordered(vector_parameter("tilt_gain_min", {0.0, 0.0}, 0.0, 1.0, "rad/s/(m/s^2)",
                                   "lower bound of p_yφ, p_xθ (roll, pitch)", {"roll", "pitch"}),
                  washout::kOldOrder),
        reordered(vector_parameter("tilt_gain_max", {0.055, 0.055}, 0.0, 1.0, "rad/s/(m/s^2)",
                                   "upper bound of p_yφ, p_xθ (roll, pitch)", {"roll", "pitch"}),
                  washout::kOldOrder),
        reordered(
            vector_parameter("tilt_rate_error_weight", {1.0, 1.0}, 0.0, 1e6, "(m/s^2)^2/(rad/s)^2",
                             "W_θ (roll, pitch): weight of the rotation-rate error against f error", {"roll", "pitch"}),
            washout::kOldOrder),
        vector_parameter("velocity_weight", {1.0, 1.0, 1.0}, 0.0, 1e6, "1/s^2",
                         "b: weight of the platform velocity in J (x, y, z)", {"x", "y", "z"}),
        vector_parameter("displacement_weight", {10.0, 10.0, 10.0}, 0.0, 1e6, "1/s^4",
                         "c: weight of the platform displacement in J (x, y, z)", {"x", "y", "z"}),
        number_parameter("yaw_angle_weight", 1.0, 0.0, 1e6, "1/s^2", "weight of the yaw angle in the yaw channel's J"),
        number_parameter("gain_return_weight", 1.0, 0.0, 1e6, "-",
                         "W_p: pulls every gain back toward its nominal value"),
        vector_parameter("translation_adaptation_rate", {0.5, 0.5, 0.5}, 0.0, 1e3, "-",
                         "G of p_x, p_y, p_z (steepest descent step)", {"x", "y", "z"}),
        vector_parameter("rotation_adaptation_rate", {0.5, 0.5, 0.5}, 0.0, 1e3, "-", "G of p_φ, p_θ, p_ψ",
                         {"roll", "pitch", "yaw"}),
        reordered(vector_parameter("tilt_adaptation_rate", {0.0, 0.0}, 0.0, 1e3, "-", "G of p_yφ, p_xθ (roll, pitch)",
                                   {"roll", "pitch"}),
                  washout::kOldOrder),
        number_parameter("yaw_acceleration_limit_deg_s2", 100.0, 0.1, 400.0, "deg/s^2",
                         "limit on the change of the commanded yaw rate"),
    };
    const auto& scaling = washout::input_scaling_specs();  // declared once for the body-rate washouts
    specs.insert(specs.begin(), scaling.begin(), scaling.end());
    const auto& tilt = washout::tilt_block_specs();  // declared once for the washouts
    specs.insert(specs.end(), tilt.begin(), tilt.end());
    return specs;
  }();
  return kSpecs;
}

AdaptiveWashout::AdaptiveWashout() = default;

const std::vector<ParameterSpec>& AdaptiveWashout::parameter_specs() const {
  return specs();
}

void AdaptiveWashout::configure(const CueingContext& context, const ParameterValues& p) {
  configured_ = false;
  dt_ = context.sample_time_s;
  scaling_ = washout::InputScaling::from(p);
  const Eigen::Vector3d d = vec3(p.vector("translation_damping_1_s"));
  const Eigen::Vector3d e = vec3(p.vector("translation_stiffness_1_s2"));
  for (int i = 0; i < 3; ++i) {
    // The constant-acceleration step x⁺ = x + v·h + ½a·h², v⁺ = v + a·h with a = p f − d v − e x
    // (and the sensitivities, the same recursion) has the matrix
    //   [[1 − e h²/2, h − d h²/2], [−e h, 1 − d h]],  trace 2 − d h − e h²/2, det 1 − d h + e h²/2.
    // Jury: stable iff e h/2 < d (det < 1) and d h < 2 (1 + trace + det > 0); 1 − trace + det = e h²
    // > 0 always. Near d h = 2 a pole sits near −1 (a bang-bang at half the loop rate), so the
    // Nyquist margin of lti::DiscreteStability is required too (d h < 3/2 + e h²/6 for real poles).
    const double h = dt_;
    Eigen::Matrix2d step;
    step << 1.0 - 0.5 * e(i) * h * h, h - 0.5 * d(i) * h * h, -e(i) * h, 1.0 - d(i) * h;
    const lti::DiscreteStability s = lti::discrete_stability(step);
    if (!(d(i) > 0.5 * e(i) * h))
      throw ParameterError("translation_damping_1_s",
                           std::string(kAxes[i]) + ": d = " + number(d(i)) +
                               " 1/s must exceed e·dt/2 = " + number(0.5 * e(i) * h) + " at " + number(1.0 / h) +
                               " Hz, else the discrete step is unstable (lower the stiffness or raise loop.rate_hz)");
    if (!(d(i) * h < 2.0) || !s.acceptable())
      throw ParameterError("translation_damping_1_s",
                           std::string(kAxes[i]) + ": d·dt = " + number(d(i) * h) + " at " + number(1.0 / h) +
                               " Hz: the discrete step " +
                               (d(i) * h >= 2.0 || s.spectral_radius >= 1.0
                                    ? "is unstable (needs d·dt < 2)"
                                    : "rings at the Nyquist frequency (pole " + number(-s.nyquist_ringing) + ")") +
                               "; lower the damping to at most " + number(1.5 / h) + " 1/s or raise loop.rate_hz");
    translation_[static_cast<std::size_t>(i)].damping = d(i);
    translation_[static_cast<std::size_t>(i)].stiffness = e(i);
  }
  nominal_ = {vec3(p.vector("translation_gain")), vec3(p.vector("rotation_gain")), tilt_pair(p, "tilt_gain")};
  gain_min_ = {vec3(p.vector("translation_gain_min")), vec3(p.vector("rotation_gain_min")),
               tilt_pair(p, "tilt_gain_min")};
  gain_max_ = {vec3(p.vector("translation_gain_max")), vec3(p.vector("rotation_gain_max")),
               tilt_pair(p, "tilt_gain_max")};
  check_interval<3>("translation_gain", gain_min_.translation, nominal_.translation, gain_max_.translation);
  check_interval<3>("rotation_gain", gain_min_.rotation, nominal_.rotation, gain_max_.rotation);
  check_interval<2>("tilt_gain", gain_min_.tilt, nominal_.tilt, gain_max_.tilt);

  const Eigen::Vector2d w_theta = tilt_pair(p, "tilt_rate_error_weight");  // (pitch, roll): by channel
  const Eigen::Vector3d b = vec3(p.vector("velocity_weight"));
  const Eigen::Vector3d c = vec3(p.vector("displacement_weight"));
  for (std::size_t i = 0; i < 3; ++i) {
    const auto k = static_cast<Eigen::Index>(i);
    weights_[i] = {i < 2 ? w_theta(k) : 0.0, b(k), c(k)};
  }
  const auto washout = washout::tilt_channels(p, "tilt_washout_1_s");  // (pitch, roll): by channel
  const washout::TiltBlock block = washout::tilt_block(p, context.limits);
  for (std::size_t k = 0; k < 2; ++k) {
    Tilt& t = tilt_[k];
    const washout::TiltAxisLimits& l = k == 0 ? block.pitch : block.roll;
    t.washout = washout[k];
    t.sign = k == 0 ? 1.0 : -1.0;  // f_x = ẍ + gθ, f_y = ÿ − gφ [T eq. 3.14]
    t.rate_limit = l.rate;
    t.acceleration_limit = l.acceleration;
    t.angle_max = l.angle_max;
    t.angle_min = l.angle_min;
  }
  guard_ = vestibular::BodyRateTiltGuard(context.vestibular, dt_, block.felt_rate_fraction);
  yaw_washout_ = p.number("yaw_washout_1_s");
  yaw_angle_weight_ = p.number("yaw_angle_weight");
  yaw_acceleration_limit_ =
      std::min(p.number("yaw_acceleration_limit_deg_s2") * kDeg, context.limits[Dof::kYaw].acceleration);
  gain_return_weight_ = p.number("gain_return_weight");
  translation_rate_ = vec3(p.vector("translation_adaptation_rate"));
  rotation_rate_ = vec3(p.vector("rotation_adaptation_rate"));
  tilt_rate_ = tilt_pair(p, "tilt_adaptation_rate");
  for (std::size_t k = 0; k < 2; ++k) check_first_order_return("tilt_washout_1_s", tilt_[k].washout, dt_);
  check_first_order_return("yaw_washout_1_s", yaw_washout_, dt_);
  const Eigen::Vector3d f2 = scaling_.force_limit.cwiseProduct(scaling_.force_limit);
  const Eigen::Vector3d w2 = scaling_.rate_limit.cwiseProduct(scaling_.rate_limit);
  for (int i = 0; i < 3; ++i)
    check_adaptation("translation_adaptation_rate", kAxes[i], translation_rate_(i), f2(i), gain_return_weight_, dt_);
  // Rotation gains: roll with the sway channel's W_θ, pitch with the surge channel's; yaw's J has
  // weight 1 on its rate error.
  check_adaptation("rotation_adaptation_rate", "roll", rotation_rate_(0), weights_[1].rate_error * w2(0),
                   gain_return_weight_, dt_);
  check_adaptation("rotation_adaptation_rate", "pitch", rotation_rate_(1), weights_[0].rate_error * w2(1),
                   gain_return_weight_, dt_);
  check_adaptation("rotation_adaptation_rate", "yaw", rotation_rate_(2), w2(2), gain_return_weight_, dt_);
  check_adaptation("tilt_adaptation_rate", "pitch", tilt_rate_(0), weights_[0].rate_error * f2(0), gain_return_weight_,
                   dt_);
  check_adaptation("tilt_adaptation_rate", "roll", tilt_rate_(1), weights_[1].rate_error * f2(1), gain_return_weight_,
                   dt_);
  configured_ = true;
  activate(PlatformState{}, CueInput{});
}

void AdaptiveWashout::activate(const PlatformState& current, const CueInput& input) {
  (void)input;
  gains_ = nominal_;
  for (std::size_t i = 0; i < 3; ++i) {
    const auto e = static_cast<Eigen::Index>(i);
    Translation& t = translation_[i];
    t.x = current.pose(e);
    t.v = current.velocity(e);
    t.sx = t.sv = 0.0;
  }
  const Eigen::Index rotation[2] = {4, 3};
  for (std::size_t k = 0; k < 2; ++k) {
    Tilt& t = tilt_[k];
    t.angle = current.pose(rotation[k]);
    t.rate = std::clamp(current.velocity(rotation[k]), -t.rate_limit, t.rate_limit);
    t.s_rotation = t.s_tilt = t.s_rate_rotation = t.s_rate_tilt = 0.0;
  }
  guard_.reset();
  yaw_angle_ = current.pose(5);
  yaw_rate_ = current.velocity(5);
  yaw_sensitivity_ = 0.0;
  cost_ = 0.0;
}

// Steepest descent with the W_p pull toward p₀ taken implicitly (stable for any G·W_p·dt).
double AdaptiveWashout::adapt(double p, double gradient, double p0, double rate, double lo, double hi) const {
  const double g_dt = rate * dt_;
  const double next = (p + g_dt * (gain_return_weight_ * p0 - gradient)) / (1.0 + g_dt * gain_return_weight_);
  return std::clamp(next, lo, hi);
}

StepResult AdaptiveWashout::update(const CueInput& input, double dt, PlatformState& command) {
  if (!configured_ || std::abs(dt - dt_) > 1e-9 * dt_) return StepResult::kError;
  Eigen::Vector3d force, rate;
  scaling_.apply(input.specific_force, input.angular_velocity, force, rate);
  if (!force.allFinite() || !rate.allFinite()) return StepResult::kError;
  double cost = 0.0;

  // Translations (x, y, z); the accelerations also enter the coupled channels' felt force.
  Eigen::Vector3d acceleration, sensitivity_acceleration;
  for (std::size_t i = 0; i < 3; ++i) {
    const auto k = static_cast<Eigen::Index>(i);
    Translation& t = translation_[i];
    acceleration(k) = gains_.translation(k) * force(k) - t.damping * t.v - t.stiffness * t.x;
    sensitivity_acceleration(k) = force(k) - t.damping * t.sv - t.stiffness * t.sx;
  }

  {  // yaw first: the tilts' canal guard gives this step's yaw rate its share of roll and pitch
    const double omega = rate(2), p_yaw = gains_.rotation(2);
    const double desired = p_yaw * omega - yaw_washout_ * yaw_angle_;
    const double rate_error = omega - desired;
    cost += 0.5 * rate_error * rate_error + 0.5 * yaw_angle_weight_ * yaw_angle_ * yaw_angle_;
    const double gradient =
        -rate_error * (omega - yaw_washout_ * yaw_sensitivity_) + yaw_angle_weight_ * yaw_angle_ * yaw_sensitivity_;
    // Not felt the wrong way nor beyond the car's, in roll and pitch too when tilted (the canal
    // guard's bands that follow the car), the tilts' present rates taking their share.
    guard_.observe_car(input.angular_velocity, input.angular_acceleration);
    const vestibular::CanalTiltGuard::Interval band =
        guard_.euler_rate_interval(2, Vec3(tilt_[1].angle, tilt_[0].angle, yaw_angle_),
                                   Vec3(tilt_[1].rate, tilt_[0].rate, 0.0), guard_.car_bands());
    const double change = yaw_acceleration_limit_ * dt;
    const double r = std::clamp(std::clamp(desired, band.lo, band.hi), yaw_rate_ - change, yaw_rate_ + change);
    const double angle = yaw_angle_ + 0.5 * (yaw_rate_ + r) * dt;
    command.pose(5) = angle;
    command.velocity(5) = r;
    command.acceleration(5) = (r - yaw_rate_) / dt;
    yaw_sensitivity_ += dt * (omega - yaw_washout_ * yaw_sensitivity_);
    yaw_angle_ = angle;
    yaw_rate_ = r;
    gains_.rotation(2) =
        adapt(p_yaw, gradient, nominal_.rotation(2), rotation_rate_(2), gain_min_.rotation(2), gain_max_.rotation(2));
  }
  // The tilts' bands in body rates, at the attitude of the start of the step with this step's yaw
  // rate taking its share first (yaw during a pitch tilt is felt in roll).
  const vestibular::BodyRateTiltGuard::Bands bands =
      guard_.tilt_rate_intervals(Vec3(tilt_[1].angle, tilt_[0].angle, yaw_angle_), Vec3(0.0, 0.0, yaw_rate_));
  // Coupled channels: 0 surge/pitch (f_x, ω_y), 1 sway/roll (f_y, ω_x).
  const Eigen::Index rotation_dof[2] = {4, 3};
  const Eigen::Index rate_axis[2] = {1, 0};
  for (std::size_t c = 0; c < 2; ++c) {
    const auto k = static_cast<Eigen::Index>(c);
    Tilt& t = tilt_[c];
    Translation& tr = translation_[c];
    const Weights& w = weights_[c];
    const double f = force(k), omega = rate(rate_axis[c]);
    const double p_rot = gains_.rotation(rate_axis[c]), p_tilt = gains_.tilt(k);
    const double desired = p_rot * omega + t.sign * p_tilt * f - t.washout * t.angle;

    // Tilt: below the canal threshold, not felt by the canals when it reverses (the guard), slow
    // enough near the angle limit to stop there.
    const double up = std::sqrt(2.0 * t.acceleration_limit * std::max(0.0, t.angle_max - t.angle));
    const double down = -std::sqrt(2.0 * t.acceleration_limit * std::max(0.0, t.angle - t.angle_min));
    const vestibular::CanalTiltGuard::Interval& felt = c == 0 ? bands.pitch : bands.roll;
    const double rate_lo = std::max({-t.rate_limit, down, felt.lo}), rate_hi = std::min({t.rate_limit, up, felt.hi});
    const double step_lo = t.rate - t.acceleration_limit * dt, step_hi = t.rate + t.acceleration_limit * dt;
    const double limited = std::clamp(desired, rate_lo, rate_hi);
    const double r = std::clamp(limited, step_lo, step_hi);
    // ∂r/∂p through the limiter: the unlimited rate's where it passes, the previous rate's where
    // the acceleration step binds (r = previous ± a·dt), 0 where a rate or angle bound holds it.
    double s_rate_rotation = 0.0, s_rate_tilt = 0.0;
    if (r != limited) {
      s_rate_rotation = t.s_rate_rotation;
      s_rate_tilt = t.s_rate_tilt;
    } else if (limited == desired) {
      s_rate_rotation = omega - t.washout * t.s_rotation;
      s_rate_tilt = t.sign * f - t.washout * t.s_tilt;
    }

    // The felt errors of this step and the gradients of J [T §3.1.2.2], with θ̇_s the rate the
    // platform gets.
    const double felt_error = f - (acceleration(k) + t.sign * kGravity * t.angle);
    const double rate_error = omega - r;
    cost += 0.5 * felt_error * felt_error + 0.5 * w.rate_error * rate_error * rate_error +
            0.5 * w.velocity * tr.v * tr.v + 0.5 * w.displacement * tr.x * tr.x;
    const double grad_translation =
        -felt_error * sensitivity_acceleration(k) + w.velocity * tr.v * tr.sv + w.displacement * tr.x * tr.sx;
    const double grad_rotation =
        -felt_error * t.sign * kGravity * t.s_rotation - w.rate_error * rate_error * s_rate_rotation;
    const double grad_tilt = -felt_error * t.sign * kGravity * t.s_tilt - w.rate_error * rate_error * s_rate_tilt;

    const double angle = t.angle + 0.5 * (t.rate + r) * dt;
    command.pose(rotation_dof[c]) = angle;
    command.velocity(rotation_dof[c]) = r;
    command.acceleration(rotation_dof[c]) = (r - t.rate) / dt;
    // The angle's sensitivities follow its own (trapezoid) recursion.
    t.s_rotation += 0.5 * (t.s_rate_rotation + s_rate_rotation) * dt;
    t.s_tilt += 0.5 * (t.s_rate_tilt + s_rate_tilt) * dt;
    t.s_rate_rotation = s_rate_rotation;
    t.s_rate_tilt = s_rate_tilt;
    t.angle = angle;
    t.rate = r;

    // While the limiter holds the tilt, the channel's gains are frozen: the local gradient of a
    // saturated channel does not describe what a gain change does once it leaves saturation.
    if (r != desired) continue;
    gains_.translation(k) = adapt(gains_.translation(k), grad_translation, nominal_.translation(k),
                                  translation_rate_(k), gain_min_.translation(k), gain_max_.translation(k));
    gains_.rotation(rate_axis[c]) =
        adapt(p_rot, grad_rotation, nominal_.rotation(rate_axis[c]), rotation_rate_(rate_axis[c]),
              gain_min_.rotation(rate_axis[c]), gain_max_.rotation(rate_axis[c]));
    gains_.tilt(k) = adapt(p_tilt, grad_tilt, nominal_.tilt(k), tilt_rate_(k), gain_min_.tilt(k), gain_max_.tilt(k));
  }
  {  // heave: the felt force is the platform's own acceleration
    const Translation& tr = translation_[2];
    const Weights& w = weights_[2];
    const double felt_error = force(2) - acceleration(2);
    cost += 0.5 * felt_error * felt_error + 0.5 * w.velocity * tr.v * tr.v + 0.5 * w.displacement * tr.x * tr.x;
    const double gradient =
        -felt_error * sensitivity_acceleration(2) + w.velocity * tr.v * tr.sv + w.displacement * tr.x * tr.sx;
    gains_.translation(2) = adapt(gains_.translation(2), gradient, nominal_.translation(2), translation_rate_(2),
                                  gain_min_.translation(2), gain_max_.translation(2));
  }
  guard_.advance(command.pose.segment<3>(3), command.velocity.segment<3>(3));
  // Advance the translations (the gains adapted above act from the next step).
  for (std::size_t i = 0; i < 3; ++i) {
    const auto k = static_cast<Eigen::Index>(i);
    Translation& t = translation_[i];
    t.x += t.v * dt + 0.5 * acceleration(k) * dt * dt;
    t.v += acceleration(k) * dt;
    t.sx += t.sv * dt + 0.5 * sensitivity_acceleration(k) * dt * dt;
    t.sv += sensitivity_acceleration(k) * dt;
    command.pose(k) = t.x;
    command.velocity(k) = t.v;
    command.acceleration(k) = acceleration(k);
  }
  cost_ = cost;
  return command.all_finite() ? StepResult::kOk : StepResult::kError;
}

}  // namespace otolith::cueing

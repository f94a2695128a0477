#include "controllers/optimal/optimal_washout.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "controllers/lti/discretize.hpp"

namespace otolith::cueing {
namespace {
constexpr double kDeg = 3.14159265358979323846 / 180.0;
using Eigen::MatrixXd;

Eigen::Vector3d vec3(const std::vector<double>& v) {
  return {v[0], v[1], v[2]};
}

std::string number(double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.3g", v);
  return buffer;
}

// The Riccati gain stabilizes the design model, in which the tilt (yaw) angle is the ZOH
// integral θ⁺ = θ + h·θ̇. update() instead integrates the commanded angle by the trapezoid with
// the previous rate, θ⁺ = θ + ½h(θ̇_prev + θ̇), and feeds it back: one more state. The loop as run,
// (z, θ̇_prev)⁺ = M (z, θ̇_prev) with u = −K₁ z (vehicle input 0, rate limits inactive), must be
// stable with the Nyquist margin of lti::DiscreteStability, at α = 0 and (nonlinear) α_max.
void check_loop_as_run(const lq::ChannelDesign& d, const MatrixXd& k, std::size_t channel, const char* channel_name,
                       double h, double alpha) {
  const Eigen::Index np = d.phi.rows();
  const MatrixXd k1 = k.leftCols(np);
  // The angle state and the input that is its rate: tilt θ (x_d index 3, input 1) in the coupled
  // channels, ψ (x_d index 1, input 0) in yaw; heave has no trapezoid.
  const bool trapezoid = channel != 2;
  const Eigen::Index n = trapezoid ? np + 1 : np;
  MatrixXd m = MatrixXd::Zero(n, n);
  m.topLeftCorner(np, np) = d.phi - d.gamma_input * k1;
  if (trapezoid) {
    const Eigen::Index angle = d.error_states + (channel < 2 ? 3 : 1);
    const Eigen::Index input = channel < 2 ? 1 : 0;
    m.row(angle).setZero();
    m.block(angle, 0, 1, np) = -0.5 * h * k1.row(input);
    m(angle, angle) += 1.0;
    m(angle, np) = 0.5 * h;
    m.block(np, 0, 1, np) = -k1.row(input);
  }
  const lti::DiscreteStability s = lti::discrete_stability(m);
  if (!s.acceptable()) {
    const char* parameter = channel < 2 ? "tilt_rate_weight" : channel == 2 ? "acceleration_weight" : "yaw_rate_weight";
    throw ParameterError(parameter, std::string(channel_name) + " channel" + (alpha > 0.0 ? " at alpha_max" : "") +
                                        ": the loop as run at " + number(1.0 / h) + " Hz " +
                                        (s.spectral_radius >= 1.0 ? "is unstable" : "rings at the Nyquist frequency") +
                                        " (pole |z| = " + number(std::max(s.spectral_radius, s.nyquist_ringing)) +
                                        "); raise the input weights or loop.rate_hz");
  }
}

// No wrong-way onset (issue 24): the LQ gain's feed-forward from the vehicle's specific force to the
// platform's acceleration has the wrong sign (surge: ẍ = −0.45·f at the onset with the defaults,
// K(ẍ, x_n) = +0.45), so a step of force first moves the platform against it (3 m/s²: 6 mm back for
// 1.1 s; sway 10 mm; heave 2.6 mm of 3.4). It is the unconstrained optimum of the filter's own
// model, not the limits' doing (the pure LQ without any clamp gives the same): the vehicle input
// modelled as first-order filtered noise (the more persistent, γ → 0, the larger: γ 10 rad/s 0.4 mm,
// 0.01 rad/s 4.8 mm) against the displacement costs, even with the tilt forbidden (12 mm). The
// evaluator feels it as a cue the wrong way at the onset; clamped, the felt score moves by −2.4 %
// (bumpy-road) to +0.2 % (double-lane-change) per built-in drive (2026-12-23, optimal and nonlinear). So the
// translational acceleration is not let point against the vehicle's (scaled) force while the platform is neither
// displaced nor moving with it: from neutral it cannot start the wrong way, and the washout's return (braking, coming
// back to neutral) stays free. The model state follows the acceleration applied, as for the tilt's limits. Below
// kDirection the force has no direction (a third of the otoliths' 0.17 m/s² threshold, before the scale).
constexpr double kDirection = 0.05;  // [m/s²]
double not_the_wrong_way(double acceleration, double force, double position, double velocity) {
  const double direction = force > kDirection ? 1.0 : force < -kDirection ? -1.0 : 0.0;
  if (direction == 0.0 || acceleration * direction >= 0.0) return acceleration;
  if (position * direction > 0.0 || velocity * direction > 0.0) return acceleration;  // returning, braking
  return 0.0;
}

// One vestibular sensor of a channel's error model: which platform signal it compares with which
// vehicle input. The platform signal is platform_row·x_d + input_row·u_s.
struct Sensor {
  lti::StateSpaceMatrices model;
  int vehicle_input;
  Eigen::RowVectorXd platform_row, input_row;
};
}  // namespace

namespace lq {

ChannelDesign design_channel(ChannelKind kind, const ChannelWeights& w, const vestibular::VestibularParameters& p,
                             double dt) {
  std::vector<Sensor> sensors;
  MatrixXd a_d, b_d;  // platform states x_d
  const bool coupled = kind == ChannelKind::kSurgePitch || kind == ChannelKind::kSwayRoll;
  if (coupled) {
    // x_d = (∫x, x, ẋ, θ), u = (ẍ, θ̇); f_s = ẍ + s·gθ with s = +1 pitch, −1 roll [T eq. 3.14].
    const bool surge = kind == ChannelKind::kSurgePitch;
    const double sign = surge ? 1.0 : -1.0;
    a_d = MatrixXd::Zero(4, 4);
    a_d(0, 1) = 1.0;
    a_d(1, 2) = 1.0;
    b_d = MatrixXd::Zero(4, 2);
    b_d(2, 0) = 1.0;
    b_d(3, 1) = 1.0;
    Sensor otolith{vestibular::otolith_state_space(p.otolith[surge ? 0 : 1]), 0, Eigen::RowVectorXd::Zero(4),
                   Eigen::RowVectorXd::Zero(2)};
    otolith.platform_row(3) = sign * kGravity;
    otolith.input_row(0) = 1.0;
    Sensor canal{vestibular::canal_state_space(p.canal[surge ? 1 : 0]), 1, Eigen::RowVectorXd::Zero(4),
                 Eigen::RowVectorXd::Zero(2)};
    canal.input_row(1) = 1.0;
    sensors = {otolith, canal};
  } else if (kind == ChannelKind::kHeave) {
    // x_d = (∫z, z, ż), u = z̈; the z otolith sees the deviation from 1 g [T §3.2.4.2].
    a_d = MatrixXd::Zero(3, 3);
    a_d(0, 1) = 1.0;
    a_d(1, 2) = 1.0;
    b_d = MatrixXd::Zero(3, 1);
    b_d(2, 0) = 1.0;
    Sensor otolith{vestibular::otolith_state_space(p.otolith[2]), 0, Eigen::RowVectorXd::Zero(3),
                   Eigen::RowVectorXd::Ones(1)};
    sensors = {otolith};
  } else {
    // x_d = (∫ψ, ψ), u = ψ̇.
    a_d = MatrixXd::Zero(2, 2);
    a_d(0, 1) = 1.0;
    b_d = MatrixXd::Zero(2, 1);
    b_d(1, 0) = 1.0;
    Sensor canal{vestibular::canal_state_space(p.canal[2]), 0, Eigen::RowVectorXd::Zero(2),
                 Eigen::RowVectorXd::Ones(1)};
    sensors = {canal};
  }
  const auto nd = static_cast<int>(a_d.rows());
  const auto m = static_cast<int>(b_d.cols());
  const auto nv = static_cast<int>(w.noise_bandwidth_rad_s.size());
  int ne = 0;
  for (const auto& s : sensors) ne += static_cast<int>(s.model.a.rows());
  const int n = ne + nd + nv;
  if (static_cast<int>(w.sensation.size()) != static_cast<int>(sensors.size()) ||
      static_cast<int>(w.platform.size()) != nd || static_cast<int>(w.input.size()) != m)
    throw std::invalid_argument("optimal washout: channel weight sizes do not match the model");

  // Continuous augmented model x = (x_e, x_d, x_n) and sensation error e = C̄x + D̄u.
  MatrixXd a = MatrixXd::Zero(n, n), b = MatrixXd::Zero(n, m);
  MatrixXd c_e = MatrixXd::Zero(static_cast<Eigen::Index>(sensors.size()), n);
  MatrixXd d_e = MatrixXd::Zero(c_e.rows(), m);
  int offset = 0;
  for (std::size_t j = 0; j < sensors.size(); ++j) {
    const Sensor& s = sensors[j];
    const auto ns = static_cast<int>(s.model.a.rows());
    const int vehicle = ne + nd + s.vehicle_input;
    a.block(offset, offset, ns, ns) = s.model.a;
    a.block(offset, ne, ns, nd) += s.model.b * s.platform_row;
    b.block(offset, 0, ns, m) += s.model.b * s.input_row;
    a.block(offset, vehicle, ns, 1) -= s.model.b;
    const double dv = s.model.d(0, 0);
    const auto row = static_cast<Eigen::Index>(j);
    c_e.block(row, offset, 1, ns) = s.model.c;
    c_e.block(row, ne, 1, nd) += dv * s.platform_row;
    c_e(row, vehicle) -= dv;
    d_e.row(row) = dv * s.input_row;
    offset += ns;
  }
  a.block(ne, ne, nd, nd) = a_d;
  b.block(ne, 0, nd, m) = b_d;
  for (int i = 0; i < nv; ++i) a(ne + nd + i, ne + nd + i) = -w.noise_bandwidth_rad_s[static_cast<std::size_t>(i)];

  // Continuous cost weights on (x, u), the sensation part and the R_d part.
  const Eigen::VectorXd q_diag =
      Eigen::Map<const Eigen::VectorXd>(w.sensation.data(), static_cast<Eigen::Index>(w.sensation.size()));
  const MatrixXd q = q_diag.asDiagonal();
  MatrixXd w_sensation = MatrixXd::Zero(n + m, n + m), w_platform = MatrixXd::Zero(n + m, n + m);
  w_sensation.topLeftCorner(n, n) = c_e.transpose() * q * c_e;
  w_sensation.topRightCorner(n, m) = c_e.transpose() * q * d_e;
  w_sensation.bottomLeftCorner(m, n) = d_e.transpose() * q * c_e;
  w_sensation.bottomRightCorner(m, m) = d_e.transpose() * q * d_e;
  for (int i = 0; i < m; ++i) w_sensation(n + i, n + i) += w.input[static_cast<std::size_t>(i)];
  for (int i = 0; i < nd; ++i) w_platform(ne + i, ne + i) = w.platform[static_cast<std::size_t>(i)];

  // Exact sampling of dynamics and cost with u held (Van Loan 1978): with M = [[A, B], [0, 0]],
  // exp([[−Mᵀ, W], [0, M]]·T) = [[·, F12], [0, F22]], F22 = e^{MT}, W_d = F22ᵀ·F12.
  MatrixXd mc = MatrixXd::Zero(n + m, n + m);
  mc.topLeftCorner(n, n) = a;
  mc.topRightCorner(n, m) = b;
  auto sampled = [&](const MatrixXd& weight, MatrixXd& f22) {
    const int k = n + m;
    MatrixXd big = MatrixXd::Zero(2 * k, 2 * k);
    big.topLeftCorner(k, k) = -mc.transpose();
    big.topRightCorner(k, k) = weight;
    big.bottomRightCorner(k, k) = mc;
    const MatrixXd e = lti::matrix_exponential(big * dt);
    f22 = e.bottomRightCorner(k, k);
    const MatrixXd wd = f22.transpose() * e.topRightCorner(k, k);
    return MatrixXd(0.5 * (wd + wd.transpose()));
  };
  MatrixXd f22;
  const MatrixXd ws = sampled(w_sensation, f22);
  const MatrixXd wp = sampled(w_platform, f22);

  ChannelDesign d;
  d.error_states = ne;
  d.platform_states = nd;
  d.vehicle_inputs = nv;
  d.a = f22.topLeftCorner(n, n);
  d.b = f22.topRightCorner(n, m);
  d.q_sensation = ws.topLeftCorner(n, n);
  d.s_sensation = ws.topRightCorner(n, m);
  d.r_sensation = ws.bottomRightCorner(m, m);
  d.q_platform = wp.topLeftCorner(n, n);
  d.s_platform = wp.topRightCorner(n, m);
  d.r_platform = wp.bottomRightCorner(m, m);

  // The plant (x_e, x_d) with the vehicle signal as a second, exogenous input held over the step.
  const int np = ne + nd;
  lti::StateSpaceMatrices plant;
  plant.a = a.topLeftCorner(np, np);
  plant.b = MatrixXd(np, m + nv);
  plant.b << b.topRows(np), a.topRightCorner(np, nv);
  plant.c = MatrixXd::Identity(np, np);
  plant.d = MatrixXd::Zero(np, m + nv);
  const lti::StateSpaceMatrices discrete = lti::discretize_zoh(plant, dt);
  d.phi = discrete.a;
  d.gamma_input = discrete.b.leftCols(m);
  d.gamma_vehicle = discrete.b.rightCols(nv);
  return d;
}

riccati::RiccatiSolution solve_channel(const ChannelDesign& d, double alpha, double tolerance) {
  const double scale = 1.0 + alpha;
  return riccati::solve_discrete(d.a, d.b, d.q_sensation + scale * d.q_platform, d.r_sensation + scale * d.r_platform,
                                 d.s_sensation + scale * d.s_platform, tolerance);
}

}  // namespace lq

// Defaults: chosen with evaluation::evaluate on every built-in scenario (the tests repeat the
// check): the largest sensation weights for which the safety limiter never acts and every
// displacement, velocity and acceleration stays under ~90 % of its limit; see config/otolith.yaml.
const std::vector<ParameterSpec>& OptimalWashout::specs() {
  static const std::vector<ParameterSpec> kSpecs = [] {
    std::vector<ParameterSpec> specs = {
        vector_parameter("otolith_error_weight", {1.0, 1.0, 1.0}, 0.0, 1e6, "1/(m/s^2)^2",
                         "Q on the felt specific-force error (x, y, z)", {"x", "y", "z"}),
        vector_parameter("canal_error_weight", {10.0, 10.0, 10.0}, 0.0, 1e6, "1/(rad/s)^2",
                         "Q on the felt angular-velocity error (roll, pitch, yaw)", {"roll", "pitch", "yaw"}),
        vector_parameter("displacement_integral_weight", {1.0, 1.0, 1.0}, 0.0, 1e8, "1/(m s)^2",
                         "R_d on ∫x, ∫y, ∫z: removes any offset of the neutral position", {"x", "y", "z"}),
        vector_parameter("displacement_weight", {30.0, 20.0, 30.0}, 0.0, 1e8, "1/m^2", "R_d on x, y, z",
                         {"x", "y", "z"}),
        vector_parameter("velocity_weight", {10.0, 5.0, 10.0}, 0.0, 1e8, "1/(m/s)^2", "R_d on ẋ, ẏ, ż",
                         {"x", "y", "z"}),
        vector_parameter("acceleration_weight", {0.02, 0.02, 0.02}, 1e-9, 1e8, "1/(m/s^2)^2",
                         "R on the platform acceleration ẍ, ÿ, z̈", {"x", "y", "z"}),
        reordered(vector_parameter("tilt_weight", {0.1, 0.1}, 0.0, 1e8, "1/rad^2",
                                   "R_d on the tilt angle (roll, pitch): small, so tilt coordination is cheap",
                                   {"roll", "pitch"}),
                  washout::kOldOrder),
        reordered(vector_parameter("tilt_rate_weight", {1.0, 1.0}, 1e-9, 1e8, "1/(rad/s)^2",
                                   "R on the tilt rate (roll, pitch)", {"roll", "pitch"}),
                  washout::kOldOrder),
        vector_parameter("yaw_weight", {1.0, 10.0}, 0.0, 1e8, "1/(rad s)^2, 1/rad^2", "R_d on ∫ψ and ψ",
                         {"yaw_integral", "yaw"}),
        number_parameter("yaw_rate_weight", 1.0, 1e-9, 1e8, "1/(rad/s)^2", "R on the yaw rate ψ̇"),
        vector_parameter("input_bandwidth_rad_s", {1.0, 1.0, 2.0}, 0.01, 100.0, "rad/s",
                         "γ of the noise model of the vehicle's specific force (x, y, z)", {"x", "y", "z"}),
        vector_parameter("angular_input_bandwidth_rad_s", {2.0, 2.0, 1.0}, 0.01, 100.0, "rad/s",
                         "γ of the noise model of the vehicle's body rates (roll, pitch, yaw)",
                         {"roll", "pitch", "yaw"}),
        number_parameter("yaw_acceleration_limit_deg_s2", 100.0, 0.1, 400.0, "deg/s^2",
                         "limit on the change of the commanded yaw rate"),
        number_parameter("riccati_residual_tolerance", 1e-9, 1e-16, 1e-3, "-",
                         "configure fails when a Riccati solution's relative residual is larger"),
    };
    const auto& scaling = washout::input_scaling_specs();  // declared once for the body-rate washouts
    specs.insert(specs.begin(), scaling.begin(), scaling.end());
    const auto& tilt = washout::tilt_block_specs();  // declared once for the washouts
    specs.insert(specs.end(), tilt.begin(), tilt.end());
    return specs;
  }();
  return kSpecs;
}

OptimalWashout::OptimalWashout() = default;

const std::vector<ParameterSpec>& OptimalWashout::parameter_specs() const {
  return specs();
}

void OptimalWashout::configure(const CueingContext& context, const ParameterValues& p) {
  configured_ = false;
  configure_channels(context, p, 0.0);
  configured_ = true;
  activate(PlatformState{}, CueInput{});
}

void OptimalWashout::configure_channels(const CueingContext& context, const ParameterValues& p, double alpha) {
  context_ = context;
  dt_ = context.sample_time_s;
  scaling_ = washout::InputScaling::from(p);
  const Eigen::Vector3d q_f = vec3(p.vector("otolith_error_weight"));
  const Eigen::Vector3d q_w = vec3(p.vector("canal_error_weight"));
  const Eigen::Vector3d r_int = vec3(p.vector("displacement_integral_weight"));
  const Eigen::Vector3d r_pos = vec3(p.vector("displacement_weight"));
  const Eigen::Vector3d r_vel = vec3(p.vector("velocity_weight"));
  const Eigen::Vector3d r_acc = vec3(p.vector("acceleration_weight"));
  const auto r_tilt = washout::tilt_channels(p, "tilt_weight");            // (pitch, roll): by channel
  const auto r_tilt_rate = washout::tilt_channels(p, "tilt_rate_weight");  // (pitch, roll): by channel
  const auto& r_yaw = p.vector("yaw_weight");
  const Eigen::Vector3d g_f = vec3(p.vector("input_bandwidth_rad_s"));
  const Eigen::Vector3d g_w = vec3(p.vector("angular_input_bandwidth_rad_s"));
  const double tolerance = p.number("riccati_residual_tolerance");

  std::array<lq::ChannelWeights, 4> weights;
  // surge/pitch: otolith x with the pitch canal; sway/roll: otolith y with the roll canal.
  weights[0] = {
      {q_f(0), q_w(1)}, {r_int(0), r_pos(0), r_vel(0), r_tilt[0]}, {r_acc(0), r_tilt_rate[0]}, {g_f(0), g_w(1)}};
  weights[1] = {
      {q_f(1), q_w(0)}, {r_int(1), r_pos(1), r_vel(1), r_tilt[1]}, {r_acc(1), r_tilt_rate[1]}, {g_f(1), g_w(0)}};
  weights[2] = {{q_f(2)}, {r_int(2), r_pos(2), r_vel(2)}, {r_acc(2)}, {g_f(2)}};
  weights[3] = {{q_w(2)}, {r_yaw[0], r_yaw[1]}, {p.number("yaw_rate_weight")}, {g_w(2)}};
  const lq::ChannelKind kinds[4] = {lq::ChannelKind::kSurgePitch, lq::ChannelKind::kSwayRoll, lq::ChannelKind::kHeave,
                                    lq::ChannelKind::kYaw};
  static const char* const kChannel[4] = {"surge/pitch", "sway/roll", "heave", "yaw"};
  for (std::size_t c = 0; c < 4; ++c) {
    designs_[c] = lq::design_channel(kinds[c], weights[c], context.vestibular, dt_);
    riccati::RiccatiSolution sol;
    try {
      sol = lq::solve_channel(designs_[c], alpha, tolerance);
    } catch (const riccati::RiccatiError& e) {
      throw std::invalid_argument(std::string(name()) + " washout, " + kChannel[c] + " channel: " + e.what());
    }
    eigenvalues_[c] = sol.closed_loop_eigenvalues;
    residuals_[c] = sol.relative_residual;
    if (c < 2)
      coupled_[c].assign(designs_[c], sol.k);
    else if (c == 2)
      heave_.assign(designs_[c], sol.k);
    else
      yaw_.assign(designs_[c], sol.k);
    check_loop_as_run(designs_[c], sol.k, c, kChannel[c], dt_, alpha);
  }

  const washout::TiltBlock block = washout::tilt_block(p, context.limits);
  tilt_ = {block.pitch, block.roll};  // the channels' order: 0 pitch, 1 roll
  guard_ = vestibular::BodyRateTiltGuard(context.vestibular, dt_, block.felt_rate_fraction);
  yaw_acceleration_limit_ =
      std::min(p.number("yaw_acceleration_limit_deg_s2") * kDeg, context.limits[Dof::kYaw].acceleration);
}

double OptimalWashout::limit_tilt_rate(std::size_t c, double rate, double angle, double previous_rate,
                                       const vestibular::CanalTiltGuard::Interval& felt) const {
  const washout::TiltAxisLimits& t = tilt_[c];
  // Below the canal threshold, and slow enough near the angle limit to stop there; within the canal
  // guard's band (`felt`: the tilt is the whole roll/pitch motion here, the yaw felt in roll and
  // pitch when tilted takes its share): not felt, also when it reverses.
  const double up = std::sqrt(2.0 * t.acceleration * std::max(0.0, t.angle_max - angle));
  const double down = -std::sqrt(2.0 * t.acceleration * std::max(0.0, angle - t.angle_min));
  double r = std::clamp(rate, std::max({-t.rate, down, felt.lo}), std::min({t.rate, up, felt.hi}));
  r = std::clamp(r, previous_rate - t.acceleration * dt_, previous_rate + t.acceleration * dt_);
  return r;
}

void OptimalWashout::activate(const PlatformState& current, const CueInput& input) {
  (void)input;  // the vehicle signal enters through the feed-forward gain at the first update
  const Eigen::Index translation[2] = {0, 1}, rotation[2] = {4, 3};
  for (std::size_t c = 0; c < 2; ++c) {
    Coupled& ch = coupled_[c];
    ch.z.setZero();  // no sensation error, no accumulated offset
    ch.z(6) = current.pose(translation[c]);
    ch.z(7) = current.velocity(translation[c]);
    ch.z(8) = current.pose(rotation[c]);
    tilt_angle_[c] = current.pose(rotation[c]);
    tilt_rate_[c] = std::clamp(current.velocity(rotation[c]), -tilt_[c].rate, tilt_[c].rate);
  }
  guard_.reset();
  heave_.z.setZero();
  heave_.z(3) = current.pose(2);
  heave_.z(4) = current.velocity(2);
  yaw_.z.setZero();
  yaw_.z(4) = current.pose(5);
  yaw_angle_ = current.pose(5);
  yaw_rate_ = current.velocity(5);
}

StepResult OptimalWashout::update(const CueInput& input, double dt, PlatformState& command) {
  if (!configured_ || std::abs(dt - dt_) > 1e-9 * dt_) return StepResult::kError;
  Eigen::Vector3d force, rate;
  scaling_.apply(input.specific_force, input.angular_velocity, force, rate);
  if (!force.allFinite() || !rate.allFinite()) return StepResult::kError;
  update_gains();

  {  // yaw first: the tilts' canal guard gives this step's yaw rate its share of roll and pitch
    const Eigen::Matrix<double, 1, 1> vehicle(rate(2));
    Eigen::Matrix<double, 1, 1> u = yaw_.control(vehicle);
    // Not felt the wrong way nor beyond the car's, in roll and pitch too when tilted (the canal
    // guard's bands that follow the car), the tilts' present rates taking their share.
    guard_.observe_car(input.angular_velocity, input.angular_acceleration);
    const vestibular::CanalTiltGuard::Interval band =
        guard_.euler_rate_interval(2, Vec3(tilt_angle_[1], tilt_angle_[0], yaw_angle_),
                                   Vec3(tilt_rate_[1], tilt_rate_[0], 0.0), guard_.car_bands());
    u(0) = std::clamp(u(0), band.lo, band.hi);
    const double change = yaw_acceleration_limit_ * dt;
    u(0) = std::clamp(u(0), yaw_rate_ - change, yaw_rate_ + change);
    yaw_.advance(u, vehicle);
    const double angle = yaw_angle_ + 0.5 * (yaw_rate_ + u(0)) * dt;
    yaw_.z(4) = angle;
    command.pose(5) = angle;
    command.velocity(5) = u(0);
    command.acceleration(5) = (u(0) - yaw_rate_) / dt;
    yaw_angle_ = angle;
    yaw_rate_ = u(0);
  }
  // The tilts' bands in body rates, at the attitude of the start of the step with this step's yaw
  // rate taking its share first (yaw during a pitch tilt is felt in roll).
  const vestibular::BodyRateTiltGuard::Bands bands =
      guard_.tilt_rate_intervals(Vec3(tilt_angle_[1], tilt_angle_[0], yaw_angle_), Vec3(0.0, 0.0, yaw_rate_));
  const Eigen::Index translation[2] = {0, 1}, rotation[2] = {4, 3};
  for (std::size_t c = 0; c < 2; ++c) {
    Coupled& ch = coupled_[c];
    const Eigen::Vector2d vehicle = c == 0 ? Eigen::Vector2d(force(0), rate(1)) : Eigen::Vector2d(force(1), rate(0));
    Eigen::Vector2d u = ch.control(vehicle);
    u(0) = not_the_wrong_way(u(0), vehicle(0), ch.z(6), ch.z(7));
    u(1) = limit_tilt_rate(c, u(1), tilt_angle_[c], tilt_rate_[c], c == 0 ? bands.pitch : bands.roll);
    ch.advance(u, vehicle);
    const double angle = tilt_angle_[c] + 0.5 * (tilt_rate_[c] + u(1)) * dt;
    ch.z(8) = angle;  // the model follows the trapezoid the platform actually flies
    command.pose(translation[c]) = ch.z(6);
    command.velocity(translation[c]) = ch.z(7);
    command.acceleration(translation[c]) = u(0);
    command.pose(rotation[c]) = angle;
    command.velocity(rotation[c]) = u(1);
    command.acceleration(rotation[c]) = (u(1) - tilt_rate_[c]) / dt;
    tilt_angle_[c] = angle;
    tilt_rate_[c] = u(1);
  }
  guard_.advance(command.pose.segment<3>(3), command.velocity.segment<3>(3));
  {
    const Eigen::Matrix<double, 1, 1> vehicle(force(2));
    Eigen::Matrix<double, 1, 1> u = heave_.control(vehicle);
    u(0) = not_the_wrong_way(u(0), vehicle(0), heave_.z(3), heave_.z(4));
    heave_.advance(u, vehicle);
    command.pose(2) = heave_.z(3);
    command.velocity(2) = heave_.z(4);
    command.acceleration(2) = u(0);
  }
  return command.all_finite() ? StepResult::kOk : StepResult::kError;
}

}  // namespace otolith::cueing

#include "controllers/mpc/mpc_cueing.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>

namespace otolith::mpc {
namespace {
constexpr double kDeg = 3.14159265358979323846 / 180.0;
using Input = Eigen::Matrix<double, kInputs, 1>;

// [T Tables 4.5, 4.6]: tuned on the real platform with a driver.
const std::vector<double> kPlatformQ = {20000, 20000, 300, 6, 3, 10, 60, 60, 25, 20, 20, 20, 20, 30, 15};
const std::vector<double> kPlatformS = {1, 1, 1, 1, 1, 1, 20, 20};
const std::vector<double> kPlatformR = {1, 1, 1, 0.1, 0.1, 0.1, 20, 20};
// [T Tables 4.3, 4.4]: the simulation tuning.
const std::vector<double> kSimulationQ = {10000, 10000, 60, 9, 10, 80, 20, 20, 5, 10, 15, 10, 15, 5, 9};
const std::vector<double> kSimulationS = {1, 1, 1, 1, 1, 1, 20, 20};
const std::vector<double> kSimulationR = {1, 1, 1, 0.01, 0.01, 0.01, 8, 8};

const int kAnglePartInput[5] = {u::kRollRate, u::kPitchRate, u::kYawRate, u::kRollTiltRate, u::kPitchTiltRate};
const int kAnglePartState[5] = {x::kRollRotation, x::kPitchRotation, x::kYaw, x::kRollTilt, x::kPitchTilt};

std::string number(double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.3g", v);
  return buffer;
}
}  // namespace

// The receding-horizon law without active constraints is linear: ΔU = −H⁻¹(F_ξ ξ + F_u u(k−1) − F_r r),
// the first move Δu = −K ξ (ξ = (x, u(k−1))). A finite horizon without terminal cost does not
// guarantee a stable closed loop, so it is checked at Ts: ξ⁺ = (A_ξ − B_ξ K) ξ, with the angle
// rows as the loop integrates them (rates ramped over Ts: θ⁺ = θ + Ts·u(k−1) + ½Ts·Δu, the model
// has θ + Ts·(u(k−1) + Δu)). Modes on the unit circle are allowed (the split of an angle into its
// rotation and tilt parts is not weighted and does not move the platform), and so are modes that
// grow more slowly than a doubling in 10 s (the workspace constraints and the limiter bound them);
// faster growth, or a Nyquist ringing (pole left of the imaginary axis with |z| > ½), is rejected.
void MpcCueing::check_closed_loop(const Eigen::MatrixXd& a_xi, const Eigen::MatrixXd& b_xi,
                                  const Eigen::MatrixXd& f_xi, const Eigen::MatrixXd& f_u) const {
  Eigen::MatrixXd f = f_xi;
  f.rightCols(kInputs) += f_u;
  const Eigen::MatrixXd k = Eigen::MatrixXd(h_.ldlt().solve(f)).topRows(kInputs);  // Δu = −K ξ
  Eigen::MatrixXd m = a_xi - b_xi * k;
  for (int j = 0; j < 5; ++j) m.row(kAnglePartState[j]) += 0.5 * ts_ * k.row(kAnglePartInput[j]);
  const lti::DiscreteStability s = lti::discrete_stability(m);
  // Well-behaved horizons leave a few modes within ~1e-4 of the unit circle (the unweighted angle
  // split, slow drifts the workspace constraints hold): only growth that doubles within 10 s counts.
  const double growth_limit = std::exp(std::log(2.0) * ts_ / 10.0);
  if (s.spectral_radius > growth_limit || s.nyquist_ringing > 0.5) {
    char radius[32];
    std::snprintf(radius, sizeof radius, "%.6f", s.spectral_radius > growth_limit ? s.spectral_radius : s.nyquist_ringing);
    throw ParameterError("prediction_horizon",
                         "the unconstrained closed loop at Ts = " + number(ts_) + " s " +
                             (s.spectral_radius > growth_limit ? "is unstable (doubles within 10 s"
                                                               : "rings at the Nyquist frequency (") +
                             ", pole |z| = " + radius + "); lengthen the horizons or raise r_weights");
  }
}

const std::vector<ParameterSpec>& MpcCueing::specs() {
  static const std::vector<ParameterSpec> kSpecs = {
      choice_parameter("profile", {"thesis", "platform-rate", "custom"},
                       "thesis: Ts 0.05 s, Hp 18, Hu = Hc = 6 [T §4.6]; platform-rate: Ts 0.01 s, a 2 s "
                       "horizon (Hp 200, 8 blocked moves), workspace constraints at all 200 steps; custom: "
                       "sample_time_s, prediction_horizon, move_blocks, constraint_horizon below"),
      number_parameter("sample_time_s", 0.05, 0.001, 0.5, "s", "MPC sample time (custom profile; a multiple of the loop period)"),
      integer_parameter("prediction_horizon", 18, 1, 1000, "prediction horizon Hp in MPC steps (custom profile)"),
      vector_parameter("move_blocks", {1, 1, 1, 1, 1, 1}, 1, 1000, "steps",
                       "custom profile: one entry per input move (Hu = count), the number of steps each "
                       "move is held; the last move holds to the end of the horizon", 0),
      integer_parameter("constraint_horizon", 6, 1, 1000, "steps over which the workspace is enforced, Hc ≤ Hp (custom profile)"),
      choice_parameter("weights_preset", {"platform", "simulation", "custom"},
                       "platform: [T Tables 4.5, 4.6] (tuned on the real platform); simulation: [T Tables "
                       "4.3, 4.4]; custom: q_weights, s_weights, r_weights below"),
      vector_parameter("q_weights", kPlatformQ, 0.0, 1e9, "-",
                       "custom weights on ω̂x ω̂y ω̂z f̂x f̂y f̂z φ θ ψ px vx py vy pz vz", 15),
      vector_parameter("s_weights", kPlatformS, 0.0, 1e9, "-",
                       "custom weights on the inputs φ̇r θ̇r ψ̇ ax ay az φ̇a θ̇a", 8),
      vector_parameter("r_weights", kPlatformR, 1e-9, 1e9, "-", "custom weights on the input moves (> 0)", 8),
      integer_parameter("reference_method", 1, 1, 3,
                        "1: vehicle signals held over the horizon; 2: simplified vehicle model with its "
                        "inputs held; 3: with the inputs' derivative held [T §3.2.3]"),
      vector_parameter("tilt_rate_limit_deg_s", {2.4, 2.9}, 0.0, 30.0, "deg/s",
                       "tilt-coordination rates (roll, pitch): 80 % of the canal thresholds [T Table 3.1]", 2),
      vector_parameter("rotation_rate_limit_deg_s", {27.0, 27.0, 36.0}, 0.0, 1000.0, "deg/s",
                       "rotation rates (roll, pitch, yaw): 90 % of the platform's [T Table 2.1]", 3),
      vector_parameter("acceleration_limit_m_s2", {5.3, 5.3, 5.3}, 0.0, 100.0, "m/s^2",
                       "translational accelerations (x, y, z): 90 % of 0.6 g [T Table 2.2]", 3),
      number_parameter("rotation_acceleration_limit_deg_s2", 200.0, 0.1, 1e5, "deg/s^2",
                       "bound on the change of a rotation rate per second (input moves)"),
      number_parameter("tilt_acceleration_limit_deg_s2", 10.0, 0.01, 1e4, "deg/s^2",
                       "bound on the change of a tilt rate per second (input moves)"),
      number_parameter("jerk_limit_m_s3", 40.0, 0.01, 1e5, "m/s^3", "bound on the change of an acceleration per second"),
      number_parameter("workspace_margin", 0.95, 0.1, 1.0, "-",
                       "fraction of each displacement and velocity limit used as the MPC's bound"),
      integer_parameter("max_iterations", 200, 1, 100000, "QP iteration cap per solve"),
      number_parameter("time_budget_us", 0.0, 0.0, 1e6, "us",
                       "QP time budget per solve (0: none; a budget makes offline results machine-dependent)"),
      integer_parameter("max_consecutive_failures", 10, 1, 100000,
                        "unsolved QPs in a row (each covered by the last plan or braking) before the MPC reports an error"),
  };
  return kSpecs;
}

MpcCueing::MpcCueing() = default;

void MpcCueing::configure(const cueing::CueingContext& context, const ParameterValues& p) {
  configured_ = false;
  dt_ = context.sample_time_s;
  // Horizons.
  const std::string& profile = p.choice("profile");
  std::vector<int> blocks;
  if (profile == "thesis") {
    ts_ = 0.05;
    hp_ = 18;
    blocks = {1, 1, 1, 1, 1, 1};
    hc_ = 6;
  } else if (profile == "platform-rate") {
    ts_ = 0.01;
    hp_ = 200;
    blocks = {2, 4, 8, 16, 24, 32, 48, 66};
    hc_ = 200;
  } else {
    ts_ = p.number("sample_time_s");
    hp_ = p.integer("prediction_horizon");
    for (double b : p.vector("move_blocks")) blocks.push_back(static_cast<int>(b));
    hc_ = p.integer("constraint_horizon");
  }
  const double ratio = ts_ / dt_;
  steps_per_mpc_ = static_cast<int>(std::lround(ratio));
  if (steps_per_mpc_ < 1 || std::abs(ratio - steps_per_mpc_) > 1e-6)
    throw ParameterError(profile == "custom" ? "sample_time_s" : "profile",
                         (profile == "custom" ? std::string("") : "the " + profile + " profile's ") + "MPC sample time " +
                             number(ts_) + " s must be a whole multiple of the loop period " + number(dt_) +
                             " s (loop.rate_hz " + number(1.0 / dt_) + ")" +
                             (profile == "custom" ? "" : "; use profile custom with a sample_time_s that is"));
  if (hc_ > hp_) throw ParameterError("constraint_horizon", "must not exceed the prediction horizon");
  hu_ = static_cast<int>(blocks.size());
  move_start_.assign(blocks.size(), 0);
  int start = 0;
  for (std::size_t j = 0; j < blocks.size(); ++j) {
    if (blocks[j] < 1) throw ParameterError("move_blocks", "every block must be at least one step");
    move_start_[j] = start;
    start += blocks[j];
  }
  if (move_start_.back() >= hp_)
    throw ParameterError("move_blocks", "every move must start within the prediction horizon (Hu ≤ Hp)");
  reference_method_ = p.integer("reference_method");
  max_consecutive_failures_ = p.integer("max_consecutive_failures");

  // Weights.
  const std::string& preset = p.choice("weights_preset");
  const std::vector<double>& qw = preset == "platform" ? kPlatformQ : preset == "simulation" ? kSimulationQ : p.vector("q_weights");
  const std::vector<double>& sw = preset == "platform" ? kPlatformS : preset == "simulation" ? kSimulationS : p.vector("s_weights");
  const std::vector<double>& rw = preset == "platform" ? kPlatformR : preset == "simulation" ? kSimulationR : p.vector("r_weights");
  for (int i = 0; i < kOutputs; ++i) q_(i) = qw[static_cast<std::size_t>(i)];

  // Bounds.
  const auto& tilt = p.vector("tilt_rate_limit_deg_s");
  const auto& rot = p.vector("rotation_rate_limit_deg_s");
  const auto& acc = p.vector("acceleration_limit_m_s2");
  u_max_ << rot[0] * kDeg, rot[1] * kDeg, rot[2] * kDeg, acc[0], acc[1], acc[2], tilt[0] * kDeg, tilt[1] * kDeg;
  u_min_ = -u_max_;
  const double rot_step = p.number("rotation_acceleration_limit_deg_s2") * kDeg * ts_;
  const double tilt_step = p.number("tilt_acceleration_limit_deg_s2") * kDeg * ts_;
  const double acc_step = p.number("jerk_limit_m_s3") * ts_;
  du_max_ << rot_step, rot_step, rot_step, acc_step, acc_step, acc_step, tilt_step, tilt_step;
  const double margin = p.number("workspace_margin");
  const auto& l = context.limits;
  auto dof = [&](Dof d) { return l[d]; };
  y_min_ << margin * dof(Dof::kRoll).position_min, margin * dof(Dof::kPitch).position_min,
      margin * dof(Dof::kYaw).position_min, margin * dof(Dof::kSurge).position_min, -margin * dof(Dof::kSurge).velocity,
      margin * dof(Dof::kSway).position_min, -margin * dof(Dof::kSway).velocity, margin * dof(Dof::kHeave).position_min,
      -margin * dof(Dof::kHeave).velocity;
  y_max_ << margin * dof(Dof::kRoll).position_max, margin * dof(Dof::kPitch).position_max,
      margin * dof(Dof::kYaw).position_max, margin * dof(Dof::kSurge).position_max, margin * dof(Dof::kSurge).velocity,
      margin * dof(Dof::kSway).position_max, margin * dof(Dof::kSway).velocity, margin * dof(Dof::kHeave).position_max,
      margin * dof(Dof::kHeave).velocity;
  // The platform's own rate and acceleration limits must contain the MPC's inputs.
  for (int i = 0; i < 3; ++i) {
    const auto& lr = l.dof[static_cast<std::size_t>(3 + i)];
    const double rate = u_max_(i) + (i < 2 ? u_max_(6 + i) : 0.0);
    if (rate > lr.velocity) throw ParameterError("rotation_rate_limit_deg_s", "rotation plus tilt rate exceeds the platform's rate limit");
    if (u_max_(3 + i) > l.dof[static_cast<std::size_t>(i)].acceleration)
      throw ParameterError("acceleration_limit_m_s2", "exceeds the platform's acceleration limit");
  }

  // Recursive feasibility needs the constraint horizon to cover stopping: every input back to zero
  // within its move bounds, then the fastest translation braked to rest at the acceleration bound.
  int stop_steps = 0;
  for (int i = 0; i < kInputs; ++i)
    stop_steps = std::max(stop_steps, static_cast<int>(std::ceil(u_max_(i) / du_max_(i) - 1e-9)));
  for (int axis = 0; axis < 3; ++axis)
    stop_steps = std::max(stop_steps, static_cast<int>(std::ceil(y_max_(4 + 2 * axis) / (u_max_(3 + axis) * ts_) - 1e-9)));
  if (hc_ < stop_steps)
    throw ParameterError("constraint_horizon", "must cover the " + std::to_string(stop_steps) +
                                                   " steps needed to stop every input (recursive feasibility)");

  // Plant at Ts; vestibular system at Ts and at the loop period.
  const lti::StateSpaceMatrices plant = cueing_plant(context.vestibular);
  const lti::StateSpaceMatrices plant_d = lti::discretize_zoh(plant, ts_);
  ad_ = plant_d.a;
  bd_ = plant_d.b;
  const lti::StateSpaceMatrices vest = vestibular_plant(context.vestibular);
  vest_a_c_ = vest.a;
  vest_b_c_ = vest.b;
  vest_c_ = vest.c;
  const auto vest_ts = lti::discretize_zoh(vest, ts_);
  const auto vest_dt = lti::discretize_zoh(vest, dt_);
  vest_a_ts_ = vest_ts.a;
  vest_b_ts_ = vest_ts.b;
  vest_a_dt_ = vest_dt.a;
  vest_b_dt_ = vest_dt.b;

  // Augmented model ξ = (x, u(k−1)): ξ⁺ = Aξ ξ + Bξ Δu, y = Cξ ξ [T eq. 3.68–3.70].
  constexpr int kXi = kStates + kInputs;
  Eigen::MatrixXd a_xi = Eigen::MatrixXd::Zero(kXi, kXi), b_xi = Eigen::MatrixXd::Zero(kXi, kInputs),
                  c_xi = Eigen::MatrixXd::Zero(kOutputs, kXi);
  a_xi.topLeftCorner(kStates, kStates) = ad_;
  a_xi.topRightCorner(kStates, kInputs) = bd_;
  a_xi.bottomRightCorner(kInputs, kInputs).setIdentity();
  b_xi.topRows(kStates) = bd_;
  b_xi.bottomRows(kInputs).setIdentity();
  c_xi.leftCols(kStates) = plant.c;

  // P_t = Cξ Aξ^t, t = 0..Hp.
  std::vector<Eigen::MatrixXd> power(static_cast<std::size_t>(hp_ + 1));
  power[0] = c_xi;
  for (int t = 1; t <= hp_; ++t) power[static_cast<std::size_t>(t)] = power[static_cast<std::size_t>(t - 1)] * a_xi;
  std::vector<Eigen::MatrixXd> pb(static_cast<std::size_t>(hp_));
  for (int t = 0; t < hp_; ++t) pb[static_cast<std::size_t>(t)] = power[static_cast<std::size_t>(t)] * b_xi;

  const int nu = kInputs * hu_;
  n_ = nu;
  Eigen::MatrixXd theta = Eigen::MatrixXd::Zero(kOutputs * hp_, nu), psi(kOutputs * hp_, kXi);
  for (int i = 1; i <= hp_; ++i) {
    psi.middleRows(kOutputs * (i - 1), kOutputs) = power[static_cast<std::size_t>(i)];
    for (int j = 0; j < hu_; ++j) {
      const int s = move_start_[static_cast<std::size_t>(j)];
      if (s <= i - 1)
        theta.block(kOutputs * (i - 1), kInputs * j, kOutputs, kInputs) = pb[static_cast<std::size_t>(i - 1 - s)];
    }
  }
  Eigen::MatrixXd lambda = Eigen::MatrixXd::Zero(nu, nu), ones = Eigen::MatrixXd::Zero(nu, kInputs);
  for (int j = 0; j < hu_; ++j) {
    ones.block(kInputs * j, 0, kInputs, kInputs).setIdentity();
    for (int l2 = 0; l2 <= j; ++l2) lambda.block(kInputs * j, kInputs * l2, kInputs, kInputs).setIdentity();
  }
  Eigen::VectorXd qbar(kOutputs * hp_), sbar(nu), rbar(nu);
  for (int i = 0; i < hp_; ++i) qbar.segment(kOutputs * i, kOutputs) = q_;
  for (int j = 0; j < hu_; ++j)
    for (int k = 0; k < kInputs; ++k) {
      sbar(kInputs * j + k) = sw[static_cast<std::size_t>(k)];
      rbar(kInputs * j + k) = rw[static_cast<std::size_t>(k)];
    }
  const Eigen::MatrixXd theta_q = theta.transpose() * qbar.asDiagonal();
  h_ = theta_q * theta + lambda.transpose() * sbar.asDiagonal() * lambda;
  h_.diagonal() += rbar;
  h_ = 0.5 * (h_ + h_.transpose()).eval();
  f_xi_ = theta_q * psi;
  f_ref_.resize(nu, 6 * hp_);
  for (int i = 0; i < hp_; ++i) f_ref_.middleCols(6 * i, 6) = theta_q.middleCols(kOutputs * i, 6);
  f_u_ = lambda.transpose() * sbar.asDiagonal() * ones;

  // Constraints: constrained outputs over Hc, then the inputs at each move.
  const int m = kConstrainedOutputs * hc_ + nu;
  a_ = Eigen::MatrixXd::Zero(m, nu);
  psi_c_.resize(kConstrainedOutputs * hc_, kXi);
  for (int i = 1; i <= hc_; ++i) {
    a_.middleRows(kConstrainedOutputs * (i - 1), kConstrainedOutputs) =
        theta.block(kOutputs * (i - 1) + kFirstConstrainedOutput, 0, kConstrainedOutputs, nu);
    psi_c_.middleRows(kConstrainedOutputs * (i - 1), kConstrainedOutputs) =
        psi.block(kOutputs * (i - 1) + kFirstConstrainedOutput, 0, kConstrainedOutputs, kXi);
  }
  a_.bottomRows(nu) = lambda;

  check_closed_loop(a_xi, b_xi, f_xi_, f_u_);

  qp::SolverSettings settings;
  settings.max_iterations = p.integer("max_iterations");
  settings.time_limit_s = p.number("time_budget_us") * 1e-6;
  const qp::SetupStatus setup = solver_.setup(h_, a_, settings);
  if (setup != qp::SetupStatus::kOk)
    throw std::invalid_argument(std::string("mpc: QP setup failed: ") + qp::to_string(setup));

  xi_ = Eigen::VectorXd::Zero(kXi);
  ref_ = Eigen::VectorXd::Zero(6 * hp_);
  f_ = Eigen::VectorXd::Zero(nu);
  lb_ = Eigen::VectorXd::Zero(nu);
  ub_ = Eigen::VectorXd::Zero(nu);
  lba_ = Eigen::VectorXd::Zero(m);
  uba_ = Eigen::VectorXd::Zero(m);
  psi_xi_ = Eigen::VectorXd::Zero(kConstrainedOutputs * hc_);
  plan_ = Eigen::VectorXd::Zero(nu);
  for (int j = 0; j < hu_; ++j) {
    lb_.segment(kInputs * j, kInputs) = -du_max_;
    ub_.segment(kInputs * j, kInputs) = du_max_;
  }
  solver_.update_bounds(lb_, ub_);
  configured_ = true;
  activate(PlatformState{}, cueing::CueInput{});
}

void MpcCueing::activate(const PlatformState& current, const cueing::CueInput& input) {
  if (!configured_) return;
  state_ = current;
  // The present roll and pitch are taken over by the tilt parts (unfelt), yaw by ψ.
  angle_parts_ = {0.0, 0.0, current.pose(5), current.pose(3), current.pose(4)};
  angle_rates_ = {0.0, 0.0, current.velocity(5), std::clamp(current.velocity(3), u_min_(6), u_max_(6)),
                  std::clamp(current.velocity(4), u_min_(7), u_max_(7))};
  u_applied_.setZero();
  u_applied_(u::kYawRate) = std::clamp(current.velocity(5), u_min_(2), u_max_(2));
  u_applied_(u::kRollTiltRate) = angle_rates_[3];
  u_applied_(u::kPitchTiltRate) = angle_rates_[4];
  for (int i = 0; i < 3; ++i) u_applied_(u::kAx + i) = std::clamp(current.acceleration(i), u_min_(3 + i), u_max_(3 + i));
  for (int k = 0; k < 5; ++k) rate_start_(kAnglePartInput[k]) = angle_rates_[static_cast<std::size_t>(k)];

  // Vestibular states at rest for the present sustained inputs (no start-up transient).
  plant_.setZero();
  const Eigen::Vector3d f_platform(current.acceleration(0) + kGravity * current.pose(4),
                                   current.acceleration(1) - kGravity * current.pose(3), current.acceleration(2));
  Eigen::Matrix<double, 6, 1> w_platform;
  w_platform << f_platform, 0.0, 0.0, 0.0;
  const Eigen::Matrix<double, 15, 1> vest_platform = -vest_a_c_.fullPivLu().solve(vest_b_c_ * w_platform);
  for (int axis = 0; axis < 3; ++axis) plant_.segment<2>(x::kOtoliths + 2 * axis) = vest_platform.segment<2>(2 * axis);
  vehicle_input_ << input.specific_force + Eigen::Vector3d(0.0, 0.0, kGravity), Eigen::Vector3d::Zero();
  vehicle_felt_state_ = -vest_a_c_.fullPivLu().solve(vest_b_c_ * vehicle_input_);
  vehicle_input_.tail<3>() = input.angular_velocity;

  tick_ = 0;
  plan_next_ = -1;
  consecutive_failures_ = 0;
  fatal_ = false;
  have_last_inputs_ = false;
  solver_.reset_warm_start();
}

void MpcCueing::set_reference(int step, const Eigen::Matrix<double, 15, 1>& vestibular_state) {
  // The vestibular model's outputs are (f̂, ω̂); the MPC's felt outputs are (ω̂, f̂).
  const Eigen::Matrix<double, 6, 1> felt = vest_c_ * vestibular_state;
  ref_.segment<3>(6 * step) = felt.tail<3>();
  ref_.segment<3>(6 * step + 3) = felt.head<3>();
}

void MpcCueing::build_reference(const cueing::CueInput& input) {
  Eigen::Matrix<double, 15, 1> x = vehicle_felt_state_;
  Eigen::Matrix<double, 6, 1> w = vehicle_input_;
  if (reference_method_ == 1) {
    // Method 1: the vehicle's specific force and rates held over the horizon.
    for (int i = 0; i < hp_; ++i) {
      x = vest_a_ts_ * x + vest_b_ts_ * w;
      set_reference(i, x);
    }
    return;
  }
  // Methods 2 and 3: the simplified vehicle model predicts a_x, a_y and the yaw rate; its error at
  // the present sample is carried as a constant bias (it also covers the head offset).
  vehicle::BicycleState s{std::max(0.0, input.velocity.x()), input.velocity.y(), input.angular_velocity.z()};
  vehicle::BicycleInputs in{input.steering_angle, input.longitudinal_force_front, input.longitudinal_force_rear};
  vehicle::BicycleInputs rate{0.0, 0.0, 0.0};
  if (reference_method_ == 3 && have_last_inputs_) {
    rate.steering_rad = (in.steering_rad - last_bicycle_inputs_.steering_rad) / ts_;
    rate.force_front_n = (in.force_front_n - last_bicycle_inputs_.force_front_n) / ts_;
    rate.force_rear_n = (in.force_rear_n - last_bicycle_inputs_.force_rear_n) / ts_;
  }
  last_bicycle_inputs_ = in;
  have_last_inputs_ = true;
  const vehicle::BicycleMotion now = vehicle::bicycle_motion(bicycle_, s, in);
  const double bias_x = w(0) - now.ax, bias_y = w(1) - now.ay, bias_r = w(5) - now.yaw_rate;
  for (int i = 0; i < hp_; ++i) {
    x = vest_a_ts_ * x + vest_b_ts_ * w;
    set_reference(i, x);
    vehicle::BicycleInputs at = in;
    at.steering_rad += rate.steering_rad * ts_ * (i + 1);
    at.force_front_n += rate.force_front_n * ts_ * (i + 1);
    at.force_rear_n += rate.force_rear_n * ts_ * (i + 1);
    s = vehicle::bicycle_step(bicycle_, s, at, ts_);
    const vehicle::BicycleMotion m = vehicle::bicycle_motion(bicycle_, s, at);
    w(0) = m.ax + bias_x;
    w(1) = m.ay + bias_y;
    w(5) = m.yaw_rate + bias_r;
  }
}

void MpcCueing::mpc_step(const cueing::CueInput& input) {
  // State feedback of the integrated platform motion into the model.
  plant_(x::kRollRotation) = angle_parts_[0];
  plant_(x::kPitchRotation) = angle_parts_[1];
  plant_(x::kYaw) = angle_parts_[2];
  plant_(x::kRollTilt) = angle_parts_[3];
  plant_(x::kPitchTilt) = angle_parts_[4];
  for (int axis = 0; axis < 3; ++axis) {
    plant_(x::kPx + 2 * axis) = state_.pose(axis);
    plant_(x::kVx + 2 * axis) = state_.velocity(axis);
  }
  xi_.head<kStates>() = plant_;
  xi_.tail<kInputs>() = u_applied_;
  build_reference(input);

  f_.noalias() = f_xi_ * xi_;
  f_.noalias() -= f_ref_ * ref_;
  f_.noalias() += f_u_ * u_applied_;
  psi_xi_.noalias() = psi_c_ * xi_;
  const int rows_out = kConstrainedOutputs * hc_;
  for (int i = 0; i < hc_; ++i) {
    lba_.segment<kConstrainedOutputs>(kConstrainedOutputs * i) = y_min_ - psi_xi_.segment<kConstrainedOutputs>(kConstrainedOutputs * i);
    uba_.segment<kConstrainedOutputs>(kConstrainedOutputs * i) = y_max_ - psi_xi_.segment<kConstrainedOutputs>(kConstrainedOutputs * i);
  }
  for (int j = 0; j < hu_; ++j) {
    lba_.segment<kInputs>(rows_out + kInputs * j) = u_min_ - u_applied_;
    uba_.segment<kInputs>(rows_out + kInputs * j) = u_max_ - u_applied_;
  }
  solver_.update_linear_term(f_);
  solver_.update_constraint_bounds(lba_, uba_);
  const qp::SolveStatus status = solver_.solve(true);
  const qp::SolveInfo& info = solver_.info();
  ++stats_.solves;
  ++stats_.status_counts[static_cast<std::size_t>(status)];
  stats_.last_solve_time_s = info.solve_time_s;
  stats_.last_iterations = info.iterations;
  if (observer_) {
    observer_(QpRecord{&h_, &a_, &f_, &lb_, &ub_, &lba_, &uba_, &solver_.solution(), info});
  }

  Input u_new;
  if (status == qp::SolveStatus::kSolved) {
    plan_ = solver_.solution();
    u_new = u_applied_ + plan_.head<kInputs>();
    plan_next_ = 1;
    consecutive_failures_ = 0;
  } else if (status == qp::SolveStatus::kNonConvex || status == qp::SolveStatus::kInvalidInput) {
    fatal_ = true;
    return;
  } else {
    ++stats_.fallback_steps;
    ++consecutive_failures_;
    // The next move of the last solved plan, if it has one starting now; else hold what it held;
    // with no plan at all, brake every input towards zero within the move bounds.
    if (plan_next_ >= 0) {
      u_new = u_applied_;
      for (int j = 0; j < hu_; ++j)
        if (move_start_[static_cast<std::size_t>(j)] == plan_next_) u_new += plan_.segment<kInputs>(kInputs * j);
      ++plan_next_;
      if (plan_next_ >= hp_) plan_next_ = -1;
    } else {
      u_new = u_applied_ - u_applied_.cwiseMax(-du_max_).cwiseMin(du_max_);
    }
    u_new = u_new.cwiseMax(u_min_).cwiseMin(u_max_);
  }
  apply_move(u_new);
  // The model's own vestibular states advance with the applied move.
  plant_ = (ad_ * plant_ + bd_ * u_new).eval();
}

void MpcCueing::apply_move(const Input& u_new) {
  for (int k = 0; k < 5; ++k) rate_start_(kAnglePartInput[k]) = angle_rates_[static_cast<std::size_t>(k)];
  u_applied_ = u_new;
}

cueing::StepResult MpcCueing::update(const cueing::CueInput& input, double dt, PlatformState& command) {
  if (!configured_ || std::abs(dt - dt_) > 1e-9 * dt_) return cueing::StepResult::kError;
  // The vehicle's felt state advances at the loop rate with what the driver feels now.
  vehicle_input_ << input.specific_force + Eigen::Vector3d(0.0, 0.0, kGravity), input.angular_velocity;
  if (!vehicle_input_.allFinite()) return cueing::StepResult::kError;
  vehicle_felt_state_ = (vest_a_dt_ * vehicle_felt_state_ + vest_b_dt_ * vehicle_input_).eval();

  if (tick_ == 0) {
    mpc_step(input);
    if (fatal_ || consecutive_failures_ > max_consecutive_failures_) return cueing::StepResult::kError;
  }
  tick_ = (tick_ + 1) % steps_per_mpc_;

  // Integrate one loop period: accelerations held, Euler rates ramped over the MPC interval.
  for (int axis = 0; axis < 3; ++axis) {
    const double a = u_applied_(u::kAx + axis);
    state_.pose(axis) += state_.velocity(axis) * dt + 0.5 * a * dt * dt;
    state_.velocity(axis) += a * dt;
    state_.acceleration(axis) = a;
  }
  double alpha[5];
  for (int k = 0; k < 5; ++k) {
    const int in = kAnglePartInput[k];
    alpha[k] = (u_applied_(in) - rate_start_(in)) / ts_;
    const double r = angle_rates_[static_cast<std::size_t>(k)];
    angle_parts_[static_cast<std::size_t>(k)] += r * dt + 0.5 * alpha[k] * dt * dt;
    angle_rates_[static_cast<std::size_t>(k)] = r + alpha[k] * dt;
  }
  state_.pose(3) = angle_parts_[0] + angle_parts_[3];
  state_.pose(4) = angle_parts_[1] + angle_parts_[4];
  state_.pose(5) = angle_parts_[2];
  state_.velocity(3) = angle_rates_[0] + angle_rates_[3];
  state_.velocity(4) = angle_rates_[1] + angle_rates_[4];
  state_.velocity(5) = angle_rates_[2];
  state_.acceleration(3) = alpha[0] + alpha[3];
  state_.acceleration(4) = alpha[1] + alpha[4];
  state_.acceleration(5) = alpha[2];
  command = state_;
  return command.all_finite() ? cueing::StepResult::kOk : cueing::StepResult::kError;
}

}  // namespace otolith::mpc

#include "controllers/vehicle/single_track_model.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <utility>

namespace otolith::vehicle {
namespace {

enum StateIndex : int {
  kVx,
  kVy,
  kYaw,
  kYawRate,
  kX,
  kY,
  kRoll,
  kRollRate,
  kHeave,
  kHeaveRate,
  kPitch,
  kPitchRate,
  kWheelFront,
  kWheelFrontRate,
  kWheelRear,
  kWheelRearRate,
  kLoadTransferAccel,
  kDistance,
  kDriveForce,
  kBrakeForce,
  kStateCount
};
using StateVector = Eigen::Matrix<double, kStateCount, 1>;

/// ABS and traction control hold the tire near its friction peak, so the longitudinal force
/// never uses the whole friction circle; the rest is left for side force.
constexpr double kMaxLongitudinalUtilization = 0.98;

StateVector pack(const VehicleState& s) {
  StateVector x;
  x << s.vx_m_s, s.vy_m_s, s.yaw_rad, s.yaw_rate_rad_s, s.x_m, s.y_m, s.roll_rad, s.roll_rate_rad_s, s.heave_m,
      s.heave_rate_m_s, s.pitch_rad, s.pitch_rate_rad_s, s.wheel_front_m, s.wheel_front_rate_m_s, s.wheel_rear_m,
      s.wheel_rear_rate_m_s, s.load_transfer_accel_m_s2, s.distance_m, s.drive_force_n, s.brake_force_n;
  return x;
}

VehicleState unpack(const StateVector& x) {
  VehicleState s;
  s.vx_m_s = x[kVx];
  s.vy_m_s = x[kVy];
  s.yaw_rad = x[kYaw];
  s.yaw_rate_rad_s = x[kYawRate];
  s.x_m = x[kX];
  s.y_m = x[kY];
  s.roll_rad = x[kRoll];
  s.roll_rate_rad_s = x[kRollRate];
  s.heave_m = x[kHeave];
  s.heave_rate_m_s = x[kHeaveRate];
  s.pitch_rad = x[kPitch];
  s.pitch_rate_rad_s = x[kPitchRate];
  s.wheel_front_m = x[kWheelFront];
  s.wheel_front_rate_m_s = x[kWheelFrontRate];
  s.wheel_rear_m = x[kWheelRear];
  s.wheel_rear_rate_m_s = x[kWheelRearRate];
  s.load_transfer_accel_m_s2 = x[kLoadTransferAccel];
  s.distance_m = x[kDistance];
  s.drive_force_n = x[kDriveForce];
  s.brake_force_n = x[kBrakeForce];
  return s;
}

double smoothstep(double edge0, double edge1, double value) {
  const double u = std::clamp((value - edge0) / (edge1 - edge0), 0.0, 1.0);
  return u * u * (3.0 - 2.0 * u);
}

/// Saturating lateral tire force with slope `stiffness` at zero slip and limit `peak`:
/// F = peak·tanh(C α / peak), reduced by the friction ellipse under longitudinal force
/// (Gillespie 1992, ch. 10, "friction circle").
double lateral_tire_force(double slip_rad, double stiffness, double friction_limit_n, double longitudinal_force_n) {
  if (friction_limit_n <= 0.0) return 0.0;
  const double usage = std::min(std::abs(longitudinal_force_n) / friction_limit_n, 1.0);
  const double ellipse = std::sqrt(1.0 - usage * usage);
  return ellipse * friction_limit_n * std::tanh(stiffness * slip_rad / friction_limit_n);
}

/// Right-hand side of the model plus the quantities the outputs need.
struct Evaluation {
  StateVector derivative = StateVector::Zero();
  double accel_x = 0.0;  ///< planar, yaw frame
  double accel_y = 0.0;
  double force_x_front = 0.0;  ///< wheel frame
  double force_x_rear = 0.0;
  double force_y_front = 0.0;
  double force_y_rear = 0.0;
  double load_front = 0.0;
  double load_rear = 0.0;
  double slip_front = 0.0;
  double slip_rear = 0.0;
};

struct DerivedConstants {
  double roll_stiffness;
  double roll_damping;
  double suspension_stiffness;
  double suspension_damping;
};

Evaluation evaluate(const VehicleParams& p, const DerivedConstants& k, const RoadProfile& road, const StateVector& x,
                    const VehicleInputs& u) {
  Evaluation e;
  const double m = p.mass_kg;
  const double df = p.cog_to_front_axle_m;
  const double dr = p.cog_to_rear_axle_m;
  const double wheelbase = df + dr;
  const double weight = m * kGravity;
  const double vx = x[kVx];
  const double vy = x[kVy];
  const double r = x[kYawRate];
  const double delta = u.steering_angle_rad;
  const double cos_delta = std::cos(delta);
  const double sin_delta = std::sin(delta);

  // Axle loads: static split plus longitudinal transfer m·a·h/L (Gillespie 1992, ch. 2), with
  // the lagged acceleration state.
  const double transfer = m * x[kLoadTransferAccel] * p.cog_height_m / wheelbase;
  e.load_front = std::max(weight * dr / wheelbase - transfer, 0.0);
  e.load_rear = std::max(weight * df / wheelbase + transfer, 0.0);
  const double limit_front = p.friction_coefficient * e.load_front;
  const double limit_rear = p.friction_coefficient * e.load_rear;

  // Brake and rolling resistance fade to zero at standstill (see standstill_speed_m_s).
  const double fade = std::clamp(vx / p.standstill_speed_m_s, -1.0, 1.0);
  // The forces the actuators deliver: the requests through their lags (instant with a lag of 0).
  const double brake = std::max(p.brake_lag_s > 0.0 ? x[kBrakeForce] : u.brake_force_n, 0.0);
  const double drive = std::max(p.engine_lag_s > 0.0 ? x[kDriveForce] : u.drive_force_n, 0.0);
  const double brake_rear =
      std::min((1.0 - p.brake_front_fraction) * brake, p.rear_brake_friction_utilization * limit_rear);
  const double brake_front = brake - brake_rear;
  const double roll_res = p.rolling_resistance_coefficient * fade;
  e.force_x_front = p.drive_front_fraction * drive - brake_front * fade - roll_res * e.load_front;
  e.force_x_rear = (1.0 - p.drive_front_fraction) * drive - brake_rear * fade - roll_res * e.load_rear;
  const double cap_front = kMaxLongitudinalUtilization * limit_front;
  const double cap_rear = kMaxLongitudinalUtilization * limit_rear;
  e.force_x_front = std::clamp(e.force_x_front, -cap_front, cap_front);
  e.force_x_rear = std::clamp(e.force_x_rear, -cap_rear, cap_rear);

  // Slip angles. atan2 stays defined for a car sliding sideways (v_x ~ 0, |v_y| large, after a
  // spin); near standstill the dynamic model is blended out (below), so the singular point at
  // zero planar speed is never used.
  const double vx_forward = std::max(vx, 0.0);
  e.slip_front = delta - std::atan2(vy + df * r, vx_forward);
  e.slip_rear = -std::atan2(vy - dr * r, vx_forward);
  e.force_y_front =
      lateral_tire_force(e.slip_front, p.cornering_stiffness_front_n_per_rad, limit_front, e.force_x_front);
  e.force_y_rear = lateral_tire_force(e.slip_rear, p.cornering_stiffness_rear_n_per_rad, limit_rear, e.force_x_rear);

  // Blend on the planar speed, not v_x alone: a car sliding sideways is still dynamic.
  const double dynamic = smoothstep(p.kinematic_speed_m_s, p.dynamic_speed_m_s, std::hypot(vx, vy));
  const double drag = 0.5 * p.air_density_kg_m3 * p.drag_area_m2 * vx * std::abs(vx);

  // Newton-Euler in the yaw frame (Rajamani, Vehicle Dynamics and Control, 2012, sec. 2.3).
  const double front_lateral = e.force_x_front * sin_delta + e.force_y_front * cos_delta;
  e.accel_x = (e.force_x_front * cos_delta - dynamic * e.force_y_front * sin_delta + e.force_x_rear - drag) / m;
  const double vy_dot_dynamic = (front_lateral + e.force_y_rear) / m - r * vx;
  const double r_dot_dynamic = (df * front_lateral - dr * e.force_y_rear) / p.yaw_inertia_kg_m2;
  // Kinematic single-track model (Rajamani 2012, sec. 2.2): no slip, v_y and r follow δ.
  const double tan_delta = std::tan(delta);
  const double vy_kinematic = vx * dr * tan_delta / wheelbase;
  const double r_kinematic = vx * tan_delta / wheelbase;
  // The relaxation is friction-limited, so a car still sliding when it drops below the blend
  // speed (after a spin) is not snapped onto the kinematic states with unphysical accelerations.
  const double max_accel = p.friction_coefficient * kGravity;
  const double max_yaw_accel = p.friction_coefficient * weight * std::max(df, dr) / p.yaw_inertia_kg_m2;
  const double vy_dot_kinematic =
      std::clamp((vy_kinematic - vy) / p.kinematic_relaxation_s + r * vx, -max_accel, max_accel) - r * vx;
  const double r_dot_kinematic =
      std::clamp((r_kinematic - r) / p.kinematic_relaxation_s, -max_yaw_accel, max_yaw_accel);
  const double vy_dot = dynamic * vy_dot_dynamic + (1.0 - dynamic) * vy_dot_kinematic;
  const double r_dot = dynamic * r_dot_dynamic + (1.0 - dynamic) * r_dot_kinematic;
  e.accel_y = vy_dot + r * vx;

  const double yaw = x[kYaw];
  StateVector& d = e.derivative;
  d[kVx] = e.accel_x + r * vy;
  d[kVy] = vy_dot;
  d[kYaw] = r;
  d[kYawRate] = r_dot;
  d[kX] = vx * std::cos(yaw) - vy * std::sin(yaw);
  d[kY] = vx * std::sin(yaw) + vy * std::cos(yaw);
  d[kLoadTransferAccel] = (e.accel_x - x[kLoadTransferAccel]) / p.load_transfer_time_constant_s;
  d[kDistance] = vx;
  d[kDriveForce] = p.engine_lag_s > 0.0 ? (std::max(u.drive_force_n, 0.0) - x[kDriveForce]) / p.engine_lag_s : 0.0;
  d[kBrakeForce] = p.brake_lag_s > 0.0 ? (std::max(u.brake_force_n, 0.0) - x[kBrakeForce]) / p.brake_lag_s : 0.0;

  // Roll: I φ̈ = −k φ − c φ̇ − m_s h a_y; a right turn (a_y > 0) rolls the body left side down.
  d[kRoll] = x[kRollRate];
  d[kRollRate] =
      (-k.roll_stiffness * x[kRoll] - k.roll_damping * x[kRollRate] - p.sprung_mass_kg * p.roll_arm_m * e.accel_y) /
      p.roll_inertia_kg_m2;

  // Half-car, z down, θ nose up: the body point above an axle at x = +d_f sits at z − d_f θ.
  const double body_front = x[kHeave] - df * x[kPitch];
  const double body_rear = x[kHeave] + dr * x[kPitch];
  const double body_front_rate = x[kHeaveRate] - df * x[kPitchRate];
  const double body_rear_rate = x[kHeaveRate] + dr * x[kPitchRate];
  // Suspension forces on the body, z down.
  const double spring_front = -k.suspension_stiffness * (body_front - x[kWheelFront]) -
                              k.suspension_damping * (body_front_rate - x[kWheelFrontRate]);
  const double spring_rear = -k.suspension_stiffness * (body_rear - x[kWheelRear]) -
                             k.suspension_damping * (body_rear_rate - x[kWheelRearRate]);
  double road_front = 0.0;
  double road_rear = 0.0;
  if (road) {
    road_front = -road(x[kDistance] + df);  // road height is up; z is down
    road_rear = -road(x[kDistance] - dr);
  }
  const double kt = p.tire_vertical_stiffness_n_per_m;
  d[kHeave] = x[kHeaveRate];
  d[kHeaveRate] = (spring_front + spring_rear) / p.sprung_mass_kg;
  d[kPitch] = x[kPitchRate];
  // M_y = −x F_z: a downward force ahead of the CoG pitches the nose down; the inertial force of
  // the CoG above the pitch centre gives +m_s h a_x (squat under drive, dive under braking).
  d[kPitchRate] =
      (-df * spring_front + dr * spring_rear + p.sprung_mass_kg * p.pitch_arm_m * e.accel_x) / p.pitch_inertia_kg_m2;
  d[kWheelFront] = x[kWheelFrontRate];
  d[kWheelFrontRate] = (-spring_front - kt * (x[kWheelFront] - road_front)) / p.unsprung_mass_front_kg;
  d[kWheelRear] = x[kWheelRearRate];
  d[kWheelRearRate] = (-spring_rear - kt * (x[kWheelRear] - road_rear)) / p.unsprung_mass_rear_kg;
  return e;
}

DerivedConstants derive(const VehicleParams& p) {
  DerivedConstants k{};
  // Steady roll φ = m_s h a_y / k_φ, so k_φ follows from the roll gradient.
  k.roll_stiffness = p.sprung_mass_kg * p.roll_arm_m * kGravity / p.roll_gradient_rad_per_g;
  k.roll_damping = 2.0 * p.roll_damping_ratio * std::sqrt(k.roll_stiffness * p.roll_inertia_kg_m2);
  // Steady pitch θ = m_s h a_x / (k_eff (d_f² + d_r²)) with equal axle stiffness k_eff, the
  // suspension and tire springs in series.
  const double lever_sq = p.cog_to_front_axle_m * p.cog_to_front_axle_m + p.cog_to_rear_axle_m * p.cog_to_rear_axle_m;
  const double k_effective = p.sprung_mass_kg * p.pitch_arm_m * kGravity / (p.pitch_gradient_rad_per_g * lever_sq);
  const double kt = p.tire_vertical_stiffness_n_per_m;
  if (k_effective >= kt) throw std::invalid_argument("pitch gradient too small for tire stiffness");
  k.suspension_stiffness = k_effective * kt / (kt - k_effective);
  // Heave damping ratio of the sprung mass on both axles: c_total = 2ζ√(2 k m_s).
  k.suspension_damping = p.heave_damping_ratio * std::sqrt(2.0 * k.suspension_stiffness * p.sprung_mass_kg);
  return k;
}

}  // namespace

double understeer_gradient(const VehicleParams& p) {
  return p.mass_kg / p.wheelbase_m() *
         (p.cog_to_rear_axle_m / p.cornering_stiffness_front_n_per_rad -
          p.cog_to_front_axle_m / p.cornering_stiffness_rear_n_per_rad);
}

double full_throttle_force_n(const VehicleParams& p, double speed_m_s) {
  return std::min(p.max_drive_force_n, p.max_drive_power_w / std::max(speed_m_s, 1.0));
}

DriverControls pedal_positions(const VehicleParams& p, const VehicleInputs& u, double speed_m_s) {
  DriverControls d;
  d.valid = true;
  d.throttle = std::clamp(std::max(u.drive_force_n, 0.0) / full_throttle_force_n(p, speed_m_s), 0.0, 1.0);
  d.brake = std::clamp(std::max(u.brake_force_n, 0.0) / p.max_brake_force_n, 0.0, 1.0);
  d.steering_wheel_angle = p.steering_ratio * u.steering_angle_rad;
  d.steering_wheel_rate = p.steering_ratio * u.steering_rate_rad_s;
  return d;
}

double driving_resistance_n(const VehicleParams& p, double speed_m_s) {
  const double v = std::max(speed_m_s, 0.0);
  const double fade = std::min(v / p.standstill_speed_m_s, 1.0);
  return 0.5 * p.air_density_kg_m3 * p.drag_area_m2 * v * v +
         p.rolling_resistance_coefficient * p.mass_kg * kGravity * fade;
}

SingleTrackModel::SingleTrackModel(const VehicleParams& params, RoadProfile road)
    : params_(params), road_(std::move(road)) {
  const DerivedConstants k = derive(params_);
  roll_stiffness_ = k.roll_stiffness;
  roll_damping_ = k.roll_damping;
  suspension_stiffness_ = k.suspension_stiffness;
  suspension_damping_ = k.suspension_damping;
}

void SingleTrackModel::step(const VehicleInputs& inputs, double dt_s) {
  if (!(dt_s > 0.0)) return;
  const DerivedConstants k{roll_stiffness_, roll_damping_, suspension_stiffness_, suspension_damping_};
  const int substeps = std::max(1, static_cast<int>(std::ceil(dt_s / params_.max_integration_step_s - 1e-9)));
  const double h = dt_s / substeps;
  StateVector x = pack(state_);
  for (int i = 0; i < substeps; ++i) {
    const StateVector k1 = evaluate(params_, k, road_, x, inputs).derivative;
    const StateVector k2 = evaluate(params_, k, road_, x + 0.5 * h * k1, inputs).derivative;
    const StateVector k3 = evaluate(params_, k, road_, x + 0.5 * h * k2, inputs).derivative;
    const StateVector k4 = evaluate(params_, k, road_, x + h * k3, inputs).derivative;
    x += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    // No reverse gear: the fading brake cannot overshoot, but guard against round-off.
    if (x[kVx] < 0.0) x[kVx] = 0.0;
  }
  state_ = unpack(x);
}

void SingleTrackModel::settle_actuators(const VehicleInputs& inputs) {
  state_.drive_force_n = std::max(inputs.drive_force_n, 0.0);
  state_.brake_force_n = std::max(inputs.brake_force_n, 0.0);
}

VehicleOutputs SingleTrackModel::outputs(double t_s, const VehicleInputs& inputs) const {
  const DerivedConstants k{roll_stiffness_, roll_damping_, suspension_stiffness_, suspension_damping_};
  const StateVector x = pack(state_);
  const Evaluation e = evaluate(params_, k, road_, x, inputs);
  VehicleOutputs out;
  out.accel_x_m_s2 = e.accel_x;
  out.accel_y_m_s2 = e.accel_y;
  out.normal_load_front_n = e.load_front;
  out.normal_load_rear_n = e.load_rear;
  out.slip_angle_front_rad = e.slip_front;
  out.slip_angle_rear_rad = e.slip_rear;
  out.lateral_force_front_n = e.force_y_front;
  out.lateral_force_rear_n = e.force_y_rear;

  const double phi = x[kRoll];
  const double theta = x[kPitch];
  const double psi = x[kYaw];
  const double phi_dot = x[kRollRate];
  const double theta_dot = x[kPitchRate];
  const double psi_dot = x[kYawRate];
  const double phi_ddot = e.derivative[kRollRate];
  const double theta_ddot = e.derivative[kPitchRate];
  const double psi_ddot = e.derivative[kYawRate];
  const double sf = std::sin(phi);
  const double cf = std::cos(phi);
  const double st = std::sin(theta);
  const double ct = std::cos(theta);

  // Acceleration of the reference point in H: planar CoG, plus the sprung CoG swinging about the
  // roll axis below it (+h φ̈ toward +y), plus heave. The half-car pitches about the CoG itself.
  const Vec3 accel_h(e.accel_x, e.accel_y + params_.roll_arm_m * phi_ddot, e.derivative[kHeaveRate]);
  // H -> B is pitch then roll, C = R1(φ) R2(θ). f = C (a − g), which is exactly
  // (a_x + g sθ, a_y − g cθ sφ, a_z − g cθ cφ) with a the body-axes acceleration C a_H.
  const auto to_body = [&](const Vec3& v) {
    return Vec3(ct * v.x() - st * v.z(), sf * st * v.x() + cf * v.y() + sf * ct * v.z(),
                cf * st * v.x() - sf * v.y() + cf * ct * v.z());
  };
  const Vec3 accel_body = to_body(accel_h);
  VehicleSample& s = out.sample;
  s.t = t_s;
  s.specific_force =
      Vec3(accel_body.x() + kGravity * st, accel_body.y() - kGravity * ct * sf, accel_body.z() - kGravity * ct * cf);
  // Body rates from Euler rates (ZYX), and their exact time derivative.
  s.angular_velocity =
      Vec3(phi_dot - psi_dot * st, theta_dot * cf + psi_dot * ct * sf, -theta_dot * sf + psi_dot * ct * cf);
  s.angular_acceleration = Vec3(phi_ddot - psi_ddot * st - psi_dot * theta_dot * ct,
                                theta_ddot * cf - theta_dot * phi_dot * sf + psi_ddot * ct * sf -
                                    psi_dot * theta_dot * st * sf + psi_dot * phi_dot * ct * cf,
                                -theta_ddot * sf - theta_dot * phi_dot * cf + psi_ddot * ct * cf -
                                    psi_dot * theta_dot * st * cf - psi_dot * phi_dot * ct * sf);
  s.euler = Vec3(phi, theta, psi);
  s.velocity = to_body(Vec3(x[kVx], x[kVy], x[kHeaveRate]));
  s.steering_angle = inputs.steering_angle_rad;
  s.longitudinal_force_front = e.force_x_front;
  s.longitudinal_force_rear = e.force_x_rear;
  s.driver = pedal_positions(params_, inputs, std::max(x[kVx], 0.0));
  return out;
}

}  // namespace otolith::vehicle

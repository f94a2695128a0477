// Nonlinear single-track (bicycle) vehicle model with body roll and a half-car pitch/heave model,
// the source of every built-in scenario. Parameters are the Volvo XC90 of the thesis (Appendix B,
// Table 4.1); everything not in that table is a typical large-SUV value, cited where it is set.
//
// Frames: the planar states live in the yaw frame H (x forward along the heading, y right,
// z down, horizontal); inertial axes are x north-ish, y right, z down, gravity (0, 0, +g).
// The body frame B is H rotated by pitch θ then roll φ. Steering δ > 0 turns right (yaw rate
// r > 0, lateral acceleration toward +y).
#pragma once

#include <functional>

#include "controllers/core/types.hpp"

namespace otolith::vehicle {

/// Every model constant, SI units. Defaults: Volvo XC90 (thesis Appendix B, Table 4.1) for mass,
/// yaw inertia, axle distances and cornering stiffnesses; the rest as commented.
struct VehicleParams {
  // --- Planar model (thesis Table 4.1).
  double mass_kg = 2081.0;
  double yaw_inertia_kg_m2 = 4512.6;
  double cog_to_front_axle_m = 1.3242;
  double cog_to_rear_axle_m = 1.5328;
  /// Per axle, slope at zero slip: two tires of the thesis' 46679 / 52971 N/rad each (its model has
  /// two tires per axle, m·ÿ = … + 2F_yf + 2F_yr [T eq. 3.19, 3.25]; docs/design/vehicle-model.md).
  /// Understeer gradient then ≈ 1.6 °/g (3.2 °/g with the per-tire values taken as per axle).
  double cornering_stiffness_front_n_per_rad = 2.0 * 46679.0;
  double cornering_stiffness_rear_n_per_rad = 2.0 * 52971.0;

  // --- Tires and load transfer.
  double cog_height_m = 0.75;         ///< for longitudinal load transfer (typical SUV)
  double friction_coefficient = 0.9;  ///< dry asphalt
  /// Longitudinal load transfer follows a_x through a first-order lag standing in for the pitch
  /// dynamics; it also breaks the algebraic loop F_x -> a_x -> F_z -> F_x.
  double load_transfer_time_constant_s = 0.05;

  // --- Longitudinal.
  double brake_front_fraction = 0.65;  ///< nominal brake balance front/rear
  /// Electronic brake-force distribution: the rear brake never asks more than this fraction of
  /// the rear axle's friction limit; the excess goes to the front (as on every car since ~2000).
  double rear_brake_friction_utilization = 0.95;
  double drive_front_fraction = 0.5;  ///< all-wheel drive, even split
  double drag_area_m2 = 0.9;          ///< C_d·A
  double air_density_kg_m3 = 1.2;
  double rolling_resistance_coefficient = 0.012;
  /// Below this speed brake and rolling-resistance forces fade linearly to zero, so a braked car
  /// comes to rest and stays there instead of being pushed backwards.
  double standstill_speed_m_s = 0.1;

  // --- Pedals and actuators. The pedal positions map to force demands (throttle × the largest drive
  // force at the speed, brake × the largest brake force), which reach the tires through first-order
  // lags: brake pressure build-up and engine torque (docs/design/vehicle-model.md#pedals). A
  // passenger car's brake response and pressure build-up take at most 0.36 s to 75 % of the full
  // effect (EEC Directive 71/320, as quoted in Bosch, Automotive Brake Systems, 1995, p. 18; the
  // hydraulic application itself under 0.1 s): a lag of 0.15 s reaches 75 % in 0.21 s. A naturally
  // aspirated engine's torque follows the throttle with the intake manifold's filling, about
  // 0.1–0.2 s (Guzzella & Onder, Introduction to Modeling and Control of Internal Combustion Engine
  // Systems, 2010, §2.3); a turbocharged one lags longer at low revs (a turbo four-cylinder reached
  // 0.2 g 0.8 s after a naturally aspirated V6 from 1500 rpm: Car and Driver, June 2016): 0.3 s.
  // Off (0: the request acts at once) by default for now: with 0.15 s and 0.3 s the shipped MPC makes
  // one or two false rotation cues on step-brake and slalom (MpcRotationFalseCues), to be resolved
  // before the built-in drives get them (docs/design/vehicle-model.md#pedals).
  double brake_lag_s = 0.0;
  double engine_lag_s = 0.0;
  double max_drive_force_n = 0.45 * 2081.0 * kGravity;  ///< full throttle at low speed (the driver's 0.45 g)
  double max_drive_power_w = 200e3;                     ///< full throttle at speed: P / v
  double max_brake_force_n = 1.0 * 2081.0 * kGravity;   ///< full brake pedal (beyond the tires' grip: ABS)
  /// Steering-wheel angle per road-wheel angle; passenger cars have 15–20 (Gillespie 1992, ch. 8).
  double steering_ratio = 16.0;

  // --- Low-speed blend from the dynamic to the kinematic single-track model (slip angles are
  // singular at standstill and the tire dynamics stiff). Below a planar speed of
  // `kinematic_speed_m_s` the lateral states relax (friction-limited) to the kinematic ones;
  // above `dynamic_speed_m_s` the model is purely dynamic; smoothstep in between.
  double kinematic_speed_m_s = 1.0;
  double dynamic_speed_m_s = 3.0;
  double kinematic_relaxation_s = 0.05;

  // --- Roll of the sprung mass (one degree of freedom about the roll axis).
  double sprung_mass_kg = 1850.0;
  double roll_arm_m = 0.55;                    ///< CoG height above the roll axis
  double roll_inertia_kg_m2 = 900.0;           ///< about the roll axis
  double roll_gradient_rad_per_g = 0.0785398;  ///< 4.5 °/g steady-state roll
  double roll_damping_ratio = 0.5;

  // --- Pitch and heave: half-car (sprung mass on front/rear suspension, unsprung axle masses on
  // tire springs). Suspension stiffness is derived from the pitch gradient.
  double pitch_inertia_kg_m2 = 4000.0;
  double pitch_arm_m = 0.55;                    ///< CoG height above the pitch centre
  double pitch_gradient_rad_per_g = 0.0349066;  ///< 2 °/g steady-state pitch
  double heave_damping_ratio = 0.5;
  double unsprung_mass_front_kg = 100.0;  ///< per axle (two ~50 kg wheel corners)
  double unsprung_mass_rear_kg = 100.0;
  double tire_vertical_stiffness_n_per_m = 5.0e5;  ///< per axle (two ~250 kN/m tires)

  /// RK4 substep bound: a sample period longer than this is split into equal substeps.
  double max_integration_step_s = 1e-3;

  double wheelbase_m() const { return cog_to_front_axle_m + cog_to_rear_axle_m; }
};

/// Understeer gradient K of the linear single-track model [rad per m/s^2]:
/// δ = L/R + K·a_y, K = (m/L)(d_r/C_f − d_f/C_r) (Gillespie, Fundamentals of Vehicle Dynamics,
/// 1992, ch. 6, written with axle loads and per-axle stiffnesses).
double understeer_gradient(const VehicleParams& params);

/// Straight-line resistance at speed v: aerodynamic drag plus rolling resistance [N].
double driving_resistance_n(const VehicleParams& params, double speed_m_s);

/// Road height under a wheel as a function of distance travelled [m -> m, up positive].
using RoadProfile = std::function<double(double)>;

/// What the driver (or a test) commands, held constant over one sample period. The force requests
/// are the pedals' (pedal_positions()); they reach the tires through the actuator lags.
struct VehicleInputs {
  double steering_angle_rad = 0.0;   ///< front road-wheel angle, > 0 right
  double drive_force_n = 0.0;        ///< total tractive force request, >= 0
  double brake_force_n = 0.0;        ///< total brake force request, >= 0
  double steering_rate_rad_s = 0.0;  ///< road-wheel angle rate (the steering wheel's, over the ratio)
};

/// Largest drive force at speed v: min(max_drive_force_n, P / v) [N] (full throttle).
double full_throttle_force_n(const VehicleParams& params, double speed_m_s);
/// The pedal positions (0..1) and steering wheel of these inputs at speed v: throttle = drive
/// request / full_throttle_force_n(v), brake = brake request / max_brake_force_n, wheel = ratio × δ.
DriverControls pedal_positions(const VehicleParams& params, const VehicleInputs& inputs, double speed_m_s);

/// The model's states. Planar ones in the yaw frame; vertical ones z down.
struct VehicleState {
  double vx_m_s = 0.0;   ///< longitudinal velocity of the CoG (yaw frame)
  double vy_m_s = 0.0;   ///< lateral velocity of the CoG (yaw frame)
  double yaw_rad = 0.0;  ///< ψ, continuous (not wrapped)
  double yaw_rate_rad_s = 0.0;
  double x_m = 0.0;  ///< inertial position of the CoG
  double y_m = 0.0;
  double roll_rad = 0.0;  ///< φ, > 0 right side down
  double roll_rate_rad_s = 0.0;
  double heave_m = 0.0;  ///< sprung-mass CoG displacement from static, z down
  double heave_rate_m_s = 0.0;
  double pitch_rad = 0.0;  ///< θ, > 0 nose up
  double pitch_rate_rad_s = 0.0;
  double wheel_front_m = 0.0;  ///< front unsprung-mass displacement, z down
  double wheel_front_rate_m_s = 0.0;
  double wheel_rear_m = 0.0;
  double wheel_rear_rate_m_s = 0.0;
  double load_transfer_accel_m_s2 = 0.0;  ///< lagged a_x used for the axle loads
  double distance_m = 0.0;                ///< distance travelled (road-profile coordinate)
  double drive_force_n = 0.0;             ///< tractive force the engine delivers (lagged request)
  double brake_force_n = 0.0;             ///< brake force the brakes deliver (lagged request)
};

/// Everything the model computes at one instant: the published sample plus internals.
struct VehicleOutputs {
  VehicleSample sample;
  double accel_x_m_s2 = 0.0;  ///< planar CoG acceleration in the yaw frame, v̇_x − r v_y
  double accel_y_m_s2 = 0.0;  ///< v̇_y + r v_x
  double normal_load_front_n = 0.0;
  double normal_load_rear_n = 0.0;
  double slip_angle_front_rad = 0.0;
  double slip_angle_rear_rad = 0.0;
  double lateral_force_front_n = 0.0;  ///< dynamic-model tire force, wheel frame (blended out
                                       ///< below the kinematic speed)
  double lateral_force_rear_n = 0.0;
};

/// The vehicle. Not thread-safe; cheap to copy.
class SingleTrackModel {
 public:
  /// `road` may be empty (flat road).
  explicit SingleTrackModel(const VehicleParams& params = {}, RoadProfile road = {});

  const VehicleParams& params() const { return params_; }
  const VehicleState& state() const { return state_; }
  void set_state(const VehicleState& state) { state_ = state; }

  /// Advances by dt_s with the inputs held (fixed-step RK4, substeps <= max_integration_step_s).
  void step(const VehicleInputs& inputs, double dt_s);
  /// The actuators settled at these requests (no lag transient): a car already driving so.
  void settle_actuators(const VehicleInputs& inputs);

  /// Outputs at the current state for these inputs, stamped t_s. The reference point is the
  /// sprung-mass CoG: planar CoG motion, plus the roll-axis lever arm, plus heave.
  VehicleOutputs outputs(double t_s, const VehicleInputs& inputs) const;

  /// Derived constants, exposed for tests and the driver.
  double roll_stiffness_n_m_per_rad() const { return roll_stiffness_; }
  double suspension_stiffness_n_per_m() const { return suspension_stiffness_; }

 private:
  VehicleParams params_;
  RoadProfile road_;
  VehicleState state_;
  double roll_stiffness_ = 0.0;        ///< [N m/rad]
  double roll_damping_ = 0.0;          ///< [N m s/rad]
  double suspension_stiffness_ = 0.0;  ///< per axle [N/m]
  double suspension_damping_ = 0.0;    ///< per axle [N s/m]
};

}  // namespace otolith::vehicle

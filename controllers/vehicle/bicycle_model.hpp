// The simplified vehicle model of the MPC's reference generation [T §3.2.2.1, eq. 3.24–3.25,
// App. B, Table 4.1], docs/design/vehicle-model.md: a single-track model with linear tires, inputs
// front steering and the longitudinal tire forces (taken from the vehicle model, as the thesis
// did).
#pragma once

#include "controllers/core/types.hpp"

namespace otolith::vehicle {

struct BicycleParameters {
  double mass_kg = 2081.0;
  double yaw_inertia_kg_m2 = 4512.6;
  double cog_to_front_m = 1.3242;
  double cog_to_rear_m = 1.5328;
  /// Per axle: two tires of the thesis' 46679 / 52971 N/rad each [T eq. 3.25],
  /// docs/design/vehicle-model.md.
  double cornering_stiffness_front_n_rad = 2.0 * 46679.0;
  double cornering_stiffness_rear_n_rad = 2.0 * 52971.0;
};

struct BicycleState {
  double vx = 0.0;        ///< [m/s]
  double vy = 0.0;        ///< [m/s]
  double yaw_rate = 0.0;  ///< [rad/s]
};

struct BicycleInputs {
  double steering_rad = 0.0;
  double force_front_n = 0.0;
  double force_rear_n = 0.0;
};

struct BicycleMotion {
  double ax = 0.0, ay = 0.0;  ///< body-axes acceleration of the CoG [m/s^2]
  double yaw_rate = 0.0;      ///< [rad/s]
};

/// Accelerations for the state and inputs; below 1 m/s the lateral dynamics are frozen (slip
/// angles are undefined at standstill).
BicycleMotion bicycle_motion(const BicycleParameters& p, const BicycleState& s, const BicycleInputs& in,
                             BicycleState* derivative = nullptr);

/// Advances by dt with RK2 (midpoint), in `substeps` equal steps or more: as many as keep h·ρ ≤ 1/2,
/// ρ a bound on the lateral Jacobian's spectral radius (stiff at low speed: about (C_f + C_r)/(m v_x)).
BicycleState bicycle_step(const BicycleParameters& p, const BicycleState& s, const BicycleInputs& in, double dt,
                          int substeps = 2);

}  // namespace otolith::vehicle

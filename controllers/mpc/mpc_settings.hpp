// The MPC's settings, typed: its parameters (declared once in mpc_settings.cpp, with defaults,
// bounds, units and descriptions) read and checked against the rig in one place, so the parts of
// the MPC (prediction, cost, constraints, leg rows, reference) read fields, never strings.
// docs/design/mpc.md describes what each setting does.
#pragma once

#include <Eigen/Dense>
#include <vector>

#include "controllers/algorithm/motion_cueing_algorithm.hpp"
#include "controllers/mpc/cueing_plant.hpp"
#include "controllers/prediction/car_future.hpp"
#include "controllers/vehicle/bicycle_model.hpp"

namespace otolith::mpc {

using Input = Eigen::Matrix<double, kInputs, 1>;

/// What the reference predicts the car's felt motion from [T §3.2.3].
enum class ReferenceMethod : int {
  kHeld = 1,         ///< the vehicle's signals held over the horizon
  kModelHeld = 2,    ///< the simplified vehicle model, its inputs held
  kModelRamped = 3,  ///< the simplified vehicle model, its inputs' derivative held
  kPreview = 4,      ///< the drive's known future (eval); without one, kHeld
};

struct MpcSettings {
  // Horizons [T §4.6]: the loop period dt, the MPC's sample time Ts = steps_per_mpc·dt, Hp, Hc and
  // the moves (Hu = blocks.size(); move j held blocks[j] steps from move_start[j]).
  double dt = 0.01, ts = 0.05;
  int steps_per_mpc = 5, hp = 18, hu = 6, hc = 6;
  std::vector<int> blocks, move_start;
  int ramp_ticks = 1;  ///< loop ticks over which a new move ramps in (input_ramp_fraction)

  // The reference.
  ReferenceMethod reference_method = ReferenceMethod::kHeld;
  vehicle::BicycleParameters bicycle;         ///< methods 2 and 3
  int bicycle_stride = 1;                     ///< MPC steps per bicycle-model step (about 0.05 s)
  std::vector<double> vibration_keep;         ///< per step: the share of the present deviation kept (1: held)
  double mean_gain = 0.0;                     ///< 1 − exp(−Ts/reference_mean_time_s)
  double vibration_time_s = 0.0;              ///< reference_vibration_time_s (0: held)
  double mean_gain_dt = 0.0;                  ///< 1 − exp(−dt/reference_mean_time_s): per loop tick
  double standstill_speed = 0.1;              ///< [m/s], 0: no standstill reference
  prediction::PredictionSettings prediction;  ///< the preview, route memory and pedal model

  // The cost [T eq. 3.71, 3.84]: output weights while driving and at a standstill, S, R, terminal.
  Eigen::Matrix<double, kOutputs, 1> q, q_rest;
  Input s, r;
  double terminal_weight = 1.0;

  // Bounds [T eq. 3.72, 3.87] and the rules beyond the thesis' (docs/design/mpc.md).
  Input u_min, u_max, du_max;                                  ///< inputs and moves (per Ts)
  Eigen::Matrix<double, kConstrainedOutputs, 1> y_min, y_max;  ///< φ θ ψ px vx py vy pz vz, within the margin
  Eigen::Vector2d total_rate_limit;   ///< roll, pitch: total rate where no rotation may be felt
  Eigen::Vector3d canal_threshold;    ///< [rad/s]
  Eigen::Vector3d otolith_threshold;  ///< x, y, z [m/s²]
  double rotation_felt_fraction = 0.8, rotation_cue_fraction = 0.6;
  double yaw_tilt_leak = 0.0;  ///< [rad/s] the yaw rate's share of the body roll and pitch rates; 0: unbounded
  double felt_sign_fraction = 0.5;
  /// Steps after a move over which its acceleration is still felt: ⌈τ_S / Ts⌉ per axis (x, y), τ_S
  /// the otolith's short time constant. Where the car's felt force over a move is still under the
  /// threshold, the felt-sign bounds look this far beyond it (set_felt_sign_bounds).
  Eigen::Vector2i felt_sign_lag_steps = Eigen::Vector2i::Zero();
  // The false-cue cost (docs/design/mpc.md#false-cue-cost): at each step of false_cue_steps (0-based
  // over Hp) one slack per axis (x, y, z) on the platform's felt f̂ beyond false_cue_fraction × the
  // threshold where the car's felt f̂ does not make that cue, weighed false_cue_weight·(s/τ + (s/τ)²).
  double false_cue_weight = 0.0;  ///< 0: no false-cue cost (no slacks)
  double false_cue_fraction = 0.9;
  /// Per axis (x, y, z): the car's felt f̂ opens the band on its side only beyond (1 + margin)·τ (a
  /// predicted cue near the threshold may not be perceived), and the slacks' weight is
  /// false_cue_weight × axis weight.
  Eigen::Vector3d false_cue_margin = Eigen::Vector3d::Zero();
  Eigen::Vector3d false_cue_axis_weight = Eigen::Vector3d::Ones();
  /// The simulator driver's head vs the platform origin, body axes [m] (cueing_plant.hpp: the
  /// otoliths feel ω̇ × r); 0: the thesis' plant.
  Eigen::Vector3d head_offset_m = Eigen::Vector3d::Zero();
  std::vector<int> false_cue_steps;
  int slacks() const { return false_cue_weight > 0.0 ? 3 * static_cast<int>(false_cue_steps.size()) : 0; }
  double vertical_tilt_radius = 0.0;  ///< r of the tilt octagon [rad], 0: none
  double workspace_margin = 0.95;
  int braking_segments = 2;
  double braking_interval_s = 0.05, leg_interval_s = 0.05;
  bool leg_rows_all = false;

  // The solver and what happens when it fails.
  int max_iterations = 200;
  double time_budget_s = 0.0;
  int max_consecutive_failures = 10;
};

/// The MPC's parameter declarations.
const std::vector<ParameterSpec>& mpc_parameter_specs();

/// Reads and checks `p` against the loop period and the rig; throws ParameterError naming the
/// parameter (a profile whose Ts the loop period does not divide, Hc > Hp, a constraint horizon too
/// short to stop every input, rates beyond the platform's, …).
MpcSettings read_mpc_settings(const cueing::CueingContext& context, const ParameterValues& p);

/// "%.3g": numbers in the settings' error messages.
std::string short_number(double v);

}  // namespace otolith::mpc

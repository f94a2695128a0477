#include "controllers/mpc/mpc_settings.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

namespace otolith::mpc {
namespace {
constexpr double kDeg = 3.14159265358979323846 / 180.0;

// [T Tables 4.5, 4.6]: tuned on the real platform with a driver.
const std::vector<double> kPlatformQ = {20000, 20000, 300, 6, 3, 10, 60, 60, 25, 20, 20, 20, 20, 30, 15};
const std::vector<double> kPlatformS = {1, 1, 1, 1, 1, 1, 20, 20};
const std::vector<double> kPlatformR = {1, 1, 1, 0.1, 0.1, 0.1, 20, 20};
// [T Tables 4.3, 4.4]: the simulation tuning.
const std::vector<double> kSimulationQ = {10000, 10000, 60, 9, 10, 80, 20, 20, 5, 10, 15, 10, 15, 5, 9};
const std::vector<double> kSimulationS = {1, 1, 1, 1, 1, 1, 20, 20};
const std::vector<double> kSimulationR = {1, 1, 1, 0.01, 0.01, 0.01, 8, 8};

}  // namespace

std::string short_number(double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.3g", v);
  return buffer;
}

const std::vector<ParameterSpec>& mpc_parameter_specs() {
  static const std::vector<ParameterSpec> kSpecs = {
      choice_parameter("profile", {"thesis", "platform-rate", "custom"},
                       "thesis: Ts 0.05 s, Hp 18, Hu = Hc = 6 [T §4.6]; platform-rate: Ts 0.01 s, a 2 s "
                       "horizon (Hp 200, 8 blocked moves), workspace constraints at all 200 steps; custom: "
                       "sample_time_s, prediction_horizon, move_blocks, constraint_horizon below"),
      number_parameter("sample_time_s", 0.05, 0.001, 0.5, "s",
                       "MPC sample time (custom profile; a multiple of the loop period)"),
      integer_parameter("prediction_horizon", 18, 1, 1000, "prediction horizon Hp in MPC steps (custom profile)"),
      vector_parameter("move_blocks", {1, 1, 1, 1, 1, 1}, 1, 1000, "steps",
                       "custom profile: one entry per input move (Hu = count), the number of steps each "
                       "move is held; the last move holds to the end of the horizon",
                       0, {"move"}),
      integer_parameter("constraint_horizon", 6, 1, 1000,
                        "steps over which the workspace is enforced, Hc ≤ Hp (custom profile)"),
      choice_parameter("weights_preset", {"platform", "simulation", "custom"},
                       "platform: [T Tables 4.5, 4.6] (tuned on the real platform); simulation: [T Tables "
                       "4.3, 4.4]; custom: q_weights, s_weights, r_weights below"),
      vector_parameter("q_weights", kPlatformQ, 0.0, 1e9, "-",
                       "custom weights on ω̂x ω̂y ω̂z f̂x f̂y f̂z φ θ ψ px vx py vy pz vz",
                       {"ω̂x", "ω̂y", "ω̂z", "f̂x", "f̂y", "f̂z", "φ", "θ", "ψ", "px", "vx", "py", "vy", "pz", "vz"}),
      vector_parameter("s_weights", kPlatformS, 0.0, 1e9, "-", "custom weights on the inputs φ̇r θ̇r ψ̇ ax ay az φ̇a θ̇a",
                       {"φ̇r", "θ̇r", "ψ̇", "ax", "ay", "az", "φ̇a", "θ̇a"}),
      vector_parameter("r_weights", kPlatformR, 1e-9, 1e9, "-", "custom weights on the input moves (> 0)",
                       {"φ̇r", "θ̇r", "ψ̇", "ax", "ay", "az", "φ̇a", "θ̇a"}),
      choice_parameter("reference_method", {"1", "2", "3", "preview"},
                       "1: vehicle signals held over the horizon; 2: simplified vehicle model with its "
                       "inputs held; 3: with the inputs' derivative held [T §3.2.3]; preview: the drive's "
                       "known future felt through the vestibular model (otolith eval only: without a known "
                       "drive, as in serve, method 1 is used and statistics report preview_unavailable)"),
      vector_parameter("vehicle_model", {2081.0, 4512.6, 1.3242, 1.5328, 93358.0, 105942.0}, 1e-3, 1e8,
                       "kg, kg m², m, m, N/rad, N/rad",
                       "reference methods 2 and 3: the simplified vehicle model's mass, yaw inertia, centre of "
                       "gravity to front and rear axle, front and rear axle cornering stiffness (default: the "
                       "thesis' XC90 [T eq. 3.25], docs/design/vehicle-model.md); set it to the rig's car",
                       {"mass", "yaw_inertia", "cg_to_front", "cg_to_rear", "front_stiffness", "rear_stiffness"}),
      vector_parameter("tilt_rate_limit_deg_s", {3.0, 3.6}, 0.0, 30.0, "deg/s",
                       "tilt-coordination rates (roll, pitch): the canal thresholds [T Table 3.1]; the canal "
                       "guard (rotation_felt_fraction) keeps the felt total rate within 80 % of them",
                       {"roll", "pitch"}),
      vector_parameter("rotation_rate_limit_deg_s", {27.0, 26.4, 36.0}, 0.0, 1000.0, "deg/s",
                       "rotation rates (roll, pitch, yaw): 90 % of the platform's [T Table 2.1] (pitch: "
                       "less its tilt rate, the sum within the platform's)",
                       {"roll", "pitch", "yaw"}),
      vector_parameter("acceleration_limit_m_s2", {5.3, 5.3, 5.3}, 0.0, 100.0, "m/s^2",
                       "translational accelerations (x, y, z): 90 % of 0.6 g [T Table 2.2]", {"x", "y", "z"}),
      number_parameter("rotation_acceleration_limit_deg_s2", 200.0, 0.1, 1e5, "deg/s^2",
                       "bound on the change of a rotation rate per second (input moves)"),
      number_parameter("tilt_acceleration_limit_deg_s2", 15.0, 0.01, 1e4, "deg/s^2",
                       "bound on the change of a tilt rate per second (input moves)"),
      number_parameter("jerk_limit_m_s3", 40.0, 0.01, 1e5, "m/s^3",
                       "bound on the change of an acceleration per second"),
      number_parameter("vertical_tilt_fraction", 0.9, 0.0, 1.0, "-",
                       "the tilt pair (roll, pitch) inside an octagon inscribed in the circle of radius r with "
                       "g(1 − cos r) = this fraction of the z otolith threshold (combined tilt is felt vertically, "
                       "docs/design/mpc.md#combined-tilt); 0: no joint constraint"),
      number_parameter("input_ramp_fraction", 0.6, 0.0, 1.0, "-",
                       "fraction of the MPC interval over which each new move's inputs ramp from the previous "
                       "move (then held to the next MPC step), rounded to whole loop ticks (at least one); "
                       "modelled exactly by the plant; 1: a first-order hold over the whole interval"),
      number_parameter("terminal_weight", 1.0, 0.0, 1e3, "-",
                       "scale of the terminal cost: the Riccati cost of washing the platform's kinematic state "
                       "out to neutral from the end of the horizon (0: none, the thesis' formulation)"),
      number_parameter("standstill_speed_m_s", 0.1, 0.0, 10.0, "m/s",
                       "below this vehicle speed (after moving faster) the car stands still: from then on the "
                       "reference is the platform driver's own after-effect plus what the car does since the "
                       "stop, not the car driver's after-effect (see the header); 0: never (the thesis' reference)"),
      number_parameter("standstill_washout_gain", 100.0, 1.0, 1e6, "-",
                       "once the car stands still (standstill_speed_m_s), the Q weights of the angles and "
                       "positions are this many times larger: nothing is left to cue but the return to neutral "
                       "(see the header); 1: the same cost as driving"),
      number_parameter("reference_vibration_time_s", 0.0, 0.0, 100.0, "s",
                       "the prediction of the car's f̂x, f̂z and roll and pitch rates (with methods 2 and 3 "
                       "f̂x's part the vehicle model does not explain): their deviation from their running "
                       "mean (reference_mean_time_s) decays over the horizon with this time constant instead "
                       "of being held: a road's vibration does not persist; 0: held [T §3.2.3]"),
      number_parameter("reference_mean_time_s", 1.0, 0.001, 100.0, "s",
                       "time constant of the running mean that reference_vibration_time_s decays to"),
      // The car's future from prediction sources (docs/design/prediction.md): the simulator's preview
      // (VehiclePreview), earlier laps (route memory), the driver's pedals and wheel (DriverInput).
      boolean_parameter("use_preview", true,
                        "follow the simulator's VehiclePreview where it is fresh and consistent with the present"),
      boolean_parameter("use_route", true, "follow earlier laps (serve/eval --route) as far as they are trusted"),
      boolean_parameter("use_pedals", true,
                        "with DriverInput, the model's longitudinal force follows the pedals through their lags "
                        "and its steering the wheel's rate"),
      number_parameter("predictor_blend_time_s", 0.5, 0.0, 10.0, "s",
                       "a source's share of the reference goes from 0 to 1, or back, in this time when it becomes "
                       "usable or stops being so (route memory: its confidence)"),
      number_parameter("preview_max_age_s", 0.1, 0.0, 10.0, "s",
                       "a preview is fresh while the VehicleState it extends is at most this much older (or newer) "
                       "than the one in use"),
      vector_parameter("preview_tolerance", {1.5, 4.0}, 0.0, 1000.0, "m/s^2, deg/s",
                       "a preview is consistent with the present when its start is within this specific force "
                       "and angular velocity of the measured one, per axis (plus 20 m/s^3 and 29 deg/s^2 per "
                       "second its first sample lies ahead)",
                       {"specific_force", "angular_velocity"}),
      vector_parameter("pedal_model", {0.45 * 2081.0 * kGravity, 200e3, 2081.0 * kGravity, 0.3, 0.15}, 0.0, 1e7,
                       "N, W, N, s, s",
                       "the car's pedals: full-throttle force at low speed, full-throttle power (force P/v at "
                       "speed), full-brake force, engine lag, brake lag (first order; default a real car's, "
                       "docs/design/vehicle-model.md#pedals); the mass is vehicle_model's first",
                       {"drive_force", "drive_power", "brake_force", "engine_lag", "brake_lag"}),
      vector_parameter("steering_wheel", {16.0, 0.3}, 0.0, 1000.0, "-, s",
                       "steering-wheel angle per road-wheel angle, and how long the wheel's present rate is "
                       "taken to go on (the model's steering ahead)",
                       {"ratio", "hold"}),
      number_parameter("steering_rate_filter_s", 0.0, 0.0, 10.0, "s",
                       "the steering wheel's rate low-passed over this before the model's steering ahead uses it "
                       "(0: the rate as read; a jittery wheel's rate is mostly noise)"),
      vector_parameter("route_tolerance", {1.0, 3.0}, 1e-6, 1000.0, "m/s^2, deg/s",
                       "route memory: the present agrees with a lap within this specific force (x, y) and yaw "
                       "rate (the lap's scaled by the speed ratio); confidence falls to 0 at twice it",
                       {"specific_force", "yaw_rate"}),
      vector_parameter("route_road_tolerance", {0.7, 3.0}, 1e-6, 1000.0, "m/s^2, deg/s",
                       "route memory: the road's shake (f_z, roll and pitch rates less their 0.2 s low-pass: "
                       "bumps at places along the road) agrees with a lap's within this (the sum of squares)",
                       {"vertical_force", "roll_pitch_rate"}),
      vector_parameter("route_confidence_time_s", {1.0, 0.2}, 0.0, 100.0, "s",
                       "route memory: the confidence rises with the first time constant where the lap is "
                       "informative (ten times slower where it is not), falls with the second",
                       {"rise", "fall"}),
      number_parameter("felt_sign_fraction", 0.5, 0.0, 10.0, "-",
                       "where the car's felt f̂x (f̂y) over a move is beyond its threshold, the platform's surge "
                       "(sway) acceleration may not exceed this fraction of that threshold the other way (no "
                       "wrong-sign cue; see set_felt_sign_bounds); 0: no such bound"),
      number_parameter("false_cue_weight", 0.0, 0.0, 1e6, "-",
                       "false specific-force cues as a cost: at every false_cue_interval_s of the horizon, the "
                       "platform's felt f̂x (f̂y, f̂z) beyond false_cue_fraction × its threshold where the car's felt "
                       "f̂ is under the threshold (either side) or perceived the other way (that side) costs "
                       "this × (e/τ + (e/τ)²), e the excess, τ the threshold (one slack variable per step and "
                       "axis); 0: no such cost"),
      number_parameter("false_cue_fraction", 0.9, 0.0, 10.0, "-",
                       "with false_cue_weight > 0: the dead band of the false-cue cost as a fraction of the "
                       "otolith threshold"),
      vector_parameter("false_cue_margin", {0.0, 0.0, 0.0}, 0.0, 10.0, "-",
                       "with false_cue_weight > 0: the car's predicted felt f̂x (f̂y, f̂z) counts as perceived (no "
                       "false-cue cost on its side) only beyond (1 + this) × its threshold: a cue predicted just "
                       "over the threshold may not be perceived (the prediction's error, the platform's lag)",
                       {"x", "y", "z"}),
      vector_parameter("false_cue_axis_weights", {1.0, 1.0, 1.0}, 0.0, 1e6, "-",
                       "with false_cue_weight > 0: the false-cue cost's weight on each axis is false_cue_weight "
                       "× this",
                       {"x", "y", "z"}),
      vector_parameter("head_offset_m", {0.0, 0.0, 0.0}, -5.0, 5.0, "m",
                       "the simulator driver's head vs the platform origin, body axes, in the plant: the "
                       "otoliths feel the tangential ω̇ × r as the evaluator does at "
                       "platform.simulator_head_offset_m (set them alike); 0: the thesis' plant, felt at the origin",
                       {"x", "y", "z"}),
      number_parameter("false_cue_interval_s", 0.1, 0.001, 10.0, "s",
                       "with false_cue_weight > 0: the false-cue cost at every step of the prediction horizon "
                       "whose time from now is a multiple of this (rounded to whole MPC steps, at least one)"),
      number_parameter("leg_constraint_interval_s", 0.05, 0.001, 1.0, "s",
                       "workspace actuators or both: the leg rows are set at every constrained step whose time "
                       "from now is a multiple of this (rounded to whole MPC steps, at least one): the thesis "
                       "profile every step, platform-rate every 5th (the legs move smoothly; the margin covers "
                       "between)"),
      choice_parameter("leg_rows", {"violated", "all"},
                       "workspace actuators or both: violated: a leg step's six rows enter the QP only once the "
                       "solution without them would break them (or they bound the last step's solution), and the "
                       "QP is solved again until no leg row is broken: the same optimum as all, with the rows "
                       "that cannot bind left out (see the header); all: every leg row in every QP"),
      number_parameter(
          "rotation_felt_fraction", 0.8, 0.0, 10.0, "-",
          "each move's total roll, pitch and yaw rate is bounded so that, held, the canals feel it "
          "within this fraction of their threshold where the car's felt rate is under it, and between "
          "that fraction the other way and the car's felt rate where the car's is perceived (a linear "
          "canal on the platform's total rate, as the washouts' tilt_felt_rate_fraction); 0: no such bound"),
      number_parameter("rotation_cue_fraction", 0.6, 0.0, 1.0, "-",
                       "with rotation_felt_fraction > 0: where the car's felt rotation is perceived, the platform's "
                       "(predicted, its rate held) may reach this fraction of the car's: a cue rendered a step late "
                       "must not outlast the car's (the braking dive's rebound, the slalom's yaw)"),
      number_parameter("yaw_tilt_leak_deg_s", 0.0, 0.0, 100.0, "deg/s",
                       "each move's yaw rate is bounded so that, at the attitude predicted for the move, its "
                       "share of the body roll and pitch rates (ψ̇ sin θ, ψ̇ sin φ cos θ) stays within this: a yaw "
                       "stopped at its bound while the cab is tilted is then felt in roll and pitch by no more "
                       "than the tilts can take back in the time it stops (see the header); 0: no such bound"),
      number_parameter("braking_constraint_interval_s", 0.05, 0.001, 1.0, "s",
                       "braking_segments' rows every this long over Hc (every step of a 0.05 s profile, "
                       "every 5th of platform-rate)"),
      integer_parameter("braking_segments", 2, 0, 8,
                        "the safety limiter's braking curve in the workspace rows: at each constrained step "
                        "each translation's velocity towards a bound lets it stop before the bound at the "
                        "limiter's braking deceleration (platform.safety_limiter.braking_fraction × a_max), "
                        "the curve replaced by this many secants inside it (one two-sided row each, every "
                        "braking_constraint_interval_s); 0: none "
                        "(the limiter then brakes a plan that meets a bound fast)"),
      number_parameter(
          "workspace_margin", 0.95, 0.1, 1.0, "-",
          "fraction of each displacement and velocity limit used as the MPC's bound (workspace actuators or "
          "both: also of each leg's half stroke, about its middle)"),
      integer_parameter("max_iterations", 200, 1, 100000, "QP iteration cap per solve"),
      number_parameter("time_budget_us", 0.0, 0.0, 1e6, "us",
                       "QP time budget per solve (0: none; a budget makes offline results machine-dependent)"),
      integer_parameter(
          "max_consecutive_failures", 10, 1, 100000,
          "unsolved QPs in a row (each covered by the last plan or braking) before the MPC reports an error"),
  };
  return kSpecs;
}

MpcSettings read_mpc_settings(const cueing::CueingContext& context, const ParameterValues& p) {
  MpcSettings s;
  s.dt = context.sample_time_s;
  // Horizons.
  const std::string& profile = p.choice("profile");
  std::vector<int> blocks;
  if (profile == "thesis") {
    s.ts = 0.05;
    s.hp = 18;
    blocks = {1, 1, 1, 1, 1, 1};
    s.hc = 6;
  } else if (profile == "platform-rate") {
    s.ts = 0.01;
    s.hp = 200;
    blocks = {2, 4, 8, 16, 24, 32, 48, 66};
    s.hc = 200;
  } else {
    s.ts = p.number("sample_time_s");
    s.hp = p.integer("prediction_horizon");
    for (double b : p.vector("move_blocks")) blocks.push_back(static_cast<int>(b));
    s.hc = p.integer("constraint_horizon");
  }
  const double ratio = s.ts / s.dt;
  s.steps_per_mpc = static_cast<int>(std::lround(ratio));
  if (s.steps_per_mpc < 1 || std::abs(ratio - s.steps_per_mpc) > 1e-6)
    throw ParameterError(profile == "custom" ? "sample_time_s" : "profile",
                         (profile == "custom" ? std::string("") : "the " + profile + " profile's ") +
                             "MPC sample time " + short_number(s.ts) +
                             " s must be a whole multiple of the loop period " + short_number(s.dt) +
                             " s (loop.rate_hz " + short_number(1.0 / s.dt) + ")" +
                             (profile == "custom" ? "" : "; use profile custom with a sample_time_s that is"));
  if (s.hc > s.hp) throw ParameterError("constraint_horizon", "must not exceed the prediction horizon");
  s.hu = static_cast<int>(blocks.size());
  s.move_start.assign(blocks.size(), 0);
  int start = 0;
  for (std::size_t j = 0; j < blocks.size(); ++j) {
    if (blocks[j] < 1) throw ParameterError("move_blocks", "every block must be at least one step");
    s.move_start[j] = start;
    start += blocks[j];
  }
  if (s.move_start.back() >= s.hp)
    throw ParameterError("move_blocks", "every move must start within the prediction horizon (Hu ≤ Hp)");
  s.blocks = blocks;
  {
    const std::string& method = p.choice("reference_method");
    s.reference_method =
        method == "preview" ? ReferenceMethod::kPreview : static_cast<ReferenceMethod>(std::stoi(method));
  }
  s.bicycle_stride = std::max(1, static_cast<int>(std::lround(0.05 / s.ts)));
  s.max_consecutive_failures = p.integer("max_consecutive_failures");
  s.standstill_speed = p.number("standstill_speed_m_s");
  {
    const std::vector<double>& v = p.vector("vehicle_model");
    s.bicycle.mass_kg = v[0];
    s.bicycle.yaw_inertia_kg_m2 = v[1];
    s.bicycle.cog_to_front_m = v[2];
    s.bicycle.cog_to_rear_m = v[3];
    s.bicycle.cornering_stiffness_front_n_rad = v[4];
    s.bicycle.cornering_stiffness_rear_n_rad = v[5];
    if (!(v[2] + v[3] >= 0.5 && v[2] + v[3] <= 10.0))
      throw ParameterError("vehicle_model", "the wheelbase (elements 3 + 4) must be within 0.5 .. 10 m");
    if (!(v[0] >= 50.0 && v[0] <= 1e5))
      throw ParameterError("vehicle_model", "the mass must be within 50 .. 100000 kg");
  }

  // Weights.
  const std::string& preset = p.choice("weights_preset");
  const std::vector<double>& qw = preset == "platform"     ? kPlatformQ
                                  : preset == "simulation" ? kSimulationQ
                                                           : p.vector("q_weights");
  const std::vector<double>& sw = preset == "platform"     ? kPlatformS
                                  : preset == "simulation" ? kSimulationS
                                                           : p.vector("s_weights");
  const std::vector<double>& rw = preset == "platform"     ? kPlatformR
                                  : preset == "simulation" ? kSimulationR
                                                           : p.vector("r_weights");
  for (int i = 0; i < kOutputs; ++i) s.q(i) = qw[static_cast<std::size_t>(i)];
  for (int k = 0; k < kInputs; ++k) {
    s.s(k) = sw[static_cast<std::size_t>(k)];
    s.r(k) = rw[static_cast<std::size_t>(k)];
  }
  // At a standstill (docs/design/mpc.md) the angles and positions weigh standstill_washout_gain times more.
  s.q_rest = s.q;
  for (int i : {y::kRoll, y::kPitch, y::kYaw, y::kPx, y::kPy, y::kPz})
    s.q_rest(i) *= p.number("standstill_washout_gain");
  s.terminal_weight = p.number("terminal_weight");

  // Bounds.
  const auto& tilt = p.vector("tilt_rate_limit_deg_s");
  const auto& rot = p.vector("rotation_rate_limit_deg_s");
  const auto& acc = p.vector("acceleration_limit_m_s2");
  s.u_max << rot[0] * kDeg, rot[1] * kDeg, rot[2] * kDeg, acc[0], acc[1], acc[2], tilt[0] * kDeg, tilt[1] * kDeg;
  s.u_min = -s.u_max;
  const double rot_step = p.number("rotation_acceleration_limit_deg_s2") * kDeg * s.ts;
  const double tilt_step = p.number("tilt_acceleration_limit_deg_s2") * kDeg * s.ts;
  const double acc_step = p.number("jerk_limit_m_s3") * s.ts;
  s.du_max << rot_step, rot_step, rot_step, acc_step, acc_step, acc_step, tilt_step, tilt_step;
  for (int axis = 0; axis < 3; ++axis)
    s.canal_threshold(axis) = context.vestibular.canal[static_cast<std::size_t>(axis)].threshold_rad_s;
  for (int axis = 0; axis < 3; ++axis)
    s.otolith_threshold(axis) = context.vestibular.otolith[static_cast<std::size_t>(axis)].threshold_m_s2;
  s.felt_sign_fraction = p.number("felt_sign_fraction");
  for (int axis = 0; axis < 2; ++axis)
    s.felt_sign_lag_steps(axis) = static_cast<int>(
        std::ceil(context.vestibular.otolith[static_cast<std::size_t>(axis)].tau_short_s / s.ts - 1e-9));
  s.false_cue_weight = p.number("false_cue_weight");
  s.false_cue_fraction = p.number("false_cue_fraction");
  for (int axis = 0; axis < 3; ++axis) {
    s.false_cue_margin(axis) = p.vector("false_cue_margin")[static_cast<std::size_t>(axis)];
    s.false_cue_axis_weight(axis) = p.vector("false_cue_axis_weights")[static_cast<std::size_t>(axis)];
    s.head_offset_m(axis) = p.vector("head_offset_m")[static_cast<std::size_t>(axis)];
  }
  s.false_cue_steps.clear();
  if (s.false_cue_weight > 0.0) {
    const int stride = std::max(1, static_cast<int>(std::lround(p.number("false_cue_interval_s") / s.ts)));
    for (int i = stride - 1; i < s.hp; i += stride) s.false_cue_steps.push_back(i);
  }
  {
    // The share of the present deviation from the running mean kept at the start of step i.
    const double tau = p.number("reference_vibration_time_s");
    s.vibration_keep.assign(static_cast<std::size_t>(s.hp), 1.0);
    if (tau > 0.0)
      for (int i = 0; i < s.hp; ++i) s.vibration_keep[static_cast<std::size_t>(i)] = std::exp(-i * s.ts / tau);
    s.mean_gain = 1.0 - std::exp(-s.ts / p.number("reference_mean_time_s"));
    s.vibration_time_s = tau;
    s.mean_gain_dt = 1.0 - std::exp(-s.dt / p.number("reference_mean_time_s"));
  }
  {
    // The prediction sources (docs/design/prediction.md).
    prediction::PredictionSettings& q = s.prediction;
    q.use_preview = p.boolean("use_preview");
    q.use_route = p.boolean("use_route");
    q.use_pedals = p.boolean("use_pedals");
    q.blend_time_s = p.number("predictor_blend_time_s");
    q.preview_max_age_s = p.number("preview_max_age_s");
    q.preview_force_tolerance_m_s2 = p.vector("preview_tolerance")[0];
    q.preview_rate_tolerance_rad_s = p.vector("preview_tolerance")[1] * kDeg;
    const std::vector<double>& pedals = p.vector("pedal_model");
    q.pedals.mass_kg = s.bicycle.mass_kg;
    q.pedals.max_drive_force_n = pedals[0];
    q.pedals.max_drive_power_w = pedals[1];
    q.pedals.max_brake_force_n = pedals[2];
    q.pedals.engine_lag_s = pedals[3];
    q.pedals.brake_lag_s = pedals[4];
    q.pedals.steering_ratio = p.vector("steering_wheel")[0];
    q.pedals.steering_hold_s = p.vector("steering_wheel")[1];
    q.pedals.steering_rate_filter_s = p.number("steering_rate_filter_s");
    if (!(q.pedals.steering_ratio >= 1.0))
      throw ParameterError("steering_wheel", "the steering ratio must be at least 1");
    q.route.force_tolerance_m_s2 = p.vector("route_tolerance")[0];
    q.route.rate_tolerance_rad_s = p.vector("route_tolerance")[1] * kDeg;
    q.route.road_tolerance_m_s2 = p.vector("route_road_tolerance")[0];
    q.route.road_rate_tolerance_rad_s = p.vector("route_road_tolerance")[1] * kDeg;
    q.route.rise_time_s = p.vector("route_confidence_time_s")[0];
    q.route.fall_time_s = p.vector("route_confidence_time_s")[1];
  }
  s.total_rate_limit << s.u_max(u::kRollTiltRate), s.u_max(u::kPitchTiltRate);
  s.rotation_felt_fraction = p.number("rotation_felt_fraction");
  s.rotation_cue_fraction = p.number("rotation_cue_fraction");
  s.yaw_tilt_leak = p.number("yaw_tilt_leak_deg_s") * kDeg;
  // Combined tilt: g(1 − cos r) = fraction · threshold_z (docs/design/mpc.md).
  {
    const double fraction = p.number("vertical_tilt_fraction");
    const double felt = fraction * context.vestibular.otolith[2].threshold_m_s2;
    s.vertical_tilt_radius = fraction > 0.0 ? std::acos(1.0 - felt / kGravity) : 0.0;
  }
  const double margin = p.number("workspace_margin");
  s.workspace_margin = margin;
  const auto& l = context.limits;
  auto dof = [&](Dof d) { return l[d]; };
  s.y_min << margin * dof(Dof::kRoll).position_min, margin * dof(Dof::kPitch).position_min,
      margin * dof(Dof::kYaw).position_min, margin * dof(Dof::kSurge).position_min, -margin * dof(Dof::kSurge).velocity,
      margin * dof(Dof::kSway).position_min, -margin * dof(Dof::kSway).velocity, margin * dof(Dof::kHeave).position_min,
      -margin * dof(Dof::kHeave).velocity;
  s.y_max << margin * dof(Dof::kRoll).position_max, margin * dof(Dof::kPitch).position_max,
      margin * dof(Dof::kYaw).position_max, margin * dof(Dof::kSurge).position_max, margin * dof(Dof::kSurge).velocity,
      margin * dof(Dof::kSway).position_max, margin * dof(Dof::kSway).velocity, margin * dof(Dof::kHeave).position_max,
      margin * dof(Dof::kHeave).velocity;
  // The platform's own rate and acceleration limits must contain the MPC's inputs.
  for (int i = 0; i < 3; ++i) {
    const auto& lr = l.dof[static_cast<std::size_t>(3 + i)];
    const double rate = s.u_max(i) + (i < 2 ? s.u_max(6 + i) : 0.0);
    if (rate > lr.velocity)
      throw ParameterError("rotation_rate_limit_deg_s", "rotation plus tilt rate exceeds the platform's rate limit");
    if (s.u_max(3 + i) > l.dof[static_cast<std::size_t>(i)].acceleration)
      throw ParameterError("acceleration_limit_m_s2", "exceeds the platform's acceleration limit");
  }

  // Recursive feasibility needs the constraint horizon to cover stopping: every input back to zero
  // within its move bounds, then the fastest translation braked to rest at the acceleration bound.
  int stop_steps = 0;
  for (int i = 0; i < kInputs; ++i)
    stop_steps = std::max(stop_steps, static_cast<int>(std::ceil(s.u_max(i) / s.du_max(i) - 1e-9)));
  for (int axis = 0; axis < 3; ++axis)
    stop_steps =
        std::max(stop_steps, static_cast<int>(std::ceil(s.y_max(4 + 2 * axis) / (s.u_max(3 + axis) * s.ts) - 1e-9)));
  if (s.hc < stop_steps)
    throw ParameterError("constraint_horizon", "must cover the " + std::to_string(stop_steps) +
                                                   " steps needed to stop every input (recursive feasibility)");

  s.ramp_ticks =
      std::clamp(static_cast<int>(std::lround(p.number("input_ramp_fraction") * s.steps_per_mpc)), 1, s.steps_per_mpc);
  // The move bounds are the thesis' (limit·Ts per step), but a move ramps in over ramp_ticks·dt and is
  // then held (prediction.hpp), so while it ramps the rotation rates change Ts/(ramp_ticks·dt) times
  // faster than the limit: that peak must stay within the platform's angular acceleration (at Ts
  // 0.02 s with a one-tick ramp, 200 °/s² reaches yaw's 400 and the limiter acts).
  const double ramp_s = s.ramp_ticks * s.dt;
  static const char* const kAxis[] = {"roll", "pitch", "yaw"};
  for (int i = 0; i < 3; ++i) {
    const double peak = (s.du_max(i) + (i < 2 ? s.du_max(6 + i) : 0.0)) / ramp_s;
    const double platform = l.dof[static_cast<std::size_t>(3 + i)].acceleration;
    if (peak > platform + 1e-9)
      throw ParameterError("rotation_acceleration_limit_deg_s2",
                           "a move ramped in over " + short_number(ramp_s) + " s changes the " + kAxis[i] +
                               " rate at " + short_number(peak / kDeg) +
                               " deg/s^2 (rotation plus tilt, the limit times Ts/ramp), beyond the platform's " +
                               short_number(platform / kDeg) + " deg/s^2");
  }
  s.braking_segments = p.integer("braking_segments");
  s.braking_interval_s = p.number("braking_constraint_interval_s");
  s.leg_interval_s = p.number("leg_constraint_interval_s");
  s.leg_rows_all = p.choice("leg_rows") == "all";
  s.max_iterations = p.integer("max_iterations");
  s.time_budget_s = p.number("time_budget_us") * 1e-6;
  return s;
}

}  // namespace otolith::mpc

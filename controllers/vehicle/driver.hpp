// A deterministic model driver: follows a planar path with curvature feedforward plus lookahead
// feedback, and a longitudinal script (target speeds, commanded accelerations, full throttle,
// standstill holds) with a PI speed controller and an acceleration controller.
//
// Path following in the structure of Kritayakirana & Gerdes, "Autonomous vehicle control at the
// limits of handling", Int. J. Vehicle Autonomous Systems 10(4), 2012: a feedforward from the
// previewed path curvature, here through an internal linear single-track model inverted for the
// lateral acceleration v²κ (this car's soft tires make its lateral response lag by ~0.4 s, which
// a static δ = (L + K v²) κ feedforward cannot follow), plus feedback on lateral and course-angle
// error with the linearised pure-pursuit gains 2/L_d², 2/L_d (damping ratio 0.71 in distance)
// through the steady-state characteristic δ = (L + K v²) κ.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <random>
#include <vector>

#include "controllers/vehicle/single_track_model.hpp"

namespace otolith::vehicle {

/// One point of a path. Curvature > 0 turns right (frames as in single_track_model.hpp).
struct PathPoint {
  double s_m = 0.0;  ///< arc length from the start
  double x_m = 0.0;
  double y_m = 0.0;
  double heading_rad = 0.0;  ///< continuous
  double curvature_per_m = 0.0;
};

/// Where a point lies relative to the path.
struct PathProjection {
  double s_m = 0.0;
  double lateral_offset_m = 0.0;  ///< > 0 right of the path
  double heading_rad = 0.0;       ///< path heading at s
  std::size_t index = 0;          ///< segment index, the hint for the next projection
};

/// A planar reference path built from primitives, stored as a dense polyline (about 0.1 m).
/// Beyond its end it continues straight along the last heading.
class Path {
 public:
  explicit Path(double x_m = 0.0, double y_m = 0.0, double heading_rad = 0.0);

  Path& straight(double length_m);
  /// Clothoid in, constant radius, clothoid out; `angle_rad` > 0 right, < 0 left (total heading
  /// change). Throws std::invalid_argument if the transitions alone exceed the angle.
  Path& turn(double radius_m, double angle_rad, double transition_m);
  /// Lateral shift along the current heading: the path point at distance ξ in [0, length] along
  /// the current tangent is offset by `offset_m(ξ)` to the right. The offset must have zero slope
  /// at both ends so the path stays C1.
  Path& lateral_shift(double length_m, const std::function<double(double)>& offset_m);
  /// Single lane change to the right (offset > 0) or left (< 0) along a cycloid
  /// o(ξ) = A (u − sin(2πu)/(2π)), u = ξ/length: zero slope and zero curvature at both ends.
  Path& lane_change(double offset_m, double length_m);

  PathPoint at(double s_m) const;
  /// Nearest point, searched from `hint` (the previous projection's index) within ±window.
  PathProjection project(double x_m, double y_m, std::size_t hint) const;
  double length_m() const { return points_.back().s_m; }
  const std::vector<PathPoint>& points() const { return points_; }

 private:
  void curvature_segment(double length_m, double curvature_start, double curvature_end);
  std::vector<PathPoint> points_;
};

/// How a longitudinal phase drives the car.
enum class LongitudinalMode {
  kHold,          ///< brake held at the standstill holding force
  kSpeed,         ///< track `target` [m/s], reference ramped at `ramp_m_s2`
  kAcceleration,  ///< track commanded a_x = `target` [m/s^2]; braking ends at standstill
  kFullThrottle,  ///< maximum drive force
};

/// When a phase begins (phases run in order; each waits for its own trigger).
enum class PhaseTrigger {
  kTime,        ///< t >= value [s]
  kDistance,    ///< path arc length >= value [m]
  kStoppedFor,  ///< the car has been at standstill for value [s]
};

struct LongitudinalPhase {
  PhaseTrigger trigger = PhaseTrigger::kTime;
  double trigger_value = 0.0;
  LongitudinalMode mode = LongitudinalMode::kHold;
  double target = 0.0;     ///< [m/s] for kSpeed, [m/s^2] for kAcceleration
  double ramp_m_s2 = 2.0;  ///< kSpeed: bound on |dv_ref/dt|
};

struct DriverParams {
  double preview_time_s = 0.35;           ///< feedforward preview, covers the smoothing delay
  double feedforward_smoothing_s = 0.15;  ///< time constant of each of two demand lags
  double lookahead_time_s = 1.0;          ///< feedback lookahead L_d = max(min, v·t)
  double min_lookahead_m = 6.0;
  double max_steering_rad = 0.6;         ///< road-wheel angle
  double max_steering_rate_rad_s = 0.6;  ///< road-wheel angle rate
  double speed_gain_per_s = 0.8;         ///< a = k_p (v_ref − v) + k_i ∫(v_ref − v)
  double speed_integral_gain_per_s2 = 0.1;
  double accel_integral_gain_per_s = 2.0;  ///< on (a_cmd − a_measured)
  double max_drive_accel_g = 0.45;         ///< drive force bound at low speed, × m g
  double max_drive_power_w = 200e3;        ///< drive force bound P/v at speed
  double max_brake_accel_g = 0.9;          ///< × m g
  double hold_brake_accel_g = 0.3;         ///< standstill holding brake, × m g
  double force_rate_g_per_s = 4.0;         ///< pedal rate bound on the net force, × m g per s
  double standstill_speed_m_s = 0.05;
  // Another driver on the same route (route-memory tests, scenarios.hpp DriverVariation):
  double reaction_delay_s = 0.0;    ///< a phase begins this long after its trigger
  double steering_noise_rad = 0.0;  ///< RMS of a 1 Hz low-passed noise on the road-wheel angle
  std::uint64_t noise_seed = 1;
};

/// What the driver sees of the car.
struct DriverObservation {
  double t_s = 0.0;
  double x_m = 0.0;
  double y_m = 0.0;
  double yaw_rad = 0.0;
  double vx_m_s = 0.0;
  double vy_m_s = 0.0;
  double accel_x_m_s2 = 0.0;  ///< measured longitudinal acceleration (previous sample)
};

DriverObservation observe(const VehicleState& state, double t_s, double accel_x_m_s2);

class Driver {
 public:
  /// `phases` must be non-empty; the first is active from the start whatever its trigger.
  Driver(Path path, std::vector<LongitudinalPhase> phases, const VehicleParams& vehicle,
         const DriverParams& params = {});

  /// Settles the pedal and steering for a car already moving along the path at steady speed, so
  /// a scenario can start "at speed" without a start-up transient.
  void initialize(const DriverObservation& observation);

  /// Controls for the next sample period of length dt_s.
  VehicleInputs update(const DriverObservation& observation, double dt_s);

  double path_distance_m() const { return projection_.s_m; }
  double lateral_error_m() const { return projection_.lateral_offset_m; }
  double speed_reference_m_s() const { return speed_reference_; }
  std::size_t phase_index() const { return phase_; }
  const Path& path() const { return path_; }

  /// Largest drive force at speed v: min(a_max m g, P/v) [N].
  double max_drive_force_n(double speed_m_s) const;

 private:
  double desired_steering(const DriverObservation& observation, double dt_s);
  double feedforward_steering(double lateral_accel_m_s2, double speed_m_s, double dt_s);
  double desired_net_force(const DriverObservation& observation, double dt_s);
  void advance_phase(const DriverObservation& observation, double dt_s);
  void enter_phase(std::size_t index, const DriverObservation& observation);

  Path path_;
  std::vector<LongitudinalPhase> phases_;
  VehicleParams vehicle_;
  DriverParams params_;
  double understeer_ = 0.0;
  PathProjection projection_;
  std::size_t phase_ = 0;
  double steering_ = 0.0;         ///< last command [rad]
  double model_vy_ = 0.0;         ///< internal linear model for the feedforward [m/s]
  double model_r_ = 0.0;          ///< [rad/s]
  double demand_lag1_ = 0.0;      ///< smoothed lateral-acceleration demand, stage 1 [m/s^2]
  double demand_lag2_ = 0.0;      ///< stage 2
  double net_force_ = 0.0;        ///< last command, drive > 0, brake < 0 [N]
  double speed_reference_ = 0.0;  ///< ramped v_ref [m/s]
  double speed_integral_ = 0.0;   ///< ∫(v_ref − v) dt [m]
  double accel_integral_ = 0.0;   ///< ∫(a_cmd − a) dt [m/s]
  double stopped_time_ = 0.0;     ///< time continuously at standstill [s]
  bool rate_limited_ = false;     ///< the last pedal command hit the rate limit
  bool started_ = false;
  double triggered_for_ = -1.0;  ///< time since the next phase's trigger fired (reaction_delay_s), −1: not yet
  std::mt19937_64 noise_generator_;
  double noise_ = 0.0;  ///< the steering noise now [rad]
};

}  // namespace otolith::vehicle

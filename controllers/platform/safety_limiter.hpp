// The final safety limiter: every command passes through it before it leaves the server.
//
// The command is the integral of an acceleration that is chosen to track the requested trajectory
// and then bounded so that, per DOF, |a| ≤ a_max, |v| ≤ v_max and the position can always be
// stopped inside [p_min, p_max] with a braking deceleration of `braking_fraction`·a_max. Position
// and velocity are therefore continuous (no steps), whatever is requested, NaN included.
//
// With the hexapod's legs enforced (workspace actuators or both, docs/design/kinematics.md), the
// same holds per leg: every output's six leg lengths, rates and accelerations (exact kinematics)
// are within the stroke, speed and acceleration limits, and every leg can still stop inside its
// stroke at braking_fraction of its acceleration limit.
//
// Under `actuators` the limiter acts in leg space (six legs, six DOF: the legs are independent
// coordinates of a fully actuated rig): the per-DOF law above runs on each leg, tracking the
// request's legs, and the legs are integrated exactly; the pose follows by forward kinematics
// (Newton, warm-started) and the DOF rates by q̇ = J⁻¹·l̇, q̈ = J⁻¹·(l̈ − J̇q̇). Its fallback, every leg
// braking at a_max inside the same interval, keeps every leg bound by construction. A tracking
// step is refused (the fallback taken) if it leaves the sanity box outwards (angles ±60°, away from
// the Euler angles' singularity) or makes a poorly conditioned J worse; if even the fallback's
// forward kinematics fails, the limiter brakes per DOF and the engine's leg check decides.
//
// Under `both` the box-limited DOF acceleration is tried first; if its next state breaks a leg
// bound it is scaled (bisection) towards a fallback that runs the per-DOF braking law on each leg
// and maps the leg accelerations back through J⁻¹.
#pragma once

#include <vector>

#include "controllers/core/types.hpp"
#include "controllers/kinematics/hexapod.hpp"
#include "controllers/platform/workspace.hpp"

namespace otolith::platform {

/// The reciprocal condition (1-norm estimate, Eigen's PartialPivLU::rcond) of J below which the
/// leg-space limiter of `workspace: actuators` refuses a tracking step that makes it worse (the
/// default rig: 0.046 at neutral).
inline constexpr double kLegSpaceMinRcond = 2e-2;

struct SafetyLimiterSettings {
  double braking_fraction = 0.25;          ///< share of a_max reserved for stopping before a bound
  double tracking_frequency_rad_s = 15.0;  ///< bandwidth of the correction towards the request
};

class SafetyLimiter {
 public:
  /// `mode` kBox is the per-DOF limiter alone (the legs are not looked at); kActuators the legs
  /// (and sanity_box(limits)); kBoth the box and then the legs.
  SafetyLimiter(const WorkspaceLimits& limits, double sample_time_s, SafetyLimiterSettings settings = {},
                WorkspaceMode mode = WorkspaceMode::kBox,
                const kinematics::HexapodGeometry& hexapod = kinematics::default_hexapod());

  /// Starts from `state` (clamped into the limits). Typically the neutral pose.
  void reset(const PlatformState& state = {});

  /// Limits the requested state for the end of this step. Real-time safe. The output is finite,
  /// inside the limits and velocity-continuous for every request, finite or not: each requested
  /// value is first saturated to a generous finite box around the limits (acting() then reports
  /// it), a request with any NaN/inf is replaced by braking to rest.
  const PlatformState& step(const PlatformState& requested);

  const PlatformState& state() const { return state_; }
  /// Whether any bound changed the request in the last step (or it was not finite).
  bool acting() const { return acting_; }
  bool request_was_finite() const { return request_finite_; }
  const WorkspaceLimits& limits() const { return limits_; }
  WorkspaceMode mode() const { return mode_; }
  const kinematics::HexapodGeometry& hexapod() const { return hexapod_; }
  /// Legs of the last output (valid in every mode).
  const kinematics::LegState& legs() const { return legs_; }
  double sample_time() const { return dt_; }

 private:
  // Requests are clamped to [min − pose, max + pose], ±velocity, ±acceleration (per DOF).
  struct RequestBound {
    double pose = 0.0, velocity = 0.0, acceleration = 0.0;
  };
  static constexpr double kRequestMargin = 1e3;    ///< request box: 1000× the span (and rates)
  static constexpr double kMaxTrackingStep = 0.5;  ///< w·dt at most

  // Internal leg bounds, a little inside the actuator's: the published command is the DOF
  // integral, whose legs differ from the per-leg law by higher-order terms.
  static constexpr double kLengthMarginM = 1e-3;
  static constexpr double kRateMargin = 0.02;
  static constexpr int kBisections = 12;
  // Leg space (actuators): forward kinematics' iterations, tolerance and continuation step; the
  // reciprocal condition (1-norm estimate, PartialPivLU::rcond) below which a tracking step may
  // not go further (kLegSpaceMinRcond) and below which even braking is not mapped back; the
  // largest angle reset() accepts.
  static constexpr int kFkIterations = 20;
  static constexpr double kFkStepM = 0.02;  ///< continuation: leg travel per Newton solve at most
  static constexpr int kFkMaxSteps = 12;
  static constexpr double kFkToleranceM = 1e-11;
  static constexpr double kMinRcond = kLegSpaceMinRcond;
  static constexpr int kLegBisections = 8;
  static constexpr double kMinFallbackRcond = 1e-8;
  static constexpr double kMaxResetAngle = 1.3;  ///< [rad], 74.5°: 60° and any braking overshoot

  struct LegBounds {
    double min_length, max_length, velocity, acceleration, braking;
  };
  LegBounds leg_bounds() const;
  /// Under actuators: the state after a step with leg accelerations `a` (the legs integrated, the
  /// pose by forward kinematics). False if it cannot be mapped back, or fails the guard (only
  /// checked with `max_velocity_step`, the bound on each DOF's velocity change).
  /// Forward kinematics from (`pose`, its `lengths`) to `target` lengths, following one branch.
  bool follow_legs(const kinematics::Vec6& pose, const kinematics::Vec6& lengths, const kinematics::Vec6& target,
                   kinematics::ForwardResult& out) const;
  bool leg_space_candidate(const kinematics::Vec6& a, const kinematics::Vec6* max_velocity_step, PlatformState& out,
                           kinematics::LegState& legs_out, double& rcond_out) const;
  const PlatformState& step_actuators(const PlatformState& requested);

  /// The leg state after a step with DOF acceleration `a`, and whether it keeps every leg bound.
  bool legs_feasible(const kinematics::Vec6& a, kinematics::LegState& legs_out) const;
  /// Per leg, today's braking law (bring the leg to rest, bounded by speed, braking curve and
  /// stroke), mapped to a DOF acceleration.
  kinematics::Vec6 leg_fallback() const;
  void integrate(const kinematics::Vec6& a, PlatformState& out) const;

  WorkspaceLimits limits_;
  WorkspaceLimits dof_limits_;  ///< what the per-DOF law enforces: limits_, or sanity_box(limits_)
  double dt_;
  WorkspaceMode mode_;
  kinematics::HexapodGeometry hexapod_;
  kinematics::LegState legs_;
  kinematics::LegState leg_state_;  ///< actuators: the integrated legs the leg law runs on
  double rcond_ = 1.0;              ///< actuators: PartialPivLU::rcond of J at the current pose
  kinematics::Vec6 dof_reach_;      ///< actuators, this step: Σ_j |J⁻¹_ij| at the current pose
  SafetyLimiterSettings settings_;
  double tracking_w_ = 0.0;
  double rate_margin_ = kRateMargin;
  std::array<RequestBound, kDofCount> request_bound_{};
  PlatformState state_;
  bool acting_ = false;
  bool request_finite_ = true;
};

/// The hard checks the engine applies to the limiter's output every tick: finite, inside the limits,
/// and velocity continuous (|Δv| ≤ a_max·dt against the previous command). Empty when valid.
std::optional<LimitExcess> check_command(const PlatformState& command, const PlatformState& previous,
                                         const WorkspaceLimits& limits, double sample_time_s);

/// The limiter's braking curve v = √(2·b·d), d the distance to a bound and b the braking
/// deceleration (braking_fraction·a_max), up to v_max, for planners that must stay inside it (the
/// MPC, the oracle) as linear rows: `segments` secants between d_i = d_stop·(i/m)² and d_(i+1),
/// v_i = v_max·i/m, d_stop = v_max²/(2b). Every (d, v) with v ≤ v_i + slope_i·(d − d_i) for all i
/// and v ≤ v_max is inside the curve (secants of a concave curve lie under it); at the nodes they
/// touch it. Throws std::invalid_argument unless v_max > 0, b > 0 and segments ≥ 1.
struct BrakingSecant {
  double d0 = 0.0, v0 = 0.0, slope = 0.0;
};
std::vector<BrakingSecant> braking_secants(double v_max, double braking_deceleration, int segments);

/// Under workspace actuators the per-DOF law still runs, on a wide box: translations ±5 m (the legs
/// bind first), roll/pitch/yaw ±60° (away from the Euler angles' singularity at pitch ±90°, where
/// J⁻¹ would turn bounded leg accelerations into unbounded Euler accelerations), and 4× the rates
/// and accelerations of `box`. It keeps the DOF velocity free of steps where the legs alone could
/// not.
WorkspaceLimits sanity_box(const WorkspaceLimits& box);

/// Throws std::invalid_argument when the leg-space limiter cannot run on `hexapod` (valid as a
/// geometry): J at neutral conditioned worse than 2·kLegSpaceMinRcond, which would leave the
/// platform almost no room before its guard refuses every step away from neutral.
void validate_leg_space(const kinematics::HexapodGeometry& hexapod);

/// Which leg bound a command breaks.
struct LegExcess {
  std::size_t leg;  ///< 0-based
  LimitKind kind;   ///< kAcceleration also for a leg-velocity step beyond a_max·dt
  double value, limit;
  std::string describe() const;
};
/// The leg checks the engine applies under workspace actuators/both: the legs of `command` within
/// stroke, speed and acceleration (relative `tolerance`), and each leg velocity continuous against
/// `previous` (|Δl̇| ≤ a_max·dt). Empty when valid.
std::optional<LegExcess> check_leg_command(const PlatformState& command, const PlatformState& previous,
                                           const kinematics::HexapodGeometry& hexapod, double sample_time_s,
                                           double tolerance = 1e-9);

/// Smooth return to the neutral pose (PARKING): per DOF a critically damped approach with its
/// speed and acceleration capped (rotation speed below the canal thresholds, so it is not felt).
struct NeutralReturnSettings {
  double translation_speed_m_s = 0.05;
  double rotation_speed_rad_s = 0.045;  ///< 2.6°/s, under every canal threshold [T Table 3.1]
  double translation_acceleration_m_s2 = 0.3;
  double rotation_acceleration_rad_s2 = 0.1;  // 5.7°/s²
  double gain_1_s = 1.0;                      ///< position → velocity gain; velocity loop is 4×
};

/// One step of the neutral-return trajectory from `current`, sample time dt.
PlatformState neutral_return_step(const PlatformState& current, double dt, const NeutralReturnSettings& settings);

/// True when the state is at neutral within the tolerances (then it may be snapped to zero).
bool is_neutral(const PlatformState& state, double position_tolerance = 1e-4, double velocity_tolerance = 1e-4);

}  // namespace otolith::platform

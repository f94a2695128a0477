// The final safety limiter: every command passes through it before it leaves the server.
//
// The command is the integral of an acceleration that is chosen to track the requested trajectory
// and then bounded so that, per DOF, |a| ≤ a_max, |v| ≤ v_max and the position can always be
// stopped inside [p_min, p_max] with a braking deceleration of `braking_fraction`·a_max. Position
// and velocity are therefore continuous (no steps), whatever is requested, NaN included.
#pragma once

#include "controllers/core/types.hpp"
#include "controllers/platform/workspace.hpp"

namespace otolith::platform {

struct SafetyLimiterSettings {
  double braking_fraction = 0.25;         ///< share of a_max reserved for stopping before a bound
  double tracking_frequency_rad_s = 15.0; ///< bandwidth of the correction towards the request
};

class SafetyLimiter {
 public:
  SafetyLimiter(const WorkspaceLimits& limits, double sample_time_s,
                SafetyLimiterSettings settings = {});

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
  double sample_time() const { return dt_; }

 private:
  // Requests are clamped to [min − pose, max + pose], ±velocity, ±acceleration (per DOF).
  struct RequestBound {
    double pose = 0.0, velocity = 0.0, acceleration = 0.0;
  };
  static constexpr double kRequestMargin = 1e3;   ///< request box: 1000× the span (and rates)
  static constexpr double kMaxTrackingStep = 0.5; ///< w·dt at most

  WorkspaceLimits limits_;
  double dt_;
  SafetyLimiterSettings settings_;
  double tracking_w_ = 0.0;
  std::array<RequestBound, kDofCount> request_bound_{};
  PlatformState state_;
  bool acting_ = false;
  bool request_finite_ = true;
};

/// The hard checks the engine applies to the limiter's output every tick: finite, inside the limits,
/// and velocity continuous (|Δv| ≤ a_max·dt against the previous command). Empty when valid.
std::optional<LimitExcess> check_command(const PlatformState& command, const PlatformState& previous,
                                         const WorkspaceLimits& limits, double sample_time_s);

/// Smooth return to the neutral pose (PARKING): per DOF a critically damped approach with its
/// speed and acceleration capped (rotation speed below the canal thresholds, so it is not felt).
struct NeutralReturnSettings {
  double translation_speed_m_s = 0.05;
  double rotation_speed_rad_s = 0.045;       ///< 2.6°/s, under every canal threshold [T Table 3.1]
  double translation_acceleration_m_s2 = 0.3;
  double rotation_acceleration_rad_s2 = 0.1;  // 5.7°/s²
  double gain_1_s = 1.0;                     ///< position → velocity gain; velocity loop is 4×
};

/// One step of the neutral-return trajectory from `current`, sample time dt.
PlatformState neutral_return_step(const PlatformState& current, double dt,
                                  const NeutralReturnSettings& settings);

/// True when the state is at neutral within the tolerances (then it may be snapped to zero).
bool is_neutral(const PlatformState& state, double position_tolerance = 1e-4,
                double velocity_tolerance = 1e-4);

}  // namespace otolith::platform

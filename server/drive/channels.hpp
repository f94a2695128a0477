// What `otolith drive` moves: six channels, either the six legs (lengths [m]) or the platform's six
// degrees of freedom (x y z [m], roll pitch yaw [rad]) for controllers that take a pose, and how a
// channel's value becomes the number a controller takes.
#pragma once

#include <array>
#include <cmath>
#include <cstddef>

namespace otolith::server::drive {

inline constexpr std::size_t kChannels = 6;
using Values = std::array<double, kChannels>;

/// Legs: ActuatorCommand.length; pose: PlatformCommand.position and .euler.
enum class ChannelSpace { kLegs, kPose };

/// One channel's physical bounds [m or rad, /s, /s²]: what the server's command never leaves
/// (the actuator's stroke or the platform's box), and the two rest positions.
struct ChannelLimits {
  double min = 0.0, max = 0.0;  ///< the command's range
  double velocity = 0.0;        ///< |ẋ| bound
  double acceleration = 0.0;    ///< |ẍ| bound
  double neutral = 0.0;         ///< where the engaged platform rests (the server's neutral)
  double home = 0.0;            ///< where the actuators are before start and go at exit
};
using Limits = std::array<ChannelLimits, kChannels>;

/// Channel value x [m or rad] → controller units: value = offset + sign · scale · (x − reference),
/// reference = the leg's fully retracted length (legs) or 0 (pose). `range` is what may be sent.
struct ChannelScaling {
  double offset = 0.0;
  double scale = 1.0;                       ///< controller units per metre (or per radian), > 0
  double sign = 1.0;                        ///< +1 or −1: the controller's value falls as the leg extends
  double reference = 0.0;                   ///< [m or rad]
  double range_min = 0.0, range_max = 0.0;  ///< controller units

  double to_controller(double x) const { return offset + sign * scale * (x - reference); }
  double from_controller(double value) const { return reference + (value - offset) / (sign * scale); }
  /// The value sent: inside the range whatever x is; `fallback` (the last value sent) for NaN.
  double clamped(double x, double fallback) const {
    const double v = to_controller(x);
    if (!std::isfinite(v)) return fallback;
    return v < range_min ? range_min : (v > range_max ? range_max : v);
  }
};
using Scaling = std::array<ChannelScaling, kChannels>;

}  // namespace otolith::server::drive

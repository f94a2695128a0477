// The motion platform's workspace [T Tables 2.1, 2.2], docs/design/kinematics.md#the-workspace-box,
// and the check that names the limit a command exceeds.
#pragma once

#include <array>
#include <optional>
#include <string>

#include "controllers/core/types.hpp"

namespace otolith::platform {

/// Limits of one degree of freedom, in SI (m or rad, and their derivatives).
struct DofLimits {
  double position_min;  ///< [m] or [rad]
  double position_max;  ///< [m] or [rad]
  double velocity;      ///< symmetric bound [m/s] or [rad/s]
  double acceleration;  ///< symmetric bound [m/s^2] or [rad/s^2]
};

struct WorkspaceLimits {
  std::array<DofLimits, kDofCount> dof;  ///< indexed by Dof
  const DofLimits& operator[](Dof d) const { return dof[static_cast<std::size_t>(d)]; }
  DofLimits& operator[](Dof d) { return dof[static_cast<std::size_t>(d)]; }
};

/// Which set the safety limiter (and the MPC) enforce (platform.workspace,
/// docs/design/kinematics.md#which-set-is-enforced): the per-DOF box, the hexapod's legs (stroke,
/// speed, acceleration), or both.
enum class WorkspaceMode : std::uint8_t { kBox, kActuators, kBoth };
const char* workspace_mode_name(WorkspaceMode mode);
inline bool enforces_box(WorkspaceMode m) {
  return m != WorkspaceMode::kActuators;
}
inline bool enforces_legs(WorkspaceMode m) {
  return m != WorkspaceMode::kBox;
}

/// The Chalmers simulator of the thesis [T Tables 2.1, 2.2].
WorkspaceLimits chalmers_workspace();

/// Throws std::invalid_argument naming the DOF and field when the limits are not sensible.
void validate(const WorkspaceLimits& limits);

/// Which derivative a limit is on.
enum class LimitKind : std::uint8_t { kPosition, kVelocity, kAcceleration };

struct LimitExcess {
  Dof dof;
  LimitKind kind;
  double value;                  ///< the commanded value
  double limit;                  ///< the bound it crossed (signed: the max or the min)
  std::string describe() const;  ///< e.g. "pitch velocity 0.61 rad/s exceeds the limit 0.52 rad/s"
};

/// The first limit the state exceeds (by more than `tolerance` of the limit), if any.
std::optional<LimitExcess> check(const PlatformState& state, const WorkspaceLimits& limits, double tolerance = 1e-9);

/// Peak fraction of each limit in use: |q| / limit (for positions, against the bound on its side).
struct Usage {
  std::array<double, kDofCount> position{}, velocity{}, acceleration{};
};
Usage usage(const PlatformState& state, const WorkspaceLimits& limits);

}  // namespace otolith::platform

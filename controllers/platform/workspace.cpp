#include "controllers/platform/workspace.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace otolith::platform {
namespace {
constexpr double kDeg = 3.14159265358979323846 / 180.0;

bool is_rotation(Dof d) {
  return static_cast<std::size_t>(d) >= 3;
}

const char* kind_name(LimitKind k) {
  switch (k) {
    case LimitKind::kPosition:
      return "position";
    case LimitKind::kVelocity:
      return "velocity";
    case LimitKind::kAcceleration:
      return "acceleration";
  }
  return "?";
}

const char* unit(Dof d, LimitKind k) {
  const bool rot = is_rotation(d);
  switch (k) {
    case LimitKind::kPosition:
      return rot ? "rad" : "m";
    case LimitKind::kVelocity:
      return rot ? "rad/s" : "m/s";
    case LimitKind::kAcceleration:
      return rot ? "rad/s^2" : "m/s^2";
  }
  return "";
}
}  // namespace

const char* workspace_mode_name(WorkspaceMode mode) {
  switch (mode) {
    case WorkspaceMode::kBox:
      return "box";
    case WorkspaceMode::kActuators:
      return "actuators";
    case WorkspaceMode::kBoth:
      return "both";
  }
  return "?";
}

WorkspaceLimits chalmers_workspace() {
  WorkspaceLimits w{};
  const double g06 = 0.6 * kGravity;
  w[Dof::kSurge] = {-0.18, 0.18, 0.3, g06};
  w[Dof::kSway] = {-0.27, 0.27, 0.5, g06};
  w[Dof::kHeave] = {-0.26, 0.26, 0.25, g06};
  w[Dof::kRoll] = {-22 * kDeg, 22 * kDeg, 30 * kDeg, 500 * kDeg};
  w[Dof::kPitch] = {-23 * kDeg, 25 * kDeg, 30 * kDeg, 500 * kDeg};
  w[Dof::kYaw] = {-23 * kDeg, 23 * kDeg, 40 * kDeg, 400 * kDeg};
  return w;
}

void validate(const WorkspaceLimits& limits) {
  for (std::size_t i = 0; i < kDofCount; ++i) {
    const DofLimits& l = limits.dof[i];
    const std::string dof = kDofNames[i];
    auto finite = [](double v) { return std::isfinite(v); };
    if (!finite(l.position_min) || !finite(l.position_max) || !(l.position_min < 0.0) || !(l.position_max > 0.0))
      throw std::invalid_argument(dof + ": position limits must be finite with min < 0 < max");
    if (!finite(l.velocity) || !(l.velocity > 0.0))
      throw std::invalid_argument(dof + ": velocity limit must be finite and > 0");
    if (!finite(l.acceleration) || !(l.acceleration > 0.0))
      throw std::invalid_argument(dof + ": acceleration limit must be finite and > 0");
  }
}

std::string LimitExcess::describe() const {
  std::ostringstream s;
  s << kDofNames[static_cast<std::size_t>(dof)] << ' ' << kind_name(kind) << ' ' << value << ' ' << unit(dof, kind)
    << " exceeds the limit " << limit << ' ' << unit(dof, kind);
  return s.str();
}

std::optional<LimitExcess> check(const PlatformState& state, const WorkspaceLimits& limits, double tolerance) {
  for (std::size_t i = 0; i < kDofCount; ++i) {
    const auto d = static_cast<Dof>(i);
    const auto ei = static_cast<Eigen::Index>(i);
    const DofLimits& l = limits.dof[i];
    const double p = state.pose(ei), v = state.velocity(ei), a = state.acceleration(ei);
    if (!std::isfinite(p) || p > l.position_max * (1 + tolerance))
      return LimitExcess{d, LimitKind::kPosition, p, l.position_max};
    if (p < l.position_min * (1 + tolerance)) return LimitExcess{d, LimitKind::kPosition, p, l.position_min};
    if (!std::isfinite(v) || std::abs(v) > l.velocity * (1 + tolerance))
      return LimitExcess{d, LimitKind::kVelocity, v, std::copysign(l.velocity, v)};
    if (!std::isfinite(a) || std::abs(a) > l.acceleration * (1 + tolerance))
      return LimitExcess{d, LimitKind::kAcceleration, a, std::copysign(l.acceleration, a)};
  }
  return std::nullopt;
}

Usage usage(const PlatformState& state, const WorkspaceLimits& limits) {
  Usage u;
  for (std::size_t i = 0; i < kDofCount; ++i) {
    const auto ei = static_cast<Eigen::Index>(i);
    const DofLimits& l = limits.dof[i];
    const double p = state.pose(ei);
    u.position[i] = p >= 0 ? p / l.position_max : p / l.position_min;
    u.velocity[i] = std::abs(state.velocity(ei)) / l.velocity;
    u.acceleration[i] = std::abs(state.acceleration(ei)) / l.acceleration;
  }
  return u;
}

}  // namespace otolith::platform

// Frames of ROS 2 (REP-103) and ours, and the conversion between them.
//
// REP-103: body x forward, y left, z up (FLU); world x east, y north, z up (ENU); an accelerometer
// at rest reads +9.81 m/s² along +z (it measures specific force, the reaction to gravity).
// Ours (docs/design/frames.md, controllers/frames): body x forward, y right, z down;
// the inertial frame x forward, y right, z down; at rest f = (0, 0, −g).
//
// The two are related by C = diag(1, −1, −1), a rotation of π about x (its own inverse):
//   vectors (specific force, angular velocity, velocity, position):  v_ours = C·v_ros
//   rotations (body → world):  R_ours = C·R_ros·C
// For Euler angles (Z-Y-X: R = Rz(ψ)·Ry(θ)·Rx(φ)) that is φ_ours = φ_ros, θ_ours = −θ_ros,
// ψ_ours = −ψ_ros: nose up is −pitch in REP-103 and +pitch here, a right turn −yaw there and +yaw
// here. Our yaw is measured from the world's x axis with ENU's x (east) taken as our x; only rates
// and changes of yaw matter to the cueing.
#pragma once

#include <array>

#include "controllers/core/types.hpp"

namespace otolith::server::ros2 {

/// v_ours = C·v_ros, C = diag(1, −1, −1) (also the inverse map).
inline Vec3 rep103_to_ours(const Vec3& v) {
  return {v.x(), -v.y(), -v.z()};
}
inline Vec3 ours_to_rep103(const Vec3& v) {
  return {v.x(), -v.y(), -v.z()};
}

/// Our Euler angles (roll, pitch, yaw) from a REP-103 orientation (x, y, z, w; body → world),
/// normalised first.
Vec3 euler_from_rep103_quaternion(const std::array<double, 4>& xyzw);

/// The REP-103 orientation (x, y, z, w; body → world) of our Euler angles.
std::array<double, 4> rep103_quaternion_from_euler(const Vec3& euler);

}  // namespace otolith::server::ros2

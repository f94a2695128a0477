#include "server/dds/ros2/ros2_frames.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

namespace otolith::server::ros2 {
namespace {
const Eigen::Matrix3d kC = Eigen::Vector3d(1.0, -1.0, -1.0).asDiagonal();
}

Vec3 euler_from_rep103_quaternion(const std::array<double, 4>& q) {
  const Eigen::Quaterniond ros(q[3], q[0], q[1], q[2]);
  const Eigen::Matrix3d r = kC * ros.normalized().toRotationMatrix() * kC;  // body → world, ours
  // R = Rz(ψ)·Ry(θ)·Rx(φ) = Lᵀ (L of controllers/frames, inertial → body).
  const double roll = std::atan2(r(2, 1), r(2, 2));
  const double pitch = std::asin(std::clamp(-r(2, 0), -1.0, 1.0));
  const double yaw = std::atan2(r(1, 0), r(0, 0));
  return {roll, pitch, yaw};
}

std::array<double, 4> rep103_quaternion_from_euler(const Vec3& e) {
  const Eigen::Matrix3d ours =
      (Eigen::AngleAxisd(e.z(), Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(e.y(), Eigen::Vector3d::UnitY()) *
       Eigen::AngleAxisd(e.x(), Eigen::Vector3d::UnitX()))
          .toRotationMatrix();
  Eigen::Quaterniond q(kC * ours * kC);
  if (q.w() < 0) q.coeffs() = -q.coeffs();  // one of the two: w ≥ 0
  return {q.x(), q.y(), q.z(), q.w()};
}

}  // namespace otolith::server::ros2

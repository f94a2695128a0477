#include "controllers/frames/frames.hpp"

#include <cmath>

namespace otolith::frames {

Mat3 rotation_x(double roll_rad) {
  const double c = std::cos(roll_rad), s = std::sin(roll_rad);
  Mat3 r;
  r << 1, 0, 0,  //
      0, c, s,   //
      0, -s, c;
  return r;
}

Mat3 rotation_y(double pitch_rad) {
  const double c = std::cos(pitch_rad), s = std::sin(pitch_rad);
  Mat3 r;
  r << c, 0, -s,  //
      0, 1, 0,    //
      s, 0, c;
  return r;
}

Mat3 rotation_z(double yaw_rad) {
  const double c = std::cos(yaw_rad), s = std::sin(yaw_rad);
  Mat3 r;
  r << c, s, 0,  //
      -s, c, 0,  //
      0, 0, 1;
  return r;
}

Mat3 inertial_to_body(const Vec3& euler) {
  return rotation_x(euler.x()) * rotation_y(euler.y()) * rotation_z(euler.z());
}

Mat3 euler_rate_to_body_rate(const Vec3& euler) {
  const double cphi = std::cos(euler.x()), sphi = std::sin(euler.x());
  const double cth = std::cos(euler.y()), sth = std::sin(euler.y());
  Mat3 r;
  r << 1, 0, -sth,          //
      0, cphi, sphi * cth,  //
      0, -sphi, cphi * cth;
  return r;
}

Vec3 body_rates(const Vec3& euler, const Vec3& euler_rate) {
  return euler_rate_to_body_rate(euler) * euler_rate;
}

Vec3 euler_rates(const Vec3& euler, const Vec3& body_rate) {
  // Closed-form inverse of R(φ, θ).
  const double cphi = std::cos(euler.x()), sphi = std::sin(euler.x());
  const double cth = std::cos(euler.y()), tth = std::tan(euler.y());
  const double p = body_rate.x(), q = body_rate.y(), r = body_rate.z();
  return {p + (q * sphi + r * cphi) * tth, q * cphi - r * sphi, (q * sphi + r * cphi) / cth};
}

Vec3 body_angular_acceleration(const Vec3& euler, const Vec3& euler_rate, const Vec3& euler_acceleration) {
  const double cphi = std::cos(euler.x()), sphi = std::sin(euler.x());
  const double cth = std::cos(euler.y()), sth = std::sin(euler.y());
  const double dphi = euler_rate.x(), dth = euler_rate.y();
  Mat3 r_dot;                 // dR/dt, element-wise derivative of euler_rate_to_body_rate
  r_dot << 0, 0, -cth * dth,  //
      0, -sphi * dphi, cphi * cth * dphi - sphi * sth * dth,  //
      0, -cphi * dphi, -sphi * cth * dphi - cphi * sth * dth;
  return euler_rate_to_body_rate(euler) * euler_acceleration + r_dot * euler_rate;
}

Vec3 specific_force(const Vec3& inertial_acceleration, const Vec3& euler) {
  const Vec3 gravity(0.0, 0.0, kGravity);
  return inertial_to_body(euler) * (inertial_acceleration - gravity);
}

Vec3 specific_force_small_angle(const Vec3& acceleration, const Vec3& euler) {
  return {acceleration.x() + kGravity * euler.y(), acceleration.y() - kGravity * euler.x(),
          acceleration.z() - kGravity};
}

Vec3 transfer_specific_force(const Vec3& specific_force_ref, const Vec3& angular_velocity,
                             const Vec3& angular_acceleration, const Vec3& offset) {
  return specific_force_ref + angular_acceleration.cross(offset) +
         angular_velocity.cross(angular_velocity.cross(offset));
}

}  // namespace otolith::frames

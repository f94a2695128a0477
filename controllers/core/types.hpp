// Plain value types shared by every part of Otolith. No middleware, no YAML:
// the server converts DDS samples to these at its edge.
#pragma once

#include <Eigen/Dense>
#include <array>
#include <cstdint>

namespace otolith {

using Vec3 = Eigen::Vector3d;

/// Standard gravity [m/s^2]. Inertial z points down, so gravity is (0, 0, +g) in I.
inline constexpr double kGravity = 9.80665;

/// What the driver does (DriverInput, docs/reference/dds.md), ahead of what the car does: the pedals
/// lead the longitudinal force, the steering wheel the lateral one.
struct DriverControls {
  bool valid = false;                 ///< false: not known (no fresh DriverInput)
  double throttle = 0.0;              ///< pedal position 0..1
  double brake = 0.0;                 ///< pedal position 0..1
  double steering_wheel_angle = 0.0;  ///< [rad], > 0 to the right
  double steering_wheel_rate = 0.0;   ///< [rad/s]
};

/// One sample of the vehicle's motion (VehicleState, docs/reference/dds.md), SI units,
/// body axes x forward, y right, z down.
struct VehicleSample {
  double t = 0.0;                            ///< sample time [s]
  Vec3 specific_force{0.0, 0.0, -kGravity};  ///< at the vehicle reference point [m/s^2]
  Vec3 angular_velocity = Vec3::Zero();      ///< body rates p, q, r [rad/s]
  Vec3 angular_acceleration = Vec3::Zero();  ///< [rad/s^2]
  Vec3 euler = Vec3::Zero();                 ///< roll, pitch, yaw [rad]
  Vec3 velocity = Vec3::Zero();              ///< body-axes velocity [m/s]
  double steering_angle = 0.0;               ///< front road-wheel angle [rad]
  double longitudinal_force_front = 0.0;     ///< [N]
  double longitudinal_force_rear = 0.0;      ///< [N]
  DriverControls driver;                     ///< the driver's inputs at t, when known
};

/// The six degrees of freedom of the motion platform, in command order.
enum class Dof : std::uint8_t { kSurge = 0, kSway, kHeave, kRoll, kPitch, kYaw };
inline constexpr std::size_t kDofCount = 6;
inline constexpr std::array<const char*, kDofCount> kDofNames = {"x", "y", "z", "roll", "pitch", "yaw"};

/// Pose and its derivatives of the simulator frame S relative to neutral (PlatformCommand,
/// docs/reference/dds.md). Index i of pose/velocity/acceleration follows Dof: x y z [m], roll pitch
/// yaw [rad].
struct PlatformState {
  using Vec6 = Eigen::Matrix<double, 6, 1>;
  Vec6 pose = Vec6::Zero();          ///< x y z [m], roll pitch yaw [rad]
  Vec6 velocity = Vec6::Zero();      ///< [m/s], Euler rates [rad/s]
  Vec6 acceleration = Vec6::Zero();  ///< [m/s^2], Euler accelerations [rad/s^2]

  Vec3 position() const { return pose.head<3>(); }
  Vec3 euler() const { return pose.tail<3>(); }
  Vec3 linear_velocity() const { return velocity.head<3>(); }
  Vec3 euler_rate() const { return velocity.tail<3>(); }
  Vec3 linear_acceleration() const { return acceleration.head<3>(); }
  Vec3 euler_acceleration() const { return acceleration.tail<3>(); }
  bool all_finite() const { return pose.allFinite() && velocity.allFinite() && acceleration.allFinite(); }
};

}  // namespace otolith

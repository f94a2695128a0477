#include "server/dds/ros2/ros2_input.hpp"

#include <cmath>
#include <limits>

#include "server/dds/ros2/ros2_frames.hpp"

namespace otolith::server::ros2 {
namespace W = otolith_wire;
namespace {
Vec3 vec(const std::array<double, 3>& a) {
  return {a[0], a[1], a[2]};
}
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
}  // namespace

bool stamp_ns(std::int32_t sec, std::uint32_t nanosec, std::int64_t& out) {
  if (nanosec >= 1'000'000'000u) return false;
  out = static_cast<std::int64_t>(sec) * 1'000'000'000 + static_cast<std::int64_t>(nanosec);
  return true;
}

VehicleMessage odometry_message(const W::RosOdometry& odometry, const W::RosSampleOrigin& origin, bool& stamp_ok) {
  VehicleMessage m;
  stamp_ok = stamp_ns(odometry.stamp_sec, odometry.stamp_nanosec, m.stamp_ns);
  m.sequence_number = origin.writer_sequence;
  m.sample.t = static_cast<double>(m.stamp_ns) * 1e-9;
  m.sample.velocity = rep103_to_ours(vec(odometry.linear));
  m.sample.angular_velocity = rep103_to_ours(vec(odometry.angular));
  if (!stamp_ok) m.sample.velocity.x() = kNaN;
  return m;
}

VehicleMessage ImuConverter::convert(const W::RosImu& imu, const W::RosSampleOrigin& origin) const {
  VehicleMessage m;
  const bool stamp_ok = stamp_ns(imu.stamp_sec, imu.stamp_nanosec, m.stamp_ns);
  m.sequence_number = origin.writer_sequence;
  VehicleSample& s = m.sample;
  s.t = static_cast<double>(m.stamp_ns) * 1e-9;
  s.specific_force = rep103_to_ours(vec(imu.linear_acceleration));
  s.angular_velocity = rep103_to_ours(vec(imu.angular_velocity));
  // Required: a sample without them (covariance[0] = −1, REP-145 / Imu.msg) cannot drive a platform.
  if (!stamp_ok || imu.linear_acceleration_covariance0 == -1.0 || imu.angular_velocity_covariance0 == -1.0)
    s.specific_force.x() = kNaN;

  const auto& q = imu.orientation;
  const double norm2 = q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3];
  if (imu.orientation_covariance0 == -1.0 || norm2 < 0.25)
    s.euler = Vec3::Zero();  // absent, or an all-zero quaternion that was never filled in
  else
    s.euler = euler_from_rep103_quaternion(q);  // NaN stays NaN: rejected by the gate

  // ω̇ by difference from the last accepted sample of the same writer, low-passed [one pole,
  // backward Euler: a_k = a_{k−1} + dt/(τ + dt)·(d_k − a_{k−1})].
  s.angular_acceleration = Vec3::Zero();
  if (have_previous_ && previous_publication_ == origin.publication && stamp_ok) {
    const double dt = static_cast<double>(m.stamp_ns - previous_stamp_ns_) * 1e-9;
    if (dt > 0.0 && dt <= settings_.max_gap_s) {
      const Vec3 difference = (s.angular_velocity - previous_rate_) / dt;
      const double alpha = dt / (settings_.angular_acceleration_filter_s + dt);
      s.angular_acceleration = previous_acceleration_ + alpha * (difference - previous_acceleration_);
    }
  }

  if (have_odometry_ && !odometry_stale_for(m.stamp_ns)) s.velocity = odometry_velocity_;
  return m;
}

void ImuConverter::commit(const VehicleMessage& message, std::uint64_t publication) {
  have_previous_ = true;
  previous_publication_ = publication;
  previous_stamp_ns_ = message.stamp_ns;
  previous_rate_ = message.sample.angular_velocity;
  previous_acceleration_ = message.sample.angular_acceleration;
}

void ImuConverter::set_odometry(const Vec3& velocity, std::int64_t stamp) {
  have_odometry_ = true;
  odometry_velocity_ = velocity;
  odometry_stamp_ns_ = stamp;
}

bool ImuConverter::odometry_stale_for(std::int64_t imu_stamp_ns) const {
  if (!have_odometry_) return true;
  const double age = static_cast<double>(imu_stamp_ns - odometry_stamp_ns_) * 1e-9;
  return std::abs(age) > settings_.max_gap_s;
}

}  // namespace otolith::server::ros2

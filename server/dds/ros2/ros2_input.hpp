// sensor_msgs/msg/Imu (and optionally nav_msgs/msg/Odometry) → VehicleMessage, before the input
// gate. Runs on the DDS listener thread: no allocation, no locks.
//
// What each field becomes (frames: ros2_frames.hpp, v_ours = C·v_ros, C = diag(1, −1, −1)):
//   specific_force       = C·linear_acceleration   (an IMU reads specific force: at rest +9.81 up,
//                          so (0, 0, −9.81) here; linear_acceleration_covariance[0] = −1 → rejected)
//   angular_velocity     = C·angular_velocity      (covariance[0] = −1 → rejected)
//   euler                = from orientation (roll, −pitch, −yaw) when given; covariance[0] = −1 or
//                          an unfilled (zero) quaternion → (0, 0, 0)
//   angular_acceleration = derived: the difference of the angular velocity over header.stamp
//                          between this sample and the last one the gate accepted, through a
//                          one-pole low-pass (time constant `angular_acceleration_filter_s`);
//                          zero after a gap longer than `max_gap_s` or a change of publisher. It
//                          then passes the gate's plausibility check like a given one.
//   velocity             = C·twist.linear of the newest accepted Odometry (the twist is in
//                          child_frame_id, the body), if it arrived within `max_gap_s`; else zero
//                          (counted: stale_odometry)
//   stamp_ns             = header.stamp (sec·10⁹ + nanosec; nanosec ≥ 10⁹ → rejected)
//   sequence_number      = the writer's RTPS sequence number of the sample (ROS messages have
//                          none): 1, 2, 3 … per writer, so the gate's order and duplicate checks
//                          work on it as on VehicleState's; the gate follows one writer GUID.
//   steering, tire forces = 0 (not in these messages)
#pragma once

#include <cstdint>

#include "server/dds/messages.hpp"
#include "server/dds/ros2_wire.hpp"

namespace otolith::server::ros2 {

struct ImuConversionSettings {
  double angular_acceleration_filter_s = 0.02;  ///< low-pass time constant of the derived ω̇; 0 = raw
  double max_gap_s = 0.1;                       ///< longer without a sample: ω̇ restarts at 0, odometry stale
};

/// Stamp of a ROS header in ns; false when nanosec is out of range.
bool stamp_ns(std::int32_t sec, std::uint32_t nanosec, std::int64_t& out);

/// The body velocity from Odometry, as our VehicleMessage so that the input gate can check it
/// (the other fields at rest: f = (0, 0, −g)).
VehicleMessage odometry_message(const otolith_wire::RosOdometry& odometry, const otolith_wire::RosSampleOrigin& origin,
                                bool& stamp_ok);

class ImuConverter {
 public:
  explicit ImuConverter(ImuConversionSettings settings = {}) : settings_(settings) {}

  /// The VehicleMessage for one Imu sample; `publication` is its writer. Const: nothing is
  /// remembered until commit(). A malformed sample (bad stamp, a required estimate marked absent)
  /// gives a non-finite specific force, which the gate rejects as implausible.
  VehicleMessage convert(const otolith_wire::RosImu& imu, const otolith_wire::RosSampleOrigin& origin) const;

  /// The gate accepted `message` (from convert()) of `publication`: the next ω̇ is derived from it.
  void commit(const VehicleMessage& message, std::uint64_t publication);

  /// The newest accepted odometry velocity (ours, body axes) and its stamp on the IMU's clock.
  void set_odometry(const Vec3& velocity, std::int64_t stamp_ns);
  bool odometry_stale_for(std::int64_t imu_stamp_ns) const;

 private:
  ImuConversionSettings settings_;
  bool have_previous_ = false;
  std::uint64_t previous_publication_ = 0;
  std::int64_t previous_stamp_ns_ = 0;
  Vec3 previous_rate_ = Vec3::Zero();
  Vec3 previous_acceleration_ = Vec3::Zero();
  bool have_odometry_ = false;
  Vec3 odometry_velocity_ = Vec3::Zero();
  std::int64_t odometry_stamp_ns_ = 0;
};

}  // namespace otolith::server::ros2

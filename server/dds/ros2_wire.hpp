// The ROS 2 edge on the wire: readers of sensor_msgs/msg/Imu and nav_msgs/msg/Odometry, writers of
// geometry_msgs/msg/PoseStamped, TwistStamped and sensor_msgs/msg/JointState, with ROS 2's DDS type
// names (sensor_msgs::msg::dds_::Imu_ ...) on the same Fast DDS participant as the otolith topics.
// No ROS is needed: a ROS 2 node is a DDS participant with known type names, topic prefix ("rt")
// and QoS. The structs here are the messages' content in ROS's own frames (REP-103); the frame
// conversion is server/dds/ros2/, not here. Only ros2_wire.cpp includes Fast DDS and the generated headers.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "server/dds/wire_participant.hpp"

namespace otolith_wire {

/// Where a ROS sample came from. ROS messages carry no sequence number: `writer_sequence` is the
/// RTPS sequence number the writer gave the sample (1, 2, 3 … per writer, gaps where a best-effort
/// sample was lost), `publication` the writer's GUID (hashed), as for VehicleState.
struct RosSampleOrigin {
  PublicationId publication = 0;
  std::uint64_t writer_sequence = 0;
};

/// sensor_msgs/msg/Imu as sent: REP-103 body axes (x forward, y left, z up).
struct RosImu {
  std::int32_t stamp_sec = 0;
  std::uint32_t stamp_nanosec = 0;
  std::array<double, 4> orientation{0, 0, 0, 1};  ///< x, y, z, w
  double orientation_covariance0 = 0;             ///< -1: no orientation estimate
  std::array<double, 3> angular_velocity{};       ///< [rad/s]
  double angular_velocity_covariance0 = 0;
  std::array<double, 3> linear_acceleration{};  ///< [m/s^2] (specific force: +9.81 up at rest)
  double linear_acceleration_covariance0 = 0;
};

/// nav_msgs/msg/Odometry as sent; only the twist (in child_frame_id, the body) is used.
struct RosOdometry {
  std::int32_t stamp_sec = 0;
  std::uint32_t stamp_nanosec = 0;
  std::array<double, 3> linear{};   ///< [m/s], body (REP-103)
  std::array<double, 3> angular{};  ///< [rad/s]
};

/// One platform command in ROS's frames, for PoseStamped, TwistStamped and JointState.
struct RosPlatformOutput {
  std::int32_t stamp_sec = 0;
  std::uint32_t stamp_nanosec = 0;
  std::array<double, 3> position{};                    ///< [m]
  std::array<double, 4> orientation{0, 0, 0, 1};       ///< x, y, z, w
  std::array<double, 3> linear_velocity{};             ///< [m/s]
  std::array<double, 3> angular_velocity{};            ///< [rad/s]
  std::array<double, 6> leg_length{}, leg_velocity{};  ///< [m], [m/s]
};

struct RosOutputTopics {
  std::string pose, twist, joint_state;  ///< DDS topic names ("rt/…"); "" = not published
  std::string frame_id;                  ///< header.frame_id of pose and twist
  std::array<std::string, 6> joint_names;
};

class Ros2Wire {
 public:
  explicit Ros2Wire(WireParticipant& participant);  // throws std::runtime_error
  ~Ros2Wire();
  Ros2Wire(const Ros2Wire&) = delete;
  Ros2Wire& operator=(const Ros2Wire&) = delete;

  /// Best-effort, volatile readers (they match ROS 2's sensor-data QoS and its reliable default
  /// alike) with a history of 64; the callbacks run on Fast DDS's listener thread.
  void subscribe_imu(const std::string& topic, std::function<void(const RosImu&, const RosSampleOrigin&)> on_sample);
  void subscribe_odometry(const std::string& topic,
                          std::function<void(const RosOdometry&, const RosSampleOrigin&)> on_sample);
  /// Reliable, volatile, KEEP_LAST 10 writers (ROS 2's default QoS).
  void advertise_outputs(const RosOutputTopics& topics);
  bool outputs_advertised() const;
  /// Not for the real-time thread (may block inside the middleware; allocates the message).
  bool write(const RosPlatformOutput& output);

  int imu_publishers() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace otolith_wire

// PlatformCommand / ActuatorCommand → geometry_msgs/msg/PoseStamped, TwistStamped and
// sensor_msgs/msg/JointState content, in REP-103 (ros2_frames.hpp: v_ros = C·v_ours,
// C = diag(1, −1, −1)). Run by the I/O thread, never by the control loop.
//
//   header.frame_id   the neutral frame (dds.ros2.frame_id, default "otolith_neutral"): REP-103
//                     axes (x forward, y left, z up) at the simulator frame origin at neutral
//   header.stamp      the command's source_stamp_ns: the stamp of the newest input sample it was
//                     computed from (for ROS input the simulator's header.stamp, so under
//                     use_sim_time the platform lines up with the car's own topics); 0 before any
//   pose.position     C·PlatformCommand.position
//   pose.orientation  the rotation C·Lᵀ(φ, θ, ψ)·C (platform body → neutral frame), i.e. Euler
//                     (φ, −θ, −ψ) in REP-103
//   twist.linear      C·PlatformCommand.velocity (in the neutral frame)
//   twist.angular     C·Lᵀ·R(φ, θ)·(φ̇, θ̇, ψ̇): the platform's angular velocity in the neutral frame
//   JointState        name leg1..leg6, position = ActuatorCommand.length [m], velocity = its
//                     velocity [m/s] (prismatic joints), effort empty
#pragma once

#include "server/dds/messages.hpp"
#include "server/dds/ros2_wire.hpp"

namespace otolith::server::ros2 {

otolith_wire::RosPlatformOutput platform_output(const CommandMessage& command);

}  // namespace otolith::server::ros2

#include "server/dds/ros2/ros2_output.hpp"

#include "controllers/frames/frames.hpp"
#include "server/dds/ros2/ros2_frames.hpp"

namespace otolith::server::ros2 {
namespace {
std::array<double, 3> arr(const Vec3& v) {
  return {v.x(), v.y(), v.z()};
}
}  // namespace

otolith_wire::RosPlatformOutput platform_output(const CommandMessage& c) {
  otolith_wire::RosPlatformOutput o;
  std::int64_t stamp = c.source_stamp_ns;
  std::int64_t sec = stamp / 1'000'000'000, nsec = stamp % 1'000'000'000;
  if (nsec < 0) {
    nsec += 1'000'000'000;
    sec -= 1;
  }
  o.stamp_sec = static_cast<std::int32_t>(sec);
  o.stamp_nanosec = static_cast<std::uint32_t>(nsec);
  const Vec3 euler = c.state.euler();
  o.position = arr(ours_to_rep103(c.state.position()));
  o.orientation = rep103_quaternion_from_euler(euler);
  o.linear_velocity = arr(ours_to_rep103(c.state.linear_velocity()));
  const Vec3 body_rate = frames::body_rates(euler, c.state.euler_rate());
  const Vec3 inertial_rate = frames::inertial_to_body(euler).transpose() * body_rate;
  o.angular_velocity = arr(ours_to_rep103(inertial_rate));
  for (std::size_t i = 0; i < 6; ++i) {
    const auto e = static_cast<Eigen::Index>(i);
    o.leg_length[i] = c.legs.length(e);
    o.leg_velocity[i] = c.legs.velocity(e);
  }
  return o;
}

}  // namespace otolith::server::ros2

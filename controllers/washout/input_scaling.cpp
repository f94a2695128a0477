#include "controllers/washout/input_scaling.hpp"

#include "controllers/core/types.hpp"

namespace otolith::washout {
namespace {
constexpr double kDeg = 3.14159265358979323846 / 180.0;

Eigen::Vector3d vec3(const std::vector<double>& v) {
  return {v.at(0), v.at(1), v.at(2)};
}
}  // namespace

const std::vector<ParameterSpec>& input_scaling_specs() {
  static const std::vector<ParameterSpec> kSpecs = {
      vector_parameter("specific_force_scale", {0.6, 0.6, 0.5}, 0.0, 2.0, "-",
                       "gain on the vehicle's specific force (x, y, z − g) before the filter", {"x", "y", "z"}),
      vector_parameter("specific_force_limit_m_s2", {5.0, 5.0, 3.0}, 0.0, 50.0, "m/s^2",
                       "saturation of the scaled specific force (x, y, z)", {"x", "y", "z"}),
      vector_parameter("angular_velocity_scale", {0.5, 0.5, 0.5}, 0.0, 2.0, "-",
                       "gain on the vehicle's body rates (roll, pitch, yaw)", {"roll", "pitch", "yaw"}),
      vector_parameter("angular_velocity_limit_deg_s", {20.0, 20.0, 25.0}, 0.0, 200.0, "deg/s",
                       "saturation of the scaled body rates (roll, pitch, yaw)", {"roll", "pitch", "yaw"}),
  };
  return kSpecs;
}

InputScaling InputScaling::from(const ParameterValues& values) {
  InputScaling s;
  s.force_scale = vec3(values.vector("specific_force_scale"));
  s.force_limit = vec3(values.vector("specific_force_limit_m_s2"));
  s.rate_scale = vec3(values.vector("angular_velocity_scale"));
  s.rate_limit = vec3(values.vector("angular_velocity_limit_deg_s")) * kDeg;
  return s;
}

void InputScaling::apply(const Eigen::Vector3d& specific_force, const Eigen::Vector3d& angular_velocity,
                         Eigen::Vector3d& force, Eigen::Vector3d& rate) const {
  const Eigen::Vector3d f_dev = specific_force + Eigen::Vector3d(0.0, 0.0, kGravity);
  force = force_scale.cwiseProduct(f_dev).cwiseMax(-force_limit).cwiseMin(force_limit);
  rate = rate_scale.cwiseProduct(angular_velocity).cwiseMax(-rate_limit).cwiseMin(rate_limit);
}

}  // namespace otolith::washout

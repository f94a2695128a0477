#include "controllers/washout/tilt_block.hpp"

#include <algorithm>

namespace otolith::washout {
namespace {
constexpr double kDeg = 3.14159265358979323846 / 180.0;
}  // namespace

const char* const kOldOrder = "(pitch, roll) until 2026-12-24";

std::array<double, 2> tilt_channels(const ParameterValues& values, const std::string& name) {
  const auto& v = values.vector(name);  // (roll, pitch)
  return {v.at(1), v.at(0)};
}

const std::vector<ParameterSpec>& tilt_block_specs() {
  static const std::vector<ParameterSpec> kSpecs = {
      reordered(vector_parameter("tilt_rate_limit_deg_s", {3.0, 3.6}, 0.0, 30.0, "deg/s",
                                 "tilt rate limit (roll, pitch): the canal thresholds [T Table 3.1]; the canal guard "
                                 "(tilt_felt_rate_fraction) keeps what is felt within a fraction of them",
                                 {"roll", "pitch"}),
                kOldOrder),
      reordered(vector_parameter("tilt_angle_limit_deg", {13.0, 13.0}, 0.0, 30.0, "deg",
                                 "largest tilt angle (roll, pitch): g(1 − cos 13°) stays under the 0.28 m/s² "
                                 "z-otolith threshold; what the washout's rotation channel adds comes on top",
                                 {"roll", "pitch"}),
                kOldOrder),
      reordered(
          vector_parameter("tilt_acceleration_limit_deg_s2", {10.0, 10.0}, 0.1, 500.0, "deg/s^2",
                           "tilt acceleration limit (roll, pitch): the tilt rate changes smoothly", {"roll", "pitch"}),
          kOldOrder),
      number_parameter("tilt_felt_rate_fraction", 0.8, 0.05, 100.0, "-",
                       "the tilt is slowed so that the canals' predicted felt body rates of roll, pitch and "
                       "yaw (the platform's, its rotation channel and yaw included, linear model; the yaw is "
                       "felt in roll and pitch when tilted, a reversal as up to twice the rate) stay within "
                       "this fraction of the threshold, or no further out than without the tilt "
                       "(docs/design/canal-guard.md); 100 turns the guard off in practice"),
  };
  return kSpecs;
}

TiltBlock tilt_block(const ParameterValues& values, const platform::WorkspaceLimits& limits) {
  const auto& rate = values.vector("tilt_rate_limit_deg_s");  // (roll, pitch)
  const auto& angle = values.vector("tilt_angle_limit_deg");
  const auto& acceleration = values.vector("tilt_acceleration_limit_deg_s2");
  auto axis = [&](std::size_t k, Dof dof) {
    const platform::DofLimits& l = limits[dof];
    TiltAxisLimits a;
    a.rate = std::min(rate[k] * kDeg, l.velocity);
    a.acceleration = std::min(acceleration[k] * kDeg, l.acceleration);
    a.angle_max = std::min(angle[k] * kDeg, l.position_max);
    a.angle_min = std::max(-angle[k] * kDeg, l.position_min);
    return a;
  };
  TiltBlock b;
  b.roll = axis(0, Dof::kRoll);
  b.pitch = axis(1, Dof::kPitch);
  b.felt_rate_fraction = values.number("tilt_felt_rate_fraction");
  return b;
}

}  // namespace otolith::washout

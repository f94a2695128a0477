#include "controllers/kinematics/hexapod.hpp"

#include <cmath>
#include <stdexcept>

#include "controllers/frames/frames.hpp"

namespace otolith::kinematics {
namespace {

struct Frame {
  frames::Mat3 body_to_inertial;  // R = Lᵀ
  frames::Mat3 rate_map;          // ω_inertial = rate_map·β̇ = R·E(φ,θ)·β̇
};

Frame frame_at(const Vec6& pose) {
  const Vec3 euler = pose.tail<3>();
  Frame f;
  f.body_to_inertial = frames::inertial_to_body(euler).transpose();
  f.rate_map = f.body_to_inertial * frames::euler_rate_to_body_rate(euler);
  return f;
}

Vec3 leg_vector(const HexapodGeometry& g, const Frame& f, const Vec6& pose, std::size_t i) {
  return g.base_to_platform_m + pose.head<3>() + f.body_to_inertial * g.platform_joints_m[i] - g.base_joints_m[i];
}

/// The default rig's design choices (docs/design/kinematics.md#the-default-rig); the actuator
/// values follow from them by fit_actuator() (reach.hpp), rounded outwards.
constexpr double kDefaultBaseRadiusM = 1.00;      ///< base joint circle [m]
constexpr double kDefaultPlatformRadiusM = 0.70;  ///< platform joint circle [m]
constexpr double kDefaultBaseGapDeg = 20.0;       ///< angle between the two joints of a base pair
constexpr double kDefaultPlatformGapDeg = 30.0;   ///< same, platform pair
constexpr double kDefaultHeightM = 2.50;          ///< platform joint plane above the base's [m]
constexpr double kDefaultMinLengthM = 1.880;      // fit 1.8810, rounded outwards
constexpr double kDefaultMaxLengthM = 3.375;      // fit 3.3749
constexpr double kDefaultVelocityMS = 1.21;       // fit 1.1828 / 0.98 (the limiter keeps 2 % inside)
constexpr double kDefaultAccelerationMS2 = 20.5;  // fit 20.007 / 0.98

std::string leg_field(const char* side, std::size_t i) {
  return std::string("platform.kinematics.") + side + "[" + std::to_string(i) + "]";
}

}  // namespace

LegUsage leg_usage(const LegState& legs, const ActuatorLimits& a) {
  LegUsage u;
  for (std::size_t i = 0; i < kLegCount; ++i) {
    const auto e = static_cast<Eigen::Index>(i);
    u.length[i] = std::abs(legs.length(e) - a.mid_length()) / a.half_stroke();
    u.velocity[i] = std::abs(legs.velocity(e)) / a.velocity_m_s;
    u.acceleration[i] = std::abs(legs.acceleration(e)) / a.acceleration_m_s2;
  }
  return u;
}

Vec6 leg_lengths(const HexapodGeometry& g, const Vec6& pose) {
  const Frame f = frame_at(pose);
  Vec6 l;
  for (std::size_t i = 0; i < kLegCount; ++i) l(static_cast<Eigen::Index>(i)) = leg_vector(g, f, pose, i).norm();
  return l;
}

Mat6 jacobian(const HexapodGeometry& g, const Vec6& pose, Vec6& lengths) {
  const Frame f = frame_at(pose);
  Mat6 j;
  for (std::size_t i = 0; i < kLegCount; ++i) {
    const Vec3 d = leg_vector(g, f, pose, i);
    const auto row = static_cast<Eigen::Index>(i);
    lengths(row) = d.norm();
    const Vec3 n = d / lengths(row);
    const Vec3 r = f.body_to_inertial * g.platform_joints_m[i];
    // l̇ = n·(ṗ + ω×r) = nᵀṗ + (r×n)ᵀ·ω,  ω = R·E·β̇.
    j.block<1, 3>(row, 0) = n.transpose();
    j.block<1, 3>(row, 3) = r.cross(n).transpose() * f.rate_map;
  }
  return j;
}

Mat6 jacobian(const HexapodGeometry& g, const Vec6& pose) {
  Vec6 lengths;
  return jacobian(g, pose, lengths);
}

LegState legs(const HexapodGeometry& g, const PlatformState& s) {
  const Frame f = frame_at(s.pose);
  const Vec3 euler = s.euler();
  const Vec3 omega = f.body_to_inertial * frames::body_rates(euler, s.euler_rate());
  // α = d/dt(R·ω_body) = R·ω̇_body (Ṙ·ω_body = R·[ω_body]×·ω_body = 0).
  const Vec3 alpha =
      f.body_to_inertial * frames::body_angular_acceleration(euler, s.euler_rate(), s.euler_acceleration());
  LegState out;
  for (std::size_t i = 0; i < kLegCount; ++i) {
    const auto e = static_cast<Eigen::Index>(i);
    const Vec3 d = leg_vector(g, f, s.pose, i);
    const Vec3 r = f.body_to_inertial * g.platform_joints_m[i];
    const Vec3 d_dot = s.linear_velocity() + omega.cross(r);
    const Vec3 d_ddot = s.linear_acceleration() + alpha.cross(r) + omega.cross(omega.cross(r));
    const double l = d.norm();
    const double l_dot = d.dot(d_dot) / l;
    // l² = d·d  ⇒  l·l̈ + l̇² = d·d̈ + |ḋ|².
    out.length(e) = l;
    out.velocity(e) = l_dot;
    out.acceleration(e) = (d.dot(d_ddot) + d_dot.squaredNorm() - l_dot * l_dot) / l;
  }
  return out;
}

Vec6 velocity_product(const HexapodGeometry& g, const Vec6& pose, const Vec6& rate) {
  PlatformState s;
  s.pose = pose;
  s.velocity = rate;
  return legs(g, s).acceleration;
}

ForwardResult forward_kinematics(const HexapodGeometry& g, const Vec6& lengths, const Vec6& initial_pose,
                                 int max_iterations, double tolerance_m) {
  ForwardResult r;
  r.pose = initial_pose;
  for (r.iterations = 0; r.iterations <= max_iterations; ++r.iterations) {
    const Vec6 error = leg_lengths(g, r.pose) - lengths;
    r.residual_m = error.cwiseAbs().maxCoeff();
    if (!std::isfinite(r.residual_m)) break;
    if (r.residual_m <= tolerance_m) {
      r.converged = true;
      break;
    }
    if (r.iterations == max_iterations) break;
    r.pose -= jacobian(g, r.pose).partialPivLu().solve(error);
  }
  return r;
}

double jacobian_condition(const HexapodGeometry& g, const Vec6& pose, double rotation_scale_m) {
  Mat6 j = jacobian(g, pose);
  j.rightCols<3>() /= rotation_scale_m;
  const Eigen::JacobiSVD<Mat6> svd(j);
  const Vec6 sigma = svd.singularValues();
  return sigma(5) > 0.0 ? sigma(0) / sigma(5) : INFINITY;
}

void validate(const HexapodGeometry& g) {
  auto check_joints = [](const std::array<Vec3, kLegCount>& joints, const char* side) {
    for (std::size_t i = 0; i < kLegCount; ++i) {
      if (!joints[i].allFinite()) throw std::invalid_argument(leg_field(side, i) + ": must be finite");
      for (std::size_t k = 0; k < i; ++k)
        if ((joints[i] - joints[k]).norm() < 1e-3)
          throw std::invalid_argument(leg_field(side, i) + ": coincides with joint " + std::to_string(k) +
                                      " (six distinct joints needed, at least 1 mm apart)");
    }
  };
  check_joints(g.base_joints_m, "base_joints_m");
  check_joints(g.platform_joints_m, "platform_joints_m");
  if (!g.base_to_platform_m.allFinite())
    throw std::invalid_argument("platform.kinematics.base_to_platform_m: must be finite");
  const ActuatorLimits& a = g.actuator;
  const std::string act = "platform.kinematics.actuator.";
  if (!std::isfinite(a.min_length_m) || !(a.min_length_m > 0.0))
    throw std::invalid_argument(act + "min_length_m: must be finite and > 0");
  if (!std::isfinite(a.max_length_m) || !(a.max_length_m > a.min_length_m))
    throw std::invalid_argument(act + "max_length_m: must be finite and > min_length_m");
  if (!std::isfinite(a.velocity_m_s) || !(a.velocity_m_s > 0.0))
    throw std::invalid_argument(act + "velocity_m_s: must be finite and > 0");
  if (!std::isfinite(a.acceleration_m_s2) || !(a.acceleration_m_s2 > 0.0))
    throw std::invalid_argument(act + "acceleration_m_s2: must be finite and > 0");
  const Vec6 neutral = leg_lengths(g, Vec6::Zero());
  for (Eigen::Index i = 0; i < 6; ++i)
    if (!(neutral(i) > a.min_length_m && neutral(i) < a.max_length_m))
      throw std::invalid_argument("platform.kinematics: leg " + std::to_string(i + 1) + " is " +
                                  std::to_string(neutral(i)) + " m long at the neutral pose, outside the stroke [" +
                                  std::to_string(a.min_length_m) + ", " + std::to_string(a.max_length_m) + "] m");
  const double cond = jacobian_condition(g, Vec6::Zero());
  if (!(cond < kMaxNeutralCondition))
    throw std::invalid_argument(
        "platform.kinematics: the Jacobian at the neutral pose is ill-conditioned "
        "(condition " +
        std::to_string(cond) + ", must be < " + std::to_string(kMaxNeutralCondition) +
        "): joints degenerate or collinear");
}

HexapodGeometry default_hexapod() {
  // Derivation (docs/design/kinematics.md#the-default-rig): joints in pairs on two circles, base
  // pairs centred at 0°, 120°, 240° and platform pairs at 60°, 180°, 300°; stroke set from the
  // extreme leg lengths over the 64 corners of the thesis' box plus 1 % of the stroke at each end;
  // leg speed and acceleration from the box's rate limits mapped through J (and J̇q̇) at the worst
  // pose.
  constexpr double kDeg = 3.14159265358979323846 / 180.0;
  constexpr double base_radius = kDefaultBaseRadiusM, platform_radius = kDefaultPlatformRadiusM;
  constexpr double base_half_gap = 0.5 * kDefaultBaseGapDeg * kDeg;
  constexpr double platform_half_gap = 0.5 * kDefaultPlatformGapDeg * kDeg;
  HexapodGeometry g;
  for (std::size_t i = 0; i < kLegCount; ++i) {
    const double centre = 120.0 * kDeg * static_cast<double>(i / 2);
    const bool first = i % 2 == 0;
    const double b = centre + (first ? -base_half_gap : base_half_gap);
    const double p = centre + (first ? -60.0 * kDeg + platform_half_gap : 60.0 * kDeg - platform_half_gap);
    g.base_joints_m[i] = Vec3(base_radius * std::cos(b), base_radius * std::sin(b), 0.0);
    g.platform_joints_m[i] = Vec3(platform_radius * std::cos(p), platform_radius * std::sin(p), 0.0);
  }
  g.base_to_platform_m = Vec3(0.0, 0.0, -kDefaultHeightM);
  g.actuator = {kDefaultMinLengthM, kDefaultMaxLengthM, kDefaultVelocityMS, kDefaultAccelerationMS2};
  return g;
}

}  // namespace otolith::kinematics

// BeamNG.drive's two public motionSim.lua versions (server/inputs/bridge/game_telemetry.hpp): the bridge
// follows the current one; the earlier one is checked here with datagrams built the way that script
// builds them. Its angles come from BeamNG's Lua math library, so they can be computed here from
// the documents: lua/common/mathlib.lua's LuaQuat:setFromDir (the quaternion of the car's forward
// and up vectors; BeamNG's quaternions rotate with q * v = v - 2w(q × v) + 2 q × (q × v), so that
// toDirUp() gives back q * (0,1,0) = forward and q * (0,0,1) = up) and LuaVec3:setEulerYXZ, and the
// earlier sendDataPaketV1's
//   rollPos = -euler.z, pitchPos = -euler.y, yawPos = euler.x
// (quatFromDir(obj:getDirectionVector(), obj:getDirectionVectorUp()):toEulerYXZ()). The world is
// BeamNG's: z up, right-handed; a car heading along +y has its right side towards +x.
#include "server/inputs/bridge/game_telemetry.hpp"
#include "tests/common/game_packets.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <cmath>

namespace otolith::server::bridge {
namespace {

using otolith::testing::game::BeamNg;

constexpr double kG = 9.80665;

struct Quat {
  double x, y, z, w;
};

Vec3 cross(const Vec3& a, const Vec3& b) {
  return a.cross(b);
}

/// LuaQuat:setFromDir(dir, up): rows right = dir × up, dir, up' = right × dir, then the quaternion
/// of that matrix (quatFromAxesMatrix, both of its branches), normalised.
Quat set_from_dir(Vec3 dir, const Vec3& up) {
  dir.normalize();
  const Vec3 right = cross(dir, up).normalized();
  const Vec3 up2 = cross(right, dir).normalized();
  const double m[3][3] = {{right.x(), right.y(), right.z()}, {dir.x(), dir.y(), dir.z()}, {up2.x(), up2.y(), up2.z()}};
  Quat q{};
  const double trace = m[0][0] + m[1][1] + m[2][2];
  if (trace > 0) {
    double s = std::sqrt(trace + 1);
    q.w = s * 0.5;
    s = 0.5 / s;
    q.x = (m[2][1] - m[1][2]) * s;
    q.y = (m[0][2] - m[2][0]) * s;
    q.z = (m[1][0] - m[0][1]) * s;
  } else {
    int i = 0;
    if (m[1][1] > m[0][0]) i = 1;
    if (m[2][2] > m[i][i]) i = 2;
    const int j = (i + 1) % 3, k = (j + 1) % 3;
    double v[3] = {0, 0, 0};
    double s = std::sqrt((m[i][i] - m[j][j]) - (m[k][k] - 1));
    v[i] = s * 0.5;
    s = 0.5 / s;
    v[j] = (m[j][i] + m[i][j]) * s;
    v[k] = (m[k][i] + m[i][k]) * s;
    q.w = (m[k][j] - m[j][k]) * s;
    q.x = v[0], q.y = v[1], q.z = v[2];
  }
  const double n = std::sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w);
  return {q.x / n, q.y / n, q.z / n, q.w / n};
}

/// LuaQuat.__mul(q, v): the rotation BeamNG's quaternions apply.
Vec3 rotate(const Quat& q, const Vec3& b) {
  const Vec3 u(q.x, q.y, q.z);
  const Vec3 qv = 2.0 * u.cross(b);
  return b - qv * q.w + u.cross(qv);
}

/// LuaVec3:setEulerYXZ(q).
Vec3 euler_yxz(const Quat& q) {
  const double wxsq = q.w * q.w - q.x * q.x, yzsq = q.z * q.z - q.y * q.y;
  return Vec3(std::atan2(2 * (q.x * q.y + q.w * q.z), wxsq - yzsq),
              std::asin(std::max(std::min(-2 * (q.y * q.z - q.w * q.x), 1.0), -1.0)),
              std::atan2(2 * (q.x * q.z + q.w * q.y), wxsq + yzsq));
}

/// A car with roll φ (right side down), pitch θ (nose up) and yaw ψ (to the right, from heading
/// +y), ours: its forward and up vectors in BeamNG's world. About the car's own axes, in BeamNG's
/// frame (x right, y forward, z up): yaw is a turn about z by -ψ, pitch about x by +θ, roll about y
/// by +φ (right-handed), applied yaw, then pitch, then roll.
void car_axes(double phi, double theta, double psi, Vec3& forward, Vec3& up) {
  const Eigen::Matrix3d r = (Eigen::AngleAxisd(-psi, Vec3::UnitZ()) * Eigen::AngleAxisd(theta, Vec3::UnitX()) *
                             Eigen::AngleAxisd(phi, Vec3::UnitY()))
                                .toRotationMatrix();
  forward = r * Vec3::UnitY();
  up = r * Vec3::UnitZ();
}

/// The earlier motionSim.lua's datagram for a car standing still (no acceleration: "gravity not
/// included") with that attitude, and the engine's rates as given.
BeamNg earlier_script_datagram(double phi, double theta, double psi, const Vec3& rates) {
  Vec3 forward, up;
  car_axes(phi, theta, psi, forward, up);
  const Quat q = set_from_dir(forward, up);
  // The library's own inverse, toDirUp(): the quaternion really is the car's.
  EXPECT_LT((rotate(q, Vec3::UnitY()) - forward).norm(), 1e-12);
  EXPECT_LT((rotate(q, Vec3::UnitZ()) - up).norm(), 1e-12);
  const Vec3 e = euler_yxz(q);
  BeamNg d;
  d.angle[0] = static_cast<float>(-e.z());
  d.angle[1] = static_cast<float>(-e.y());
  d.angle[2] = static_cast<float>(e.x());
  for (int i = 0; i < 3; ++i) d.rate[i] = static_cast<float>(rates(i));
  return d;
}

VehicleSample decode(const BeamNg& d, const std::array<bool, 3>& invert, const std::array<bool, 3>& invert_angles) {
  RawGameMotion out;
  const auto p = d.bytes();
  EXPECT_EQ(decode_packet(GameProtocol::kBeamNg, p.data(), p.size(), out, invert, invert_angles),
            PacketVerdict::kPublished);
  return out.sample;
}

/// At rest, what a driver feels: f = -g_body = g (sinθ, -sinφ cosθ, -cosφ cosθ).
Vec3 resting_specific_force(double phi, double theta) {
  return kG * Vec3(std::sin(theta), -std::sin(phi) * std::cos(theta), -std::cos(phi) * std::cos(theta));
}

constexpr std::array<bool, 3> kNone{false, false, false};
constexpr std::array<bool, 3> kPitch{false, true, false};

TEST(BeamNgVersions, EarlierScriptSendsOurAnglesAndNeedsOnlyThePitchAngleInverted) {
  const Vec3 rates(0.1, -0.2, 0.3);  // the engine's rollRate, pitchRate, yawRate fields, sent as they are
  for (const Vec3& attitude :
       {Vec3(0.05, 0.1, 0.3), Vec3(-0.2, 0.15, -2.0), Vec3(0.1, -0.25, 1.0), Vec3(0.0, 0.2, 2.9)}) {
    const double phi = attitude(0), theta = attitude(1), psi = attitude(2);
    SCOPED_TRACE(::testing::Message() << "roll " << phi << " pitch " << theta << " yaw " << psi);
    const BeamNg d = earlier_script_datagram(phi, theta, psi, rates);
    // The script's fields are our angles themselves: roll right, nose up, yaw right positive.
    EXPECT_NEAR(d.angle[0], phi, 1e-6);
    EXPECT_NEAR(d.angle[1], theta, 1e-6);
    EXPECT_NEAR(d.angle[2], psi, 1e-6);

    // As the bridge reads the current script: the pitch comes out reversed, and with it the
    // gravity in the specific force (a nose-up slope would feel like braking).
    const VehicleSample as_current = decode(d, kNone, kNone);
    EXPECT_NEAR(as_current.euler.x(), phi, 1e-6);
    EXPECT_NEAR(as_current.euler.y(), -theta, 1e-6);
    EXPECT_NEAR(as_current.euler.z(), psi, 1e-6);
    EXPECT_NEAR(as_current.specific_force.x(), -resting_specific_force(phi, theta).x(), 1e-5);

    // --invert pitch-angle: the attitude and the felt gravity right, the rates untouched.
    const VehicleSample fixed = decode(d, kNone, kPitch);
    EXPECT_NEAR(fixed.euler.x(), phi, 1e-6);
    EXPECT_NEAR(fixed.euler.y(), theta, 1e-6);
    EXPECT_NEAR(fixed.euler.z(), psi, 1e-6);
    EXPECT_LT((fixed.specific_force - resting_specific_force(phi, theta)).norm(), 1e-5);
    EXPECT_LT((fixed.angular_velocity - as_current.angular_velocity).norm(), 1e-12);

    // --invert pitch would fix the angle but also reverse the pitch rate the engine sent.
    const VehicleSample whole = decode(d, kPitch, kNone);
    EXPECT_NEAR(whole.euler.y(), theta, 1e-6);
    EXPECT_NEAR(whole.angular_velocity.y(), -as_current.angular_velocity.y(), 1e-12);
    EXPECT_NE(whole.angular_velocity.y(), 0.0);
  }
}

TEST(BeamNgVersions, AngleInversionFlipsTheAngleAlone) {
  BeamNg d;  // the current script's fields: a braking car on a slope, turning
  d.acc[1] = 4.0f;
  d.angle[0] = 0.05f;
  d.angle[1] = 0.1f;
  d.angle[2] = 1.0f;
  d.rate[0] = 0.1f;
  d.rate[1] = -0.2f;
  d.rate[2] = 0.3f;
  d.racc[1] = 0.4f;
  for (std::size_t axis = 0; axis < 3; ++axis) {
    std::array<bool, 3> one{false, false, false};
    one[axis] = true;
    const VehicleSample plain = decode(d, kNone, kNone), flipped = decode(d, kNone, one);
    for (std::size_t i = 0; i < 3; ++i) {
      const auto k = static_cast<Eigen::Index>(i);
      EXPECT_NEAR(flipped.euler(k), i == axis ? -plain.euler(k) : plain.euler(k), 1e-12);
    }
    EXPECT_EQ(flipped.angular_velocity, plain.angular_velocity);
    EXPECT_EQ(flipped.angular_acceleration, plain.angular_acceleration);
    EXPECT_EQ(flipped.velocity, plain.velocity);
    if (axis == 2) EXPECT_EQ(flipped.specific_force, plain.specific_force);  // yaw: not in gravity
  }
  // Both at once undo each other's angle: --invert pitch,pitch-angle flips the pitch rate alone.
  const VehicleSample both = decode(d, kPitch, kPitch), plain = decode(d, kNone, kNone);
  EXPECT_NEAR(both.euler.y(), plain.euler.y(), 1e-12);
  EXPECT_NEAR(both.angular_velocity.y(), -plain.angular_velocity.y(), 1e-12);
}

}  // namespace
}  // namespace otolith::server::bridge

// Rotations and specific force against hand-computed values (docs/design/frames.md).
#include <gtest/gtest.h>

#include <cmath>

#include "controllers/frames/frames.hpp"

using otolith::kGravity;
using otolith::Vec3;
namespace frames = otolith::frames;

namespace {
constexpr double kPi = 3.14159265358979323846;

void expect_near(const Vec3& a, const Vec3& b, double tol) {
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(a(i), b(i), tol) << "component " << i;
}
}  // namespace

TEST(Frames, YawOfNinetyDegreesMapsNorthToMinusBodyY) {
  // GIVEN a body yawed 90° to the right (nose pointing to inertial +y)
  // THEN an inertial +x vector is seen on the body's left, −y; inertial +y is body +x.
  const frames::Mat3 l = frames::inertial_to_body(Vec3(0, 0, kPi / 2));
  expect_near(l * Vec3(1, 0, 0), Vec3(0, -1, 0), 1e-15);
  expect_near(l * Vec3(0, 1, 0), Vec3(1, 0, 0), 1e-15);
}

TEST(Frames, RotationIsOrthonormalAndComposesInOrder) {
  const Vec3 e(0.3, -0.2, 1.1);
  const frames::Mat3 l = frames::inertial_to_body(e);
  EXPECT_NEAR((l * l.transpose() - frames::Mat3::Identity()).norm(), 0.0, 1e-14);
  EXPECT_NEAR(l.determinant(), 1.0, 1e-14);
  const frames::Mat3 manual = frames::rotation_x(0.3) * frames::rotation_y(-0.2) * frames::rotation_z(1.1);
  EXPECT_NEAR((l - manual).norm(), 0.0, 1e-15);
}

TEST(Frames, SpecificForceAtRestIsMinusG) {
  expect_near(frames::specific_force(Vec3::Zero(), Vec3::Zero()), Vec3(0, 0, -kGravity), 1e-12);
}

TEST(Frames, SpecificForceOfATiltedBodyMatchesEquation313) {
  // f = (a_x + g sinθ, a_y − g cosθ sinφ, a_z − g cosθ cosφ) for ψ = 0 and a in body = inertial
  // only when a = 0; with a = 0 the formula is exact for any tilt.
  const double phi = 0.2, theta = -0.15;
  const Vec3 f = frames::specific_force(Vec3::Zero(), Vec3(phi, theta, 0.0));
  expect_near(f,
              Vec3(kGravity * std::sin(theta), -kGravity * std::cos(theta) * std::sin(phi),
                   -kGravity * std::cos(theta) * std::cos(phi)),
              1e-12);
  // Pitching nose-up by 10° feels like accelerating forwards at g·sin(10°).
  EXPECT_NEAR(frames::specific_force(Vec3::Zero(), Vec3(0, 10 * kPi / 180, 0)).x(), kGravity * std::sin(10 * kPi / 180),
              1e-12);
}

TEST(Frames, SmallAngleSpecificForceAgreesForSmallAngles) {
  const Vec3 a(1.0, -0.5, 0.2), e(0.01, -0.02, 0.0);
  const Vec3 exact = frames::specific_force(a, e);
  const Vec3 small = frames::specific_force_small_angle(a, e);
  expect_near(exact, small, 0.03);  // second-order terms: g·θ²/2, a·θ
}

TEST(Frames, EulerRatesInvertBodyRates) {
  const Vec3 e(0.25, -0.3, 2.0), beta_dot(0.1, -0.4, 0.7);
  const Vec3 omega = frames::body_rates(e, beta_dot);
  expect_near(frames::euler_rates(e, omega), beta_dot, 1e-14);
  // Pure yaw rate at zero attitude is body r.
  expect_near(frames::body_rates(Vec3::Zero(), Vec3(0, 0, 0.5)), Vec3(0, 0, 0.5), 1e-15);
  // Yaw rate with the body rolled 90°: it appears on the body's y axis (q = ψ̇ sinφ cosθ).
  expect_near(frames::body_rates(Vec3(kPi / 2, 0, 0), Vec3(0, 0, 1.0)), Vec3(0, 1.0, 0), 1e-15);
}

TEST(Frames, BodyAngularAccelerationMatchesFiniteDifference) {
  const Vec3 e0(0.2, 0.1, 0.3), rate(0.5, -0.3, 0.8), acc(1.0, 2.0, -1.5);
  const double h = 1e-6;
  auto omega_at = [&](double t) {
    const Vec3 e = e0 + rate * t + 0.5 * acc * t * t;
    return frames::body_rates(e, rate + acc * t);
  };
  const Vec3 numeric = (omega_at(h) - omega_at(-h)) / (2 * h);
  expect_near(frames::body_angular_acceleration(e0, rate, acc), numeric, 1e-6);
}

TEST(Frames, HeadTransferAddsCentripetalAndTangentialTerms) {
  // GIVEN a head 1 m above the reference point (z = −1) and a roll rate of 1 rad/s
  // THEN the centripetal term ω×(ω×r) points back at the axis: +1 m/s² along z.
  const Vec3 f = frames::transfer_specific_force(Vec3(0, 0, -kGravity), Vec3(1, 0, 0), Vec3::Zero(), Vec3(0, 0, -1));
  expect_near(f, Vec3(0, 0, -kGravity + 1.0), 1e-12);
  // AND a roll acceleration of 2 rad/s² adds ω̇×r = (2,0,0)×(0,0,−1) = (0, 2, 0).
  const Vec3 g = frames::transfer_specific_force(Vec3::Zero(), Vec3::Zero(), Vec3(2, 0, 0), Vec3(0, 0, -1));
  expect_near(g, Vec3(0, 2, 0), 1e-12);
}

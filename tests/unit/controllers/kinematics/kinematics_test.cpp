// Stewart-platform kinematics against independent numbers: Pythagoras on a symmetric rig, finite
// differences for J and J̇q̇, Newton's inverse for IK∘FK, and the default rig's fit to the box.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "controllers/kinematics/hexapod.hpp"
#include "controllers/platform/reach.hpp"

using otolith::Dof;
using otolith::PlatformState;
using otolith::Vec3;
namespace kin = otolith::kinematics;
namespace platform = otolith::platform;
using kin::Vec6;

namespace {
// GIVEN a rig whose platform joints sit right above its base joints (a "prism"), radius 1 m.
kin::HexapodGeometry prism(double height) {
  kin::HexapodGeometry g;
  for (int i = 0; i < 6; ++i) {
    const double a = (i * 60.0 + 10.0) * M_PI / 180.0;
    g.base_joints_m[i] = Vec3(std::cos(a), std::sin(a), 0.0);
    const double b = a + 15.0 * M_PI / 180.0;  // a twist so the rig is not singular
    g.platform_joints_m[i] = Vec3(0.6 * std::cos(b), 0.6 * std::sin(b), 0.0);
  }
  g.base_to_platform_m = Vec3(0, 0, -height);
  g.actuator = {0.5, 3.0, 1.0, 10.0};
  return g;
}

Vec6 random_pose(std::mt19937& rng, double scale = 1.0) {
  std::uniform_real_distribution<double> t(-0.25 * scale, 0.25 * scale), r(-0.35 * scale, 0.35 * scale);
  Vec6 q;
  q << t(rng), t(rng), t(rng), r(rng), r(rng), r(rng);
  return q;
}
}  // namespace

TEST(Kinematics, PureHeaveGivesEveryLegByPythagoras) {
  const auto g = prism(1.5);
  for (double z : {0.0, -0.2, 0.3}) {
    Vec6 q = Vec6::Zero();
    q(2) = z;  // z down: −0.2 lifts the platform by 0.2 m
    const Vec6 l = kin::leg_lengths(g, q);
    for (int i = 0; i < 6; ++i) {
      const double horizontal = (g.platform_joints_m[i] - g.base_joints_m[i]).norm();
      EXPECT_NEAR(l(i), std::hypot(horizontal, 1.5 - z), 1e-12) << "leg " << i << " z " << z;
    }
  }
}

TEST(Kinematics, PureYawOfACoaxialRigGivesTheChordLength) {
  // Platform joint at radius 0.6, angle a+15°+ψ; base joint at radius 1, angle a: law of cosines.
  const auto g = prism(1.0);
  Vec6 q = Vec6::Zero();
  q(5) = 0.3;
  const Vec6 l = kin::leg_lengths(g, q);
  const double gamma = (15.0 * M_PI / 180.0) + 0.3;  // yaw turns +x towards +y in the inertial frame
  const double horizontal2 = 1.0 + 0.36 - 2.0 * 0.6 * std::cos(gamma);
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(l(i), std::sqrt(horizontal2 + 1.0), 1e-12);
}

TEST(Kinematics, JacobianMatchesCentralDifferences) {
  const auto g = kin::default_hexapod();
  std::mt19937 rng(7);
  for (int trial = 0; trial < 20; ++trial) {
    const Vec6 q = random_pose(rng);
    const kin::Mat6 j = kin::jacobian(g, q);
    const double h = 1e-6;
    for (int c = 0; c < 6; ++c) {
      Vec6 dq = Vec6::Zero();
      dq(c) = h;
      const Vec6 fd = (kin::leg_lengths(g, q + dq) - kin::leg_lengths(g, q - dq)) / (2 * h);
      EXPECT_LT((fd - j.col(c)).cwiseAbs().maxCoeff(), 1e-8) << "trial " << trial << " column " << c;
    }
    // legs() gives the same velocity.
    PlatformState s;
    s.pose = q;
    s.velocity = random_pose(rng);
    EXPECT_LT((kin::legs(g, s).velocity - j * s.velocity).cwiseAbs().maxCoeff(), 1e-12);
  }
}

TEST(Kinematics, LegAccelerationIsTheDerivativeOfLegVelocityAlongASmoothTrajectory) {
  // q(t) = q0 + A·sin(w t) + B·t²: q̇ and q̈ analytic; l̇(t) from legs(); l̈ against its central
  // difference.
  const auto g = kin::default_hexapod();
  std::mt19937 rng(11);
  const Vec6 q0 = random_pose(rng, 0.5), amp = random_pose(rng, 0.5), quad = random_pose(rng, 0.3);
  const double w = 2.3;
  auto state = [&](double t) {
    PlatformState s;
    s.pose = q0 + amp * std::sin(w * t) + quad * t * t;
    s.velocity = amp * w * std::cos(w * t) + 2.0 * quad * t;
    s.acceleration = -amp * w * w * std::sin(w * t) + 2.0 * quad;
    return s;
  };
  const double h = 1e-5;
  for (double t : {0.0, 0.3, 0.71, 1.2}) {
    const Vec6 fd = (kin::legs(g, state(t + h)).velocity - kin::legs(g, state(t - h)).velocity) / (2 * h);
    const kin::LegState legs = kin::legs(g, state(t));
    EXPECT_LT((fd - legs.acceleration).cwiseAbs().maxCoeff(), 1e-6) << "t " << t;
    // And l̈ = J q̈ + J̇q̇.
    const PlatformState s = state(t);
    const Vec6 split = kin::jacobian(g, s.pose) * s.acceleration + kin::velocity_product(g, s.pose, s.velocity);
    EXPECT_LT((split - legs.acceleration).cwiseAbs().maxCoeff(), 1e-10);
  }
}

TEST(Kinematics, ForwardKinematicsInvertsInverseKinematics) {
  const auto g = kin::default_hexapod();
  std::mt19937 rng(3);
  for (int trial = 0; trial < 200; ++trial) {
    const Vec6 q = random_pose(rng);
    const kin::ForwardResult r = kin::forward_kinematics(g, kin::leg_lengths(g, q));
    ASSERT_TRUE(r.converged) << "trial " << trial << " residual " << r.residual_m;
    EXPECT_LT((r.pose - q).cwiseAbs().maxCoeff(), 1e-9) << "trial " << trial;
    EXPECT_LE(r.iterations, 10);
  }
}

TEST(Kinematics, ValidationNamesTheField) {
  auto g = kin::default_hexapod();
  EXPECT_NO_THROW(kin::validate(g));
  auto same = g;
  same.base_joints_m[3] = same.base_joints_m[1];
  try {
    kin::validate(same);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("base_joints_m[3]"), std::string::npos) << e.what();
  }
  auto short_stroke = g;
  short_stroke.actuator.max_length_m = 2.5;  // neutral legs are 2.568 m
  EXPECT_THROW(kin::validate(short_stroke), std::invalid_argument);
  auto flat = g;  // every platform joint at one point: rotations do not move the legs
  for (auto& p : flat.platform_joints_m) p = Vec3::Zero();
  for (int i = 0; i < 6; ++i) flat.platform_joints_m[i] = Vec3(1e-3 * (i + 1) * 1.1, 0, 0);
  EXPECT_THROW(kin::validate(flat), std::invalid_argument);
}

TEST(Kinematics, DefaultRigContainsTheThesisBoxWithTheTightestCornerAtTheStrokeEnd) {
  const auto g = kin::default_hexapod();
  const auto box = otolith::platform::chalmers_workspace();
  const platform::CornerReport c = platform::tightest_corner(g, box);
  EXPECT_GE(c.margin.fraction, 0.0);   // all 64 corners reachable
  EXPECT_LE(c.margin.fraction, 0.02);  // and the tightest within 2 % of a stroke end
  const platform::LengthRange range = platform::box_length_range(g, box);  // interior too
  EXPECT_GE(range.min_m, g.actuator.min_length_m);
  EXPECT_LE(range.max_m, g.actuator.max_length_m);
  const platform::RateNeed need = platform::box_rate_need(g, box);  // the box's rates map inside the legs'
  EXPECT_LE(need.velocity_m_s, g.actuator.velocity_m_s);
  EXPECT_LE(need.acceleration_m_s2, g.actuator.acceleration_m_s2);
  // Single-DOF reach is beyond the box (the conservative inscribed set of [T §5.2]).
  for (std::size_t d = 0; d < 6; ++d) {
    EXPECT_GT(platform::single_dof_reach(g, static_cast<Dof>(d), +1, 2.0), box.dof[d].position_max);
    EXPECT_GT(platform::single_dof_reach(g, static_cast<Dof>(d), -1, 2.0), -box.dof[d].position_min);
  }
}

TEST(Kinematics, SingleDofReachStopsWhereALegMeetsItsStroke) {
  // Pure heave on the prism: the reach is where the longest leg hits max_length (Pythagoras).
  auto g = prism(1.5);
  g.actuator.max_length_m = 1.8;
  const double horizontal = (g.platform_joints_m[0] - g.base_joints_m[0]).norm();
  const double down = platform::single_dof_reach(g, Dof::kHeave, -1, 1.0);  // up: legs extend
  EXPECT_NEAR(down, std::sqrt(1.8 * 1.8 - horizontal * horizontal) - 1.5, 1e-9);
}

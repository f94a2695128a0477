// The ROS 2 adapter (server/dds/ros2/): REP-103 → our frame for Imu/Odometry, ours → REP-103 for the
// platform outputs, the derived angular acceleration, and the converted samples through the real
// input gate. Expected values are written by hand from REP-103 and
// docs/reference/dds.md#ros-2-frames.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "controllers/frames/frames.hpp"
#include "server/dds/ros2/ros2_frames.hpp"
#include "server/dds/ros2/ros2_input.hpp"
#include "server/dds/ros2/ros2_output.hpp"
#include "server/inputs/input_gate.hpp"
#include "tests/unit/support/allocation_counter.hpp"

using namespace otolith;
using namespace otolith::server;
using otolith_wire::RosImu;
using otolith_wire::RosSampleOrigin;

namespace {
constexpr double kDeg = M_PI / 180.0;

// q = qz(yaw)·qy(pitch)·qx(roll), REP-103 angles, as x y z w.
std::array<double, 4> ros_quaternion(double roll, double pitch, double yaw) {
  const Eigen::Quaterniond q = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                               Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                               Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX());
  return {q.x(), q.y(), q.z(), q.w()};
}

RosImu imu_at(double t_s, std::array<double, 3> a = {0, 0, 9.80665}, std::array<double, 3> w = {0, 0, 0}) {
  RosImu m;
  const auto ns = static_cast<std::int64_t>(std::llround(t_s * 1e9)) + 1'700'000'000'000'000'000;
  m.stamp_sec = static_cast<std::int32_t>(ns / 1'000'000'000);
  m.stamp_nanosec = static_cast<std::uint32_t>(ns % 1'000'000'000);
  m.linear_acceleration = a;
  m.angular_velocity = w;
  return m;
}
}  // namespace

TEST(Ros2Frames, AnAccelerometerAtRestReadsMinusGAlongOurZ) {
  ros2::ImuConverter dut;
  const VehicleMessage m = dut.convert(imu_at(0.0), {7, 1});
  EXPECT_EQ(m.sample.specific_force, Vec3(0, 0, -9.80665));  // REP-103 +9.81 up → z down
  EXPECT_EQ(m.sample.angular_velocity, Vec3::Zero());
  EXPECT_EQ(m.sample.euler, Vec3::Zero());
  EXPECT_EQ(m.sequence_number, 1u);  // the writer's RTPS sequence number
  EXPECT_EQ(m.stamp_ns, 1'700'000'000'000'000'000);
}

TEST(Ros2Frames, EachAxisOfForceAndRateKeepsXAndFlipsYAndZ) {
  ros2::ImuConverter dut;
  // Forward +1, left +2, up +3 (REP-103) → forward +1, right −2, down −3 (ours).
  const VehicleMessage m = dut.convert(imu_at(0.0, {1, 2, 3}, {0.1, 0.2, 0.3}), {7, 1});
  EXPECT_EQ(m.sample.specific_force, Vec3(1, -2, -3));
  // Roll about forward keeps its sense; pitch about left (nose down +) becomes pitch about right
  // (nose up +); yaw about up (left turn +) becomes yaw about down (right turn +).
  EXPECT_EQ(m.sample.angular_velocity, Vec3(0.1, -0.2, -0.3));
}

TEST(Ros2Frames, OrientationRollKeepsItsSignPitchAndYawFlip) {
  // REP-103 +roll (about x forward) turns y (left) towards z (up): left side up, right side down;
  // ours +roll turns y (right) towards z (down): right side down. The same motion, the same sign.
  EXPECT_NEAR(ros2::euler_from_rep103_quaternion(ros_quaternion(10 * kDeg, 0, 0)).x(), 10 * kDeg, 1e-12);
  // REP-103 pitch −10° (about y left: x towards +z, nose up) → ours +10° (nose up).
  EXPECT_NEAR(ros2::euler_from_rep103_quaternion(ros_quaternion(0, -10 * kDeg, 0)).y(), 10 * kDeg, 1e-12);
  // REP-103 yaw +90° (counter-clockwise from above: a left turn) → ours −90°.
  EXPECT_NEAR(ros2::euler_from_rep103_quaternion(ros_quaternion(0, 0, 90 * kDeg)).z(), -90 * kDeg, 1e-12);
  // Combined: (φ, θ, ψ)_ros → (φ, −θ, −ψ), and the nose of a nose-up car points up (−z) in our
  // inertial frame (independent check through controllers/frames' L).
  const Vec3 e = ros2::euler_from_rep103_quaternion(ros_quaternion(0.1, -0.2, 0.3));
  EXPECT_NEAR((e - Vec3(0.1, 0.2, -0.3)).norm(), 0.0, 1e-12);
  const Vec3 nose = frames::inertial_to_body(e).transpose() * Vec3::UnitX();
  EXPECT_LT(nose.z(), 0.0);
}

TEST(Ros2Frames, OrientationAbsentZeroOrNaN) {
  ros2::ImuConverter dut;
  RosImu m = imu_at(0.0);
  m.orientation = ros_quaternion(0.1, 0.2, 0.3);
  m.orientation_covariance0 = -1.0;  // Imu.msg: element 0 = −1 → no orientation estimate
  EXPECT_EQ(dut.convert(m, {7, 1}).sample.euler, Vec3::Zero());
  m.orientation_covariance0 = 0.0;
  m.orientation = {0, 0, 0, 0};  // never filled in
  EXPECT_EQ(dut.convert(m, {7, 1}).sample.euler, Vec3::Zero());
  m.orientation = {NAN, 0, 0, 1};
  EXPECT_FALSE(dut.convert(m, {7, 1}).sample.euler.allFinite());
  m.orientation = {0, 0, 0, 2};  // not unit: normalised
  EXPECT_EQ(dut.convert(m, {7, 1}).sample.euler, Vec3::Zero());
}

TEST(Ros2Gate, ConvertedSamplesGoThroughTheSameInputGate) {
  ros2::ImuConverter converter;
  InputGate gate;
  std::int64_t now = 1'000'000'000;
  auto offer = [&](const RosImu& imu, RosSampleOrigin origin) {
    now += 5'000'000;
    const VehicleMessage m = converter.convert(imu, origin);
    const GateVerdict v = gate.check(m, origin.publication, now);
    if (v == GateVerdict::kAccepted) converter.commit(m, origin.publication);
    return v;
  };
  EXPECT_EQ(offer(imu_at(0.000), {7, 1}), GateVerdict::kSequenceJump);  // a publisher's first: held back
  EXPECT_EQ(offer(imu_at(0.005), {7, 2}), GateVerdict::kAccepted);
  EXPECT_EQ(offer(imu_at(0.005), {7, 2}), GateVerdict::kStaleSequence);     // duplicate writer sequence
  EXPECT_EQ(offer(imu_at(0.004), {7, 3}), GateVerdict::kStaleStamp);        // older header.stamp
  EXPECT_EQ(offer(imu_at(0.010), {9, 1}), GateVerdict::kForeignPublisher);  // another writer GUID
  RosImu nan = imu_at(0.010);
  nan.linear_acceleration[0] = NAN;
  EXPECT_EQ(offer(nan, {7, 4}), GateVerdict::kImplausible);
  RosImu absent = imu_at(0.015);
  absent.linear_acceleration_covariance0 = -1.0;  // no acceleration estimate: cannot drive a platform
  EXPECT_EQ(offer(absent, {7, 5}), GateVerdict::kImplausible);
  RosImu bad_stamp = imu_at(0.020);
  bad_stamp.stamp_nanosec = 1'000'000'000u;
  EXPECT_EQ(offer(bad_stamp, {7, 6}), GateVerdict::kImplausible);
  EXPECT_EQ(offer(imu_at(0.025), {7, 7}), GateVerdict::kAccepted);
  // A rate step of 3 rad/s in 5 ms: the derived ω̇ (filtered: 600·5/25 = 120 rad/s², plausible)
  // then a 20 rad/s step: ω itself is implausible (> 10 rad/s).
  EXPECT_EQ(offer(imu_at(0.030, {0, 0, 9.8}, {0, 0, 3.0}), {7, 8}), GateVerdict::kAccepted);
  EXPECT_EQ(offer(imu_at(0.035, {0, 0, 9.8}, {0, 0, 20.0}), {7, 9}), GateVerdict::kImplausible);
}

TEST(Ros2Gate, DerivedAngularAccelerationFailsThePlausibilityCheckLikeAGivenOne) {
  ros2::ImuConversionSettings settings;
  settings.angular_acceleration_filter_s = 0.0;  // the raw difference
  ros2::ImuConverter converter(settings);
  InputGate gate;
  std::int64_t now = 1'000'000'000;
  auto offer = [&](const RosImu& imu, std::uint64_t sequence) {
    now += 5'000'000;
    const VehicleMessage m = converter.convert(imu, {7, sequence});
    const GateVerdict v = gate.check(m, 7, now);
    if (v == GateVerdict::kAccepted) converter.commit(m, 7);
    return v;
  };
  offer(imu_at(0.000), 1);
  ASSERT_EQ(offer(imu_at(0.005), 2), GateVerdict::kAccepted);
  // 1.5 rad/s in 5 ms: 300 rad/s² > 200 rad/s², although ω itself is plausible.
  EXPECT_EQ(offer(imu_at(0.010, {0, 0, 9.8}, {1.5, 0, 0}), 3), GateVerdict::kImplausible);
  // The next is differenced against the last accepted sample (ω = 0 at 0.005 s): 0.5 rad/s over 10 ms.
  const VehicleMessage next = converter.convert(imu_at(0.015, {0, 0, 9.8}, {0.5, 0, 0}), {7, 4});
  EXPECT_NEAR(next.sample.angular_acceleration.x(), 50.0, 1e-9);
}

TEST(Ros2Derivative, ARampOfAngularVelocityGivesItsSlopeAfterTheFilterSettles) {
  ros2::ImuConverter dut;  // τ = 0.02 s
  Vec3 last = Vec3::Zero();
  for (int k = 0; k < 200; ++k) {  // 100 Hz, ω_z(REP-103) = 2·t: a left turn building up
    const double t = 0.01 * k;
    const VehicleMessage m =
        dut.convert(imu_at(t, {0, 0, 9.8}, {0, 0, 2.0 * t}), {7, static_cast<std::uint64_t>(k + 1)});
    dut.commit(m, 7);
    last = m.sample.angular_acceleration;
  }
  // Ours: r = −ω_z(REP-103), so ṙ = −2 rad/s²; one pole at 0.02 s has settled after 2 s.
  EXPECT_NEAR(last.z(), -2.0, 1e-9);
  EXPECT_NEAR(last.x(), 0.0, 1e-12);
}

TEST(Ros2Derivative, RestartsAtZeroAfterAGapOrAnotherWriter) {
  ros2::ImuConverter dut;
  VehicleMessage m = dut.convert(imu_at(0.0), {7, 1});
  dut.commit(m, 7);
  // 0.2 s later (beyond max_gap_s = 0.1): no difference over the gap.
  m = dut.convert(imu_at(0.2, {0, 0, 9.8}, {1, 0, 0}), {7, 2});
  EXPECT_EQ(m.sample.angular_acceleration, Vec3::Zero());
  // Another writer 5 ms later: not differenced against the first one.
  m = dut.convert(imu_at(0.005, {0, 0, 9.8}, {1, 0, 0}), {9, 1});
  EXPECT_EQ(m.sample.angular_acceleration, Vec3::Zero());
}

TEST(Ros2Derivative, ConversionDoesNotAllocate) {
  ros2::ImuConverter dut;
  const RosImu imu = imu_at(0.0, {1, 2, 9.8}, {0.1, 0.2, 0.3});
  otolith::testing::AllocationGuard guard;
  const VehicleMessage m = dut.convert(imu, {7, 1});
  dut.commit(m, 7);
  EXPECT_EQ(guard.count(), 0u);
}

TEST(Ros2Odometry, BodyVelocityFromTheTwistInTheChildFrame) {
  otolith_wire::RosOdometry o;
  o.stamp_sec = 12;
  o.stamp_nanosec = 5;
  o.linear = {10.0, 0.5, 0.2};  // forward, drifting left, rising
  bool ok = false;
  const VehicleMessage m = ros2::odometry_message(o, {3, 42}, ok);
  EXPECT_TRUE(ok);
  EXPECT_EQ(m.sample.velocity, Vec3(10.0, -0.5, -0.2));
  EXPECT_EQ(m.stamp_ns, 12'000'000'005);
  EXPECT_EQ(m.sequence_number, 42u);

  ros2::ImuConverter dut;
  dut.set_odometry(m.sample.velocity, 1'700'000'000'000'000'000);
  EXPECT_EQ(dut.convert(imu_at(0.05), {7, 1}).sample.velocity, Vec3(10.0, -0.5, -0.2));
  EXPECT_EQ(dut.convert(imu_at(0.15), {7, 1}).sample.velocity, Vec3::Zero());  // older than max_gap_s
  EXPECT_TRUE(dut.odometry_stale_for(1'700'000'000'150'000'000));
}

TEST(Ros2Output, PoseTwistAndLegsInRep103) {
  CommandMessage c;
  c.source_stamp_ns = 1'500'000'007;
  c.state.pose << 0.1, 0.2, -0.05, 0.0, 0.0, 0.0;  // forward, right, up (ours)
  c.state.velocity << 0.3, -0.4, 0.5, 0.0, 0.0, 0.0;
  for (int i = 0; i < 6; ++i) {
    c.legs.length(i) = 2.5 + 0.01 * i;
    c.legs.velocity(i) = -0.1 * i;
  }
  auto o = ros2::platform_output(c);
  EXPECT_EQ(o.stamp_sec, 1);
  EXPECT_EQ(o.stamp_nanosec, 500'000'007u);
  EXPECT_EQ(o.position, (std::array<double, 3>{0.1, -0.2, 0.05}));  // forward, left −0.2 (right), up +0.05
  EXPECT_EQ(o.linear_velocity, (std::array<double, 3>{0.3, 0.4, -0.5}));
  EXPECT_EQ(o.orientation, (std::array<double, 4>{0, 0, 0, 1}));
  EXPECT_DOUBLE_EQ(o.leg_length[5], 2.55);
  EXPECT_DOUBLE_EQ(o.leg_velocity[3], -0.3);

  // Pitched nose up 10° (ours +θ): in REP-103 a rotation of −10° about y (left).
  c.state.pose << 0, 0, 0, 0, 10 * kDeg, 0;
  o = ros2::platform_output(c);
  EXPECT_NEAR(o.orientation[1], std::sin(-5 * kDeg), 1e-12);
  EXPECT_NEAR(o.orientation[3], std::cos(5 * kDeg), 1e-12);

  // A yaw rate to the right (ours +ψ̇) is a clockwise rotation seen from above: −z in REP-103.
  c.state.pose.setZero();
  c.state.velocity << 0, 0, 0, 0, 0, 0.5;
  o = ros2::platform_output(c);
  EXPECT_NEAR(o.angular_velocity[2], -0.5, 1e-12);
  // A roll rate with the platform yawed 90° right: about our inertial y (right), i.e. −y in REP-103.
  c.state.pose << 0, 0, 0, 0, 0, 90 * kDeg;
  c.state.velocity << 0, 0, 0, 0.2, 0, 0;
  o = ros2::platform_output(c);
  EXPECT_NEAR(o.angular_velocity[0], 0.0, 1e-12);
  EXPECT_NEAR(o.angular_velocity[1], -0.2, 1e-12);
  EXPECT_NEAR(o.angular_velocity[2], 0.0, 1e-12);
}

TEST(Ros2Output, ANegativeStampSplitsIntoSecondsAndNanosecondsInRange) {
  CommandMessage c;
  c.source_stamp_ns = -1;
  const auto o = ros2::platform_output(c);
  EXPECT_EQ(o.stamp_sec, -1);
  EXPECT_EQ(o.stamp_nanosec, 999'999'999u);
}

// The bridge's decoding and gate against datagrams written here field by field from the published
// layouts (byte offsets typed in from the documents, not taken from the decoder), with motions whose
// specific force and rates follow by hand.
#include "server/inputs/bridge/game_telemetry.hpp"
#include "tests/common/game_packets.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

namespace otolith::server::bridge {
namespace {

using otolith::testing::game::BeamNg;
using otolith::testing::game::Forza;
using otolith::testing::game::put_f32;

constexpr double kG = 9.80665;

RawGameMotion decode(GameProtocol protocol, const std::vector<std::uint8_t>& p,
                     PacketVerdict expect = PacketVerdict::kPublished) {
  RawGameMotion out;
  EXPECT_EQ(decode_packet(protocol, p.data(), p.size(), out), expect);
  return out;
}

TEST(GameTelemetry, AtRestOnLevelGroundBothGamesGiveOneGUpwards) {
  for (const auto& s :
       {decode(GameProtocol::kBeamNg, BeamNg{}.bytes()).sample, decode(GameProtocol::kForza, Forza{}.bytes()).sample}) {
    EXPECT_NEAR(s.specific_force.x(), 0.0, 1e-9);
    EXPECT_NEAR(s.specific_force.y(), 0.0, 1e-9);
    EXPECT_NEAR(s.specific_force.z(), -kG, 1e-9);
    EXPECT_EQ(s.angular_velocity, Vec3::Zero());
  }
}

// Accelerate, brake, turn right: the specific force points where the car accelerates (forward,
// backward, to the right, the centre of the turn), plus gravity's -g on z; turning right is r > 0.
TEST(GameTelemetry, BeamNgManoeuvresHaveTheSignsOfOurFrame) {
  BeamNg accelerate;  // forward is -Y in BeamNG's vehicle frame: +3 m/s^2 forward is accY = -3
  accelerate.acc[1] = -3.0f;
  EXPECT_NEAR(decode(GameProtocol::kBeamNg, accelerate.bytes()).sample.specific_force.x(), 3.0, 1e-6);
  BeamNg brake;  // 6 m/s^2 of deceleration points backwards, +Y
  brake.acc[1] = 6.0f;
  brake.vel[0] = 3.0f;  // world-axis velocity: the bridge keeps its magnitude as forward speed
  brake.vel[1] = -4.0f;
  const VehicleSample b = decode(GameProtocol::kBeamNg, brake.bytes()).sample;
  EXPECT_NEAR(b.specific_force.x(), -6.0, 1e-6);
  EXPECT_NEAR(b.velocity.x(), 5.0, 1e-6);
  BeamNg right;  // right is -X; turning right is clockwise seen from above: negative about +Z (up)
  right.acc[0] = -4.0f;
  right.rate[2] = -0.3f;
  right.racc[2] = -0.5f;
  const VehicleSample r = decode(GameProtocol::kBeamNg, right.bytes()).sample;
  EXPECT_NEAR(r.specific_force.y(), 4.0, 1e-6);
  EXPECT_NEAR(r.angular_velocity.z(), 0.3, 1e-6);
  EXPECT_NEAR(r.angular_acceleration.z(), 0.5, 1e-6);
  BeamNg vertical;  // a crest: the car accelerates downwards (-Z) at 2 m/s^2, the seat unloads
  vertical.acc[2] = -2.0f;
  EXPECT_NEAR(decode(GameProtocol::kBeamNg, vertical.bytes()).sample.specific_force.z(), -kG + 2.0, 1e-6);
}

TEST(GameTelemetry, ForzaManoeuvresHaveTheSignsOfOurFrame) {
  Forza accelerate;  // car axes X right, Y up, Z forward
  accelerate.acc[2] = 3.0f;
  accelerate.vel[2] = 20.0f;
  const VehicleSample a = decode(GameProtocol::kForza, accelerate.bytes()).sample;
  EXPECT_NEAR(a.specific_force.x(), 3.0, 1e-6);
  EXPECT_NEAR(a.velocity.x(), 20.0, 1e-6);
  Forza brake;
  brake.acc[2] = -6.0f;
  EXPECT_NEAR(decode(GameProtocol::kForza, brake.bytes()).sample.specific_force.x(), -6.0, 1e-6);
  Forza right;  // left-handed about Y (up): positive is clockwise seen from above, a right turn
  right.acc[0] = 4.0f;
  right.vel[0] = 1.5f;
  right.w[1] = 0.3f;
  const VehicleSample r = decode(GameProtocol::kForza, right.bytes()).sample;
  EXPECT_NEAR(r.specific_force.y(), 4.0, 1e-6);
  EXPECT_NEAR(r.velocity.y(), 1.5, 1e-6);
  EXPECT_NEAR(r.angular_velocity.z(), 0.3, 1e-6);
  // Left-handed about X (right) is nose-down, about Z (forward) is a roll to the left.
  Forza rotations;
  rotations.w[0] = 0.2f;
  rotations.w[2] = 0.1f;
  const VehicleSample w = decode(GameProtocol::kForza, rotations.bytes()).sample;
  EXPECT_NEAR(w.angular_velocity.y(), -0.2, 1e-6);
  EXPECT_NEAR(w.angular_velocity.x(), -0.1, 1e-6);
}

// A car standing nose-down on a slope feels pushed forward into the belts, as when braking:
// f = -g_body = g (sinθ, -sinφ cosθ, -cosφ cosθ) with θ = -0.1 rad.
TEST(GameTelemetry, TiltOnASlopeAddsGravityInBodyAxes) {
  BeamNg slope;  // pitchPos is BeamNG's pitch about +X (left), right-handed: positive is nose-down
  slope.angle[1] = 0.1f;
  const VehicleSample b = decode(GameProtocol::kBeamNg, slope.bytes()).sample;
  EXPECT_NEAR(b.euler.y(), -0.1, 1e-7);
  EXPECT_NEAR(b.specific_force.x(), kG * std::sin(-0.1), 1e-5);
  EXPECT_NEAR(b.specific_force.z(), -kG * std::cos(0.1), 1e-5);
  Forza bank;  // Forza Roll about Z (forward), left-handed: positive is left side down
  bank.roll = 0.2f;
  const VehicleSample f = decode(GameProtocol::kForza, bank.bytes()).sample;
  EXPECT_NEAR(f.euler.x(), -0.2, 1e-7);
  // Left side down: gravity pulls the driver to the left (-y), the seat pushes right: f_y = +g sin 0.2.
  EXPECT_NEAR(f.specific_force.y(), kG * std::sin(0.2), 1e-5);
}

TEST(GameTelemetry, BadDatagramsAreRefusedWithTheirReason) {
  for (std::size_t n : {0u, 1u, 87u, 89u, 200u}) {
    auto p = BeamNg{}.bytes();
    p.resize(n);
    decode(GameProtocol::kBeamNg, p, PacketVerdict::kWrongSize);
  }
  auto magic = BeamNg{}.bytes();
  magic[3] = '2';
  decode(GameProtocol::kBeamNg, magic, PacketVerdict::kBadMagic);
  for (std::size_t n : {231u, 233u, 310u, 312u, 1024u})
    decode(GameProtocol::kForza, Forza{}.bytes(n), PacketVerdict::kWrongSize);
  for (std::size_t n : {232u, 311u, 323u, 324u, 331u})
    decode(GameProtocol::kForza, Forza{}.bytes(n));  // Sled, Dash, Horizon
  Forza paused;
  paused.race_on = 0;
  decode(GameProtocol::kForza, paused.bytes(), PacketVerdict::kPaused);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  Forza f_nan;
  f_nan.w[1] = nan;
  decode(GameProtocol::kForza, f_nan.bytes(), PacketVerdict::kNonFinite);
  BeamNg b_inf;
  b_inf.acc[2] = std::numeric_limits<float>::infinity();
  decode(GameProtocol::kBeamNg, b_inf.bytes(), PacketVerdict::kNonFinite);
  auto unused_nan = BeamNg{}.bytes();  // the world position is not read
  put_f32(unused_nan, 4, nan);
  decode(GameProtocol::kBeamNg, unused_nan);
}

TEST(GameTelemetry, InvertFlipsOnlyTheNamedRotations) {
  Forza right;
  right.w[1] = 0.3f;
  right.roll = 0.1f;
  RawGameMotion out;
  const auto p = right.bytes();
  ASSERT_EQ(decode_packet(GameProtocol::kForza, p.data(), p.size(), out, {false, false, true}),
            PacketVerdict::kPublished);
  EXPECT_NEAR(out.sample.angular_velocity.z(), -0.3, 1e-6);
  EXPECT_NEAR(out.sample.euler.x(), -0.1, 1e-6);  // roll untouched
}

VehicleSample sample_of(TelemetryFollower& f, const std::vector<std::uint8_t>& p, SourceKey from, std::int64_t now,
                        PacketVerdict expect) {
  VehicleSample s;
  EXPECT_EQ(f.accept(p.data(), p.size(), from, now, s), expect);
  return s;
}

TEST(TelemetryFollower, ImplausibleMotionNeverLeaves) {
  TelemetryFollower f(GameProtocol::kForza, {});
  Forza wild;
  wild.acc[2] = 1e6f;  // finite, absurd
  sample_of(f, wild.bytes(), 1, 0, PacketVerdict::kImplausible);
  EXPECT_EQ(f.count(PacketVerdict::kImplausible), 1u);
}

TEST(TelemetryFollower, ASecondSenderIsIgnoredUntilTheFirstIsSilent) {
  FollowerSettings s;
  s.source_timeout_ns = 500'000'000;
  TelemetryFollower f(GameProtocol::kBeamNg, s);
  const auto p = BeamNg{}.bytes();
  sample_of(f, p, 1, 0, PacketVerdict::kPublished);
  sample_of(f, p, 2, 10'000'000, PacketVerdict::kForeignSource);
  sample_of(f, p, 1, 20'000'000, PacketVerdict::kPublished);
  sample_of(f, p, 2, 510'000'000, PacketVerdict::kForeignSource);  // the first was heard 490 ms ago
  sample_of(f, p, 2, 530'000'000, PacketVerdict::kPublished);      // 510 ms of silence: followed
  EXPECT_EQ(f.followed(), 2u);
  EXPECT_EQ(f.count(PacketVerdict::kForeignSource), 2u);
  EXPECT_EQ(f.takeovers(), 2u);
}

TEST(TelemetryFollower, LateAndDuplicatedForzaDatagramsAreDroppedAcrossTheWrap) {
  TelemetryFollower f(GameProtocol::kForza, {});
  Forza p;
  std::int64_t now = 0;
  const auto at = [&](std::uint32_t ms, PacketVerdict v) {
    p.ms = ms;
    now += 16'000'000;
    sample_of(f, p.bytes(), 7, now, v);
  };
  at(1000, PacketVerdict::kPublished);
  at(1016, PacketVerdict::kPublished);
  at(1008, PacketVerdict::kOutOfOrder);  // late
  at(1016, PacketVerdict::kOutOfOrder);  // duplicate
  at(1032, PacketVerdict::kPublished);
  at(0xFFFFFFF0u, PacketVerdict::kOutOfOrder);  // far away: held as a candidate
  at(0x00000008u, PacketVerdict::kPublished);   // continues from it across the wrap: a new timeline
  at(0x00000018u, PacketVerdict::kPublished);
  at(0x00000010u, PacketVerdict::kOutOfOrder);
  EXPECT_EQ(f.count(PacketVerdict::kOutOfOrder), 4u);
  EXPECT_EQ(f.count(PacketVerdict::kPublished), 5u);
}

// Forza sends no angular acceleration: a yaw rate rising at 1 rad/s^2 is differenced over the
// game's clock and low-passed (τ), so α follows 1 - exp(-t/τ) exactly for this ramp.
TEST(TelemetryFollower, ForzaAngularAccelerationIsTheLowPassedDifference) {
  FollowerSettings s;
  s.angular_acceleration_tau_s = 0.03;
  TelemetryFollower f(GameProtocol::kForza, s);
  Forza p;
  VehicleSample out;
  for (int k = 0; k <= 30; ++k) {
    p.ms = 5000u + static_cast<std::uint32_t>(16 * k);
    p.w[1] = static_cast<float>(0.016 * k);
    out = sample_of(f, p.bytes(), 3, 16'000'000LL * k, PacketVerdict::kPublished);
    const double t = 0.016 * k;
    EXPECT_NEAR(out.angular_acceleration.z(), 1.0 - std::exp(-t / 0.03), 2e-4) << k;
  }
  // A pause restarts it: no difference across the gap.
  Forza paused = p;
  paused.race_on = 0;
  sample_of(f, paused.bytes(), 3, 600'000'000, PacketVerdict::kPaused);
  p.ms += 500;
  p.w[1] = 2.0f;
  EXPECT_EQ(sample_of(f, p.bytes(), 3, 700'000'000, PacketVerdict::kPublished).angular_acceleration, Vec3::Zero());
}

// A pause keeps the race's order (issue 26: one IsRaceOn = 0 datagram let a late datagram of the
// race through, rolled 0.515 rad): the pause datagrams move the timeline on when they are in
// order, a late datagram after them is late, and the race resumes where it paused.
TEST(TelemetryFollower, ForzaAPauseKeepsTheOrderOfTheRace) {
  TelemetryFollower f(GameProtocol::kForza, FollowerSettings{});
  Forza p;
  std::int64_t now = 0;
  for (std::uint32_t ms = 1000; ms <= 1320; ms += 16)
    sample_of(f, (p.ms = ms, p.bytes()), 7, now += 16'000'000, PacketVerdict::kPublished);
  Forza paused = p;
  paused.race_on = 0;
  for (std::uint32_t ms = 1336; ms <= 1800; ms += 16)  // paused for half a second, the clock running
    sample_of(f, (paused.ms = ms, paused.bytes()), 7, now += 16'000'000, PacketVerdict::kPaused);
  Forza late = p;
  late.roll = 0.515f;
  sample_of(f, (late.ms = 1000, late.bytes()), 7, now += 16'000'000, PacketVerdict::kOutOfOrder);  // the race's
  sample_of(f, (late.ms = 1600, late.bytes()), 7, now += 16'000'000, PacketVerdict::kOutOfOrder);  // the pause's time
  sample_of(f, (p.ms = 1816, p.bytes()), 7, now += 16'000'000, PacketVerdict::kPublished);         // resumed
  // and after a silence too (no datagrams for 2 s): the order is kept
  sample_of(f, (late.ms = 1700, late.bytes()), 7, now += 2'000'000'000, PacketVerdict::kOutOfOrder);
  sample_of(f, (p.ms = 1832, p.bytes()), 7, now += 16'000'000, PacketVerdict::kPublished);
  EXPECT_EQ(f.count(PacketVerdict::kOutOfOrder), 3u);
}

}  // namespace
}  // namespace otolith::server::bridge

// Game motion telemetry (UDP) to VehicleSample: the decoding and the gate of `otolith bridge`.
// No sockets and no DDS in here, so every byte layout and sign is unit-tested and fuzzed.
//
// Two publicly documented protocols:
//
//  * BeamNG.drive "MotionSim" v1 (Options > Other > Protocols; lua/vehicle/protocols/motionSim.lua,
//    whose struct comment points at documentation.beamng.com/modding/protocols): 88 bytes, the
//    magic "BNG1" then 21 little-endian float32: world position (3), velocity (3, obj:getVelocity(),
//    world axes), acceleration (3, "gravity not included", vehicle axes), the car's up vector in
//    the world (3), roll/pitch/yaw angles (3), their rates (3) and accelerations (3). Default port
//    4444. No timestamp, no sequence number, no pause flag: a paused game stops sending.
//    Vehicle axes (docs.beamng.com, "Coordinate systems"): +X left, +Y backward, +Z up, right-handed.
//    Two public versions of motionSim.lua fill the same struct with different angles:
//    - the current one, which the bridge follows: the angles from obj:getRollPitchYaw() sent as
//      (-roll, pitch, -yaw), the rates from obj:getRollPitchYawAngularVelocity(), smoothed, 200 Hz
//      by default, the struct marked "do not modify this format without also updating the
//      documentation";
//    - the earlier one: the angles from quatFromDir(obj:getDirectionVector(),
//      obj:getDirectionVectorUp()):toEulerYXZ() sent as (-euler.z, -euler.y, euler.x), the rates
//      from obj:getRoll/Pitch/YawAngularVelocity(), 100 Hz. BeamNG's Lua math library (setFromDir,
//      setEulerYXZ) makes these exactly roll right, pitch nose-up and yaw right positive, so its
//      pitch angle is the opposite of the current one's as the bridge reads it (below) while its
//      rates are the engine's in both: `--invert pitch-angle` (not `pitch`, which would flip the
//      rate and acceleration too). tests/unit/beamng_versions_test.cpp builds its datagrams from
//      that script and library.
//
//  * Forza Motorsport / Horizon "Data Out" (support.forzamotorsport.net, "Forza Motorsport Data
//    Out Documentation"): the "Sled" record, 232 bytes of little-endian S32/U32/F32; the "Dash"
//    format (311 bytes: FM7, FM 2023) and the Horizon variants (323/324/331 bytes) begin with the
//    same 232 bytes, which is all the bridge reads. Offsets used: IsRaceOn S32 @0 (0 in menus or
//    paused), TimestampMS U32 @4 (wraps), AccelerationX/Y/Z @20/24/28, VelocityX/Y/Z @32/36/40,
//    AngularVelocityX/Y/Z @44/48/52, Yaw/Pitch/Roll @56/60/64. "In the car's local space; X = right,
//    Y = up, Z = forward" (a left-handed frame); angular velocity "X = pitch, Y = yaw, Z = roll".
//    Default port 5300 in most tools; 60 packets/s (FM), the frame rate (FH). The Dash formats
//    also carry the driver's inputs after the sled record (at 232, or 244 in Horizon's 323/324
//    bytes): Accel U8 @+71, Brake U8 @+72, Steer S8 @+76 (FM7's 311-byte layout: 17 F32, LapNumber
//    U16, RacePosition, Accel, Brake, Clutch, HandBrake, Gear U8, Steer, NormalizedDrivingLine,
//    NormalizedAIBrakeDifference S8): the bridge publishes them as DriverInput.
//
// Conversion to our body frame (docs/design/frames.md: x forward, y right, z down, right-handed;
// roll right, pitch nose-up and yaw right positive). Translations map axis by axis. The documents
// give no sign for rotations, so the bridge takes each game's rotations as the right-hand (BeamNG)
// or left-hand (Forza, whose axes are left-handed) rule about the documented axes: a rate is a
// pseudo-vector, mapped with det(M)·M where M maps the axes. That is:
//    BeamNG  f = (-accY, -accX, -accZ) - g_body,  ω = (-rollRate, -pitchRate, -yawRate),
//            α likewise; euler = (rollPos, -pitchPos, yawPos) (motionSim.lua already negates the
//            roll and yaw angles and not the rates); speed |vel| forward (the velocity is in world
//            axes, and the heading's zero is not documented).
//    Forza   f = (AccZ, AccX, -AccY) - g_body,  ω = (-AngVelZ, -AngVelX, AngVelY),
//            euler = (-Roll, -Pitch, Yaw), v = (VelZ, VelX, -VelY); α by differencing ω over the
//            game's TimestampMS, low-passed.
// g_body = g (-sinθ, sinφ cosθ, cosφ cosθ) is gravity in body axes from the packet's roll φ and
// pitch θ (both games send acceleration without gravity, so the specific force adds it back: at
// rest on level ground f = (0, 0, -g)). The rotation signs are inferred, not documented: check them
// on the rig with `otolith bridge --print` (docs/guide/bridge.md#check-the-axes-on-the-rig) and
// override with --invert. BeamNG's current script: getRollPitchYaw()'s pitch is read here as
// right-handed about +X (left), i.e. nose-down positive; one public mod (a hill-descent assist that
// engages at pitch <= -threshold) reads it nose-up positive, which would need --invert pitch-angle
// for the current script too — the rig check decides.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "controllers/core/types.hpp"

namespace otolith::server::bridge {

enum class GameProtocol : std::uint8_t { kBeamNg, kForza };
const char* protocol_name(GameProtocol protocol);
std::optional<GameProtocol> parse_protocol(std::string_view name);  ///< "beamng", "forza"
std::uint16_t default_port(GameProtocol protocol);                  ///< 4444, 5300

inline constexpr std::size_t kBeamNgPacketSize = 88;
inline constexpr std::size_t kForzaSledSize = 232;

/// What became of one datagram. Everything but kPublished is dropped and counted.
enum class PacketVerdict : std::uint8_t {
  kPublished = 0,
  kWrongSize,      ///< truncated, or no layout of the protocol has this length
  kBadMagic,       ///< BeamNG: not "BNG1"
  kPaused,         ///< Forza: IsRaceOn == 0 (menus, pause, replay)
  kNonFinite,      ///< a NaN or infinity in a field the bridge reads
  kImplausible,    ///< the converted sample fails the server's plausibility bounds
  kOutOfOrder,     ///< Forza: TimestampMS not after the last one (a late or duplicated datagram)
  kForeignSource,  ///< another sender while the followed one is live
};
inline constexpr std::size_t kVerdictCount = 8;
const char* verdict_name(PacketVerdict verdict);

/// One decoded datagram in the game's own terms, before any gate.
struct RawGameMotion {
  bool race_on = true;         ///< Forza IsRaceOn; BeamNG always true
  bool has_timestamp = false;  ///< Forza only
  std::uint32_t timestamp_ms = 0;
  bool has_angular_acceleration = false;
  VehicleSample sample;  ///< converted to our frame (t unset)
};

/// Decodes and converts one datagram; kPublished with `out` filled, or why it cannot be used.
/// `invert` flips the sign of the roll, pitch, yaw rotations (rates, accelerations, angles);
/// `invert_angles` the sign of the angles alone (a game version whose angles alone differ).
PacketVerdict decode_packet(GameProtocol protocol, const std::uint8_t* data, std::size_t size, RawGameMotion& out,
                            const std::array<bool, 3>& invert = {false, false, false},
                            const std::array<bool, 3>& invert_angles = {false, false, false});

/// A sender's address (IPv4 address and port packed, or any stable 64-bit key).
using SourceKey = std::uint64_t;

struct FollowerSettings {
  std::int64_t source_timeout_ns = 500'000'000;  ///< the followed sender is silent after this
  std::int64_t order_window_ms = 1000;           ///< Forza: a newer timestamp at most this far ahead
  double angular_acceleration_tau_s = 0.03;      ///< Forza: low-pass of the differenced rates (and wheel rate)
  /// Forza Dash: the steering wheel's angle at full steer (its Steer is normalized) [rad].
  double steering_lock_rad = 450.0 * 3.14159265358979323846 / 180.0;
  std::array<bool, 3> invert{false, false, false};         ///< --invert roll,pitch,yaw
  std::array<bool, 3> invert_angles{false, false, false};  ///< --invert roll-angle,pitch-angle,yaw-angle
};

/// The bridge's gate, one instance per protocol: follows one sender (the first heard, until it
/// is silent for source_timeout_ns), drops late/duplicated Forza datagrams (a pause or a silence
/// does not forget the order: only a new sender starts a new timeline), holds nothing back
/// otherwise. A timestamp jump outside the window starts a new timeline only when the next
/// datagram continues from it (a restarted race), like the server's sequence gate.
class TelemetryFollower {
 public:
  TelemetryFollower(GameProtocol protocol, const FollowerSettings& settings);

  /// The verdict for one datagram received at now_ns; on kPublished `sample` is ready to publish.
  PacketVerdict accept(const std::uint8_t* data, std::size_t size, SourceKey source, std::int64_t now_ns,
                       VehicleSample& sample);

  std::uint64_t count(PacketVerdict verdict) const { return counts_[static_cast<std::size_t>(verdict)]; }
  std::uint64_t total() const;
  bool following() const { return following_; }
  SourceKey followed() const { return followed_; }
  std::uint64_t takeovers() const { return takeovers_; }

 private:
  GameProtocol protocol_;
  FollowerSettings settings_;
  std::array<std::uint64_t, kVerdictCount> counts_{};
  bool following_ = false;
  SourceKey followed_ = 0;
  std::int64_t followed_heard_ns_ = 0;
  std::uint64_t takeovers_ = 0;
  // Forza timeline
  bool have_time_ = false;
  std::uint32_t last_ms_ = 0;
  bool have_candidate_ = false;
  std::uint32_t candidate_ms_ = 0;
  // Forza angular acceleration
  bool have_rate_ = false;
  Vec3 last_rate_ = Vec3::Zero();
  Vec3 alpha_ = Vec3::Zero();
  // Forza Dash steering wheel
  bool have_wheel_ = false;
  double last_wheel_ = 0.0, wheel_rate_ = 0.0;

  PacketVerdict note(PacketVerdict v) {
    ++counts_[static_cast<std::size_t>(v)];
    return v;
  }
  void restart_timeline();  // a new sender: its own timeline
  void restart_rates();     // a gap (pause, silence): no angular acceleration across it
};

}  // namespace otolith::server::bridge

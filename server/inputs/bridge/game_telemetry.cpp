#include "server/inputs/bridge/game_telemetry.hpp"

#include <cmath>
#include <cstring>

#include "controllers/core/vehicle_sample_check.hpp"

namespace otolith::server::bridge {
namespace {

// Little-endian reads at byte offsets (both games are x86 and send their structs as they are).
float f32(const std::uint8_t* p, std::size_t offset) {
  const std::uint32_t bits = static_cast<std::uint32_t>(p[offset]) | (static_cast<std::uint32_t>(p[offset + 1]) << 8) |
                             (static_cast<std::uint32_t>(p[offset + 2]) << 16) |
                             (static_cast<std::uint32_t>(p[offset + 3]) << 24);
  float v;
  std::memcpy(&v, &bits, sizeof v);
  return v;
}
std::uint32_t u32(const std::uint8_t* p, std::size_t offset) {
  return static_cast<std::uint32_t>(p[offset]) | (static_cast<std::uint32_t>(p[offset + 1]) << 8) |
         (static_cast<std::uint32_t>(p[offset + 2]) << 16) | (static_cast<std::uint32_t>(p[offset + 3]) << 24);
}

/// Gravity in body axes (z down) for roll phi and pitch theta (ZYX Euler angles).
Vec3 gravity_in_body(double phi, double theta) {
  return kGravity * Vec3(-std::sin(theta), std::sin(phi) * std::cos(theta), std::cos(phi) * std::cos(theta));
}

bool finite_all(const float* v, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i)
    if (!std::isfinite(v[i])) return false;
  return true;
}

Vec3 signs(const std::array<bool, 3>& invert) {
  return Vec3(invert[0] ? -1.0 : 1.0, invert[1] ? -1.0 : 1.0, invert[2] ? -1.0 : 1.0);
}

// BeamNG MotionSim v1: "BNG1" + 21 float32, in this order from byte 4.
enum BeamNgField : std::size_t {
  kPosX,
  kPosY,
  kPosZ,
  kVelX,
  kVelY,
  kVelZ,
  kAccX,
  kAccY,
  kAccZ,
  kUpX,
  kUpY,
  kUpZ,
  kRollPos,
  kPitchPos,
  kYawPos,
  kRollRate,
  kPitchRate,
  kYawRate,
  kRollAcc,
  kPitchAcc,
  kYawAcc,
  kBeamNgFields
};

// `sign` flips a rotation (rate, acceleration and angle), `angle_sign` its angle alone (--invert AXIS-angle).
PacketVerdict decode_beamng(const std::uint8_t* data, std::size_t size, RawGameMotion& out, const Vec3& sign,
                            const Vec3& angle_sign) {
  if (size != kBeamNgPacketSize) return PacketVerdict::kWrongSize;
  if (std::memcmp(data, "BNG1", 4) != 0) return PacketVerdict::kBadMagic;
  float v[kBeamNgFields];
  for (std::size_t i = 0; i < kBeamNgFields; ++i) v[i] = f32(data, 4 + 4 * i);
  // The world position is not used (and may be far from the origin); everything else must be finite.
  if (!finite_all(v + kVelX, kBeamNgFields - kVelX)) return PacketVerdict::kNonFinite;
  VehicleSample& s = out.sample;
  // Vehicle axes +X left, +Y backward, +Z up → ours x forward, y right, z down: M = -[e_y; e_x; e_z].
  const Vec3 angle = sign.cwiseProduct(angle_sign);  // the angles' signs
  const Vec3 euler(angle(0) * v[kRollPos], -angle(1) * v[kPitchPos], angle(2) * v[kYawPos]);
  const Vec3 acceleration(-v[kAccY], -v[kAccX], -v[kAccZ]);
  s.euler = euler;
  s.specific_force = acceleration - gravity_in_body(euler(0), euler(1));
  // Roll about +Y (back), pitch about +X (left), yaw about +Z (up), right-handed; det M = +1.
  s.angular_velocity = Vec3(-sign(0) * v[kRollRate], -sign(1) * v[kPitchRate], -sign(2) * v[kYawRate]);
  s.angular_acceleration = Vec3(-sign(0) * v[kRollAcc], -sign(1) * v[kPitchAcc], -sign(2) * v[kYawAcc]);
  s.velocity = Vec3(std::sqrt(static_cast<double>(v[kVelX]) * v[kVelX] + static_cast<double>(v[kVelY]) * v[kVelY] +
                              static_cast<double>(v[kVelZ]) * v[kVelZ]),
                    0.0, 0.0);
  out.race_on = true;
  out.has_timestamp = false;
  out.has_angular_acceleration = true;
  return PacketVerdict::kPublished;
}

// Forza Data Out "Sled" byte offsets (Forza Motorsport Data Out Documentation).
constexpr std::size_t kIsRaceOn = 0, kTimestampMs = 4, kAccelerationX = 20, kVelocityX = 32, kAngularVelocityX = 44,
                      kYaw = 56, kPitch = 60, kRoll = 64;

bool forza_size(std::size_t size) {
  // Sled; Dash (FM7, FM 2023); Horizon 4 / 5 Dash variants (the sled record comes first in all).
  return size == kForzaSledSize || size == 311 || size == 323 || size == 324 || size == 331;
}

PacketVerdict decode_forza(const std::uint8_t* data, std::size_t size, RawGameMotion& out, const Vec3& sign,
                           const Vec3& angle_sign) {
  if (!forza_size(size)) return PacketVerdict::kWrongSize;
  out.race_on = static_cast<std::int32_t>(u32(data, kIsRaceOn)) != 0;
  out.has_timestamp = true;
  out.timestamp_ms = u32(data, kTimestampMs);
  if (!out.race_on) return PacketVerdict::kPaused;
  float a[3], v[3], w[3], ypr[3];
  for (std::size_t i = 0; i < 3; ++i) {
    a[i] = f32(data, kAccelerationX + 4 * i);
    v[i] = f32(data, kVelocityX + 4 * i);
    w[i] = f32(data, kAngularVelocityX + 4 * i);
  }
  ypr[0] = f32(data, kYaw);
  ypr[1] = f32(data, kPitch);
  ypr[2] = f32(data, kRoll);
  if (!finite_all(a, 3) || !finite_all(v, 3) || !finite_all(w, 3) || !finite_all(ypr, 3))
    return PacketVerdict::kNonFinite;
  VehicleSample& s = out.sample;
  // Car axes X right, Y up, Z forward (left-handed) → ours: x = Z, y = X, z = -Y; det M = -1, so a
  // rotation (pseudo-vector) maps with -M: (ωx, ωy, ωz) = (-ωZ, -ωX, ωY).
  const Vec3 angle = sign.cwiseProduct(angle_sign);  // the angles' signs
  const Vec3 euler(-angle(0) * ypr[2], -angle(1) * ypr[1], angle(2) * ypr[0]);
  s.euler = euler;
  s.specific_force = Vec3(a[2], a[0], -a[1]) - gravity_in_body(euler(0), euler(1));
  s.angular_velocity = Vec3(-sign(0) * w[2], -sign(1) * w[0], sign(2) * w[1]);
  s.angular_acceleration = Vec3::Zero();  // differenced by the follower
  s.velocity = Vec3(v[2], v[0], -v[1]);
  out.has_angular_acceleration = false;
  if (size >= 311) {
    // The Dash fields after the sled record (12 bytes later in the Horizon variants): Accel U8 and
    // Brake U8 (0..255) at +71 and +72, Steer S8 (−127..127) at +76. The wheel's angle is the
    // normalized steer here; the follower scales it (FollowerSettings::steering_lock_rad).
    const std::size_t dash = size == 323 || size == 324 ? 244 : 232;
    s.driver.valid = true;
    s.driver.throttle = static_cast<double>(data[dash + 71]) / 255.0;
    s.driver.brake = static_cast<double>(data[dash + 72]) / 255.0;
    s.driver.steering_wheel_angle = static_cast<double>(static_cast<std::int8_t>(data[dash + 76])) / 127.0;
    s.driver.steering_wheel_rate = 0.0;
  }
  return PacketVerdict::kPublished;
}

}  // namespace

const char* protocol_name(GameProtocol protocol) {
  return protocol == GameProtocol::kBeamNg ? "beamng" : "forza";
}

std::optional<GameProtocol> parse_protocol(std::string_view name) {
  if (name == "beamng") return GameProtocol::kBeamNg;
  if (name == "forza") return GameProtocol::kForza;
  return std::nullopt;
}

std::uint16_t default_port(GameProtocol protocol) {
  return protocol == GameProtocol::kBeamNg ? 4444 : 5300;
}

const char* verdict_name(PacketVerdict verdict) {
  switch (verdict) {
    case PacketVerdict::kPublished:
      return "published";
    case PacketVerdict::kWrongSize:
      return "wrong_size";
    case PacketVerdict::kBadMagic:
      return "bad_magic";
    case PacketVerdict::kPaused:
      return "paused";
    case PacketVerdict::kNonFinite:
      return "non_finite";
    case PacketVerdict::kImplausible:
      return "implausible";
    case PacketVerdict::kOutOfOrder:
      return "out_of_order";
    case PacketVerdict::kForeignSource:
      return "foreign_source";
  }
  return "unknown";
}

PacketVerdict decode_packet(GameProtocol protocol, const std::uint8_t* data, std::size_t size, RawGameMotion& out,
                            const std::array<bool, 3>& invert, const std::array<bool, 3>& invert_angles) {
  out = RawGameMotion{};
  if (data == nullptr) return PacketVerdict::kWrongSize;
  const Vec3 sign = signs(invert), angle_sign = signs(invert_angles);
  return protocol == GameProtocol::kBeamNg ? decode_beamng(data, size, out, sign, angle_sign)
                                           : decode_forza(data, size, out, sign, angle_sign);
}

TelemetryFollower::TelemetryFollower(GameProtocol protocol, const FollowerSettings& settings)
    : protocol_(protocol), settings_(settings) {}

std::uint64_t TelemetryFollower::total() const {
  std::uint64_t n = 0;
  for (const auto c : counts_) n += c;
  return n;
}

void TelemetryFollower::restart_timeline() {
  have_time_ = false;
  have_candidate_ = false;
  restart_rates();
}

void TelemetryFollower::restart_rates() {
  have_rate_ = false;
  alpha_ = Vec3::Zero();
  have_wheel_ = false;
  wheel_rate_ = 0.0;
}

PacketVerdict TelemetryFollower::accept(const std::uint8_t* data, std::size_t size, SourceKey source,
                                        std::int64_t now_ns, VehicleSample& sample) {
  const bool followed_live = following_ && now_ns - followed_heard_ns_ <= settings_.source_timeout_ns;
  if (following_ && source != followed_ && followed_live) return note(PacketVerdict::kForeignSource);
  if (!following_ || source != followed_) {
    following_ = true;
    followed_ = source;
    ++takeovers_;
    restart_timeline();
  } else if (!followed_live) {
    restart_rates();  // silent for a while (a paused game): no rate difference across the gap
  }
  followed_heard_ns_ = now_ns;

  RawGameMotion raw;
  const PacketVerdict decoded = decode_packet(protocol_, data, size, raw, settings_.invert, settings_.invert_angles);
  // A pause keeps the race's timeline: a late datagram of it is still late after the pause (it
  // let one through before, rolled as it was 0.3 s earlier). A new race's jump of TimestampMS is
  // taken like any other, when the datagram after it continues from it.
  if (decoded == PacketVerdict::kPaused) {
    restart_rates();
    // Pause datagrams in order move the timeline on (the game's clock runs while it is paused).
    if (raw.has_timestamp && have_time_) {
      const auto d = static_cast<std::int64_t>(static_cast<std::int32_t>(raw.timestamp_ms - last_ms_));
      if (d > 0 && d <= settings_.order_window_ms) last_ms_ = raw.timestamp_ms;
    }
  }
  if (decoded != PacketVerdict::kPublished) return note(decoded);

  double dt_s = 0.0;
  if (raw.has_timestamp) {
    // Wrapping U32 milliseconds: the signed difference orders them.
    const auto ahead = [](std::uint32_t t, std::uint32_t ref) {
      return static_cast<std::int64_t>(static_cast<std::int32_t>(t - ref));
    };
    if (have_time_) {
      const std::int64_t d = ahead(raw.timestamp_ms, last_ms_);
      if (d > 0 && d <= settings_.order_window_ms) {
        dt_s = static_cast<double>(d) * 1e-3;
      } else if (d <= 0 && d >= -settings_.order_window_ms) {
        return note(PacketVerdict::kOutOfOrder);
      } else {
        // Far off: a new timeline only if the next datagram continues from this one.
        const std::int64_t dc = have_candidate_ ? ahead(raw.timestamp_ms, candidate_ms_) : 0;
        if (!(have_candidate_ && dc > 0 && dc <= settings_.order_window_ms)) {
          have_candidate_ = true;
          candidate_ms_ = raw.timestamp_ms;
          return note(PacketVerdict::kOutOfOrder);
        }
        have_rate_ = false;
        alpha_ = Vec3::Zero();
      }
    }
    have_time_ = true;
    have_candidate_ = false;
    last_ms_ = raw.timestamp_ms;
  }
  if (!raw.has_angular_acceleration) {
    const Vec3 rate = raw.sample.angular_velocity;
    if (have_rate_ && dt_s > 0.0) {
      const Vec3 alpha_raw = (rate - last_rate_) / dt_s;
      const double k = 1.0 - std::exp(-dt_s / settings_.angular_acceleration_tau_s);
      alpha_ += k * (alpha_raw - alpha_);
    }
    last_rate_ = rate;
    have_rate_ = true;
    raw.sample.angular_acceleration = alpha_;
  }
  if (raw.sample.driver.valid) {
    // The steering wheel: the normalized steer times the lock, its rate differenced over the
    // game's time and low-passed like the angular acceleration.
    DriverControls& d = raw.sample.driver;
    d.steering_wheel_angle *= settings_.steering_lock_rad;
    if (have_wheel_ && dt_s > 0.0) {
      const double k = 1.0 - std::exp(-dt_s / settings_.angular_acceleration_tau_s);
      wheel_rate_ += k * ((d.steering_wheel_angle - last_wheel_) / dt_s - wheel_rate_);
    }
    last_wheel_ = d.steering_wheel_angle;
    have_wheel_ = true;
    d.steering_wheel_rate = wheel_rate_;
  }
  if (implausibility(raw.sample) != nullptr) return note(PacketVerdict::kImplausible);
  sample = raw.sample;
  return note(PacketVerdict::kPublished);
}

}  // namespace otolith::server::bridge

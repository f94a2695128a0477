// Game telemetry datagrams written field by field from the published layouts, for the bridge's
// unit and integration tests. The byte offsets are typed in from the documents (BeamNG's
// motionSim.lua struct, Forza's "Data Out" documentation), not taken from the decoder.
#pragma once

#include <cstdint>
#include <cstring>
#include <vector>

namespace otolith::testing::game {

inline void put_f32(std::vector<std::uint8_t>& p, std::size_t offset, float v) {
  std::uint32_t bits;
  std::memcpy(&bits, &v, 4);
  for (int i = 0; i < 4; ++i) p[offset + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(bits >> (8 * i));
}
inline void put_u32(std::vector<std::uint8_t>& p, std::size_t offset, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) p[offset + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(v >> (8 * i));
}

// BeamNG MotionSim v1 (motionSim.lua's motionSim_t): "BNG1" @0, then float32 posX @4, posY @8,
// posZ @12, velX @16, velY @20, velZ @24, accX @28, accY @32, accZ @36, upVecX @40, upVecY @44,
// upVecZ @48, rollPos @52, pitchPos @56, yawPos @60, rollRate @64, pitchRate @68, yawRate @72,
// rollAcc @76, pitchAcc @80, yawAcc @84: 88 bytes.
struct BeamNg {
  float vel[3] = {0, 0, 0}, acc[3] = {0, 0, 0}, angle[3] = {0, 0, 0}, rate[3] = {0, 0, 0}, racc[3] = {0, 0, 0};
  std::vector<std::uint8_t> bytes() const {
    std::vector<std::uint8_t> p(88, 0);
    std::memcpy(p.data(), "BNG1", 4);
    put_f32(p, 4, 1234.5f);  // world position: anywhere on the map
    put_f32(p, 8, -987.0f);
    put_f32(p, 12, 55.0f);
    for (std::size_t i = 0; i < 3; ++i) {
      put_f32(p, 16 + 4 * i, vel[i]);
      put_f32(p, 28 + 4 * i, acc[i]);
      put_f32(p, 52 + 4 * i, angle[i]);
      put_f32(p, 64 + 4 * i, rate[i]);
      put_f32(p, 76 + 4 * i, racc[i]);
    }
    put_f32(p, 48, 1.0f);  // up vector (0, 0, 1)
    return p;
  }
};

// Forza Data Out "Sled": IsRaceOn S32 @0, TimestampMS U32 @4, EngineMaxRpm @8, EngineIdleRpm @12,
// CurrentEngineRpm @16, AccelerationX/Y/Z @20/24/28, VelocityX/Y/Z @32/36/40,
// AngularVelocityX/Y/Z @44/48/52, Yaw @56, Pitch @60, Roll @64, ... 232 bytes in all.
struct Forza {
  std::int32_t race_on = 1;
  std::uint32_t ms = 1000;
  float acc[3] = {0, 0, 0}, vel[3] = {0, 0, 0}, w[3] = {0, 0, 0};
  float yaw = 0, pitch = 0, roll = 0;
  std::vector<std::uint8_t> bytes(std::size_t size = 232) const {
    std::vector<std::uint8_t> p(size, 0);
    put_u32(p, 0, static_cast<std::uint32_t>(race_on));
    put_u32(p, 4, ms);
    put_f32(p, 8, 8000.0f);
    put_f32(p, 12, 800.0f);
    put_f32(p, 16, 3500.0f);
    for (std::size_t i = 0; i < 3; ++i) {
      put_f32(p, 20 + 4 * i, acc[i]);
      put_f32(p, 32 + 4 * i, vel[i]);
      put_f32(p, 44 + 4 * i, w[i]);
    }
    put_f32(p, 56, yaw);
    put_f32(p, 60, pitch);
    put_f32(p, 64, roll);
    return p;
  }
};

}  // namespace otolith::testing::game

// The simulator's own prediction of the car's next seconds (VehiclePreview, docs/reference/dds.md):
// a plain fixed-size struct, as the DDS type is (a bounded array with a count), so that it crosses
// the real-time path (triple buffer, engine, algorithm) without allocation. What `otolith sim
// --preview` publishes and `otolith eval --preview` feeds the engine is the drive's own future,
// made by preview_of_drive(): the same function, the same path (docs/design/prediction.md).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "controllers/core/types.hpp"

namespace otolith::prediction {

inline constexpr std::size_t kMaxPreviewSamples = 80;

/// One future sample, `dt_s` after the VehicleState the preview extends; the rest as VehicleState.
struct PreviewPoint {
  double dt_s = 0.0;                         ///< [s], > 0, increasing along the preview
  Vec3 specific_force{0.0, 0.0, -kGravity};  ///< [m/s^2]
  Vec3 angular_velocity = Vec3::Zero();      ///< [rad/s]
  Vec3 angular_acceleration = Vec3::Zero();  ///< [rad/s^2]
  Vec3 euler = Vec3::Zero();                 ///< [rad]
  Vec3 velocity = Vec3::Zero();              ///< body axes [m/s]
};

struct VehiclePreview {
  std::uint64_t sequence_number = 0;        ///< the preview's own counter
  std::int64_t stamp_ns = 0;                ///< stamp_ns of the VehicleState it extends (publisher's clock)
  std::uint64_t state_sequence_number = 0;  ///< sequence_number of that VehicleState
  std::uint16_t count = 0;                  ///< samples used, <= kMaxPreviewSamples
  std::array<PreviewPoint, kMaxPreviewSamples> samples{};
};

/// nullptr when usable, else a static reason: count beyond kMaxPreviewSamples, a non-finite value,
/// times not strictly increasing from > 0, a sample outside the bounds a VehicleState must meet
/// (vehicle_sample_check.hpp).
const char* preview_implausibility(const VehiclePreview& preview);

/// The drive's own future as a simulator would publish it with sample `index` (sequence number
/// `state_sequence`, stamp `stamp_ns`): min(80, horizon/spacing) points every `spacing_s` from
/// `spacing_s` on, interpolated linearly in `drive` (uniformly sampled, any rate; beyond its end the
/// last sample held). horizon_s ≤ 0: count 0.
VehiclePreview preview_of_drive(const std::vector<VehicleSample>& drive, std::size_t index, double horizon_s,
                                double spacing_s, std::uint64_t state_sequence, std::int64_t stamp_ns);

/// The points a preview of `horizon_s` every `spacing_s` has (at most kMaxPreviewSamples).
std::size_t preview_count(double horizon_s, double spacing_s);

}  // namespace otolith::prediction

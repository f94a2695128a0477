#include "controllers/prediction/vehicle_preview.hpp"

#include <algorithm>
#include <cmath>

#include "controllers/core/vehicle_sample_check.hpp"

namespace otolith::prediction {

const char* preview_implausibility(const VehiclePreview& p) {
  if (p.count > kMaxPreviewSamples) return "count beyond 80";
  double last = 0.0;
  for (std::size_t i = 0; i < p.count; ++i) {
    const PreviewPoint& s = p.samples[i];
    if (!std::isfinite(s.dt_s)) return "non-finite dt_s";
    if (!(s.dt_s > last)) return "dt_s not increasing from > 0";
    last = s.dt_s;
    VehicleSample v;
    v.specific_force = s.specific_force;
    v.angular_velocity = s.angular_velocity;
    v.angular_acceleration = s.angular_acceleration;
    v.euler = s.euler;
    v.velocity = s.velocity;
    if (const char* why = implausibility(v)) return why;
  }
  return nullptr;
}

std::size_t preview_count(double horizon_s, double spacing_s) {
  if (!(horizon_s > 0.0) || !(spacing_s > 0.0)) return 0;
  const double n = std::floor(horizon_s / spacing_s + 1e-9);
  return static_cast<std::size_t>(std::min(n, static_cast<double>(kMaxPreviewSamples)));
}

VehiclePreview preview_of_drive(const std::vector<VehicleSample>& drive, std::size_t index, double horizon_s,
                                double spacing_s, std::uint64_t state_sequence, std::int64_t stamp_ns) {
  VehiclePreview p;
  p.sequence_number = state_sequence;
  p.stamp_ns = stamp_ns;
  p.state_sequence_number = state_sequence;
  if (drive.size() < 2 || index >= drive.size()) return p;
  const double period = (drive.back().t - drive.front().t) / static_cast<double>(drive.size() - 1);
  const std::size_t n = preview_count(horizon_s, spacing_s);
  const double last = static_cast<double>(drive.size() - 1);
  for (std::size_t i = 0; i < n; ++i) {
    const double dt = spacing_s * static_cast<double>(i + 1);
    const double at = std::min(static_cast<double>(index) + dt / period, last);
    const auto k = static_cast<std::size_t>(std::floor(at));
    const std::size_t k1 = std::min(k + 1, drive.size() - 1);
    const double u = at - static_cast<double>(k);
    const VehicleSample& a = drive[k];
    const VehicleSample& b = drive[k1];
    PreviewPoint& q = p.samples[i];
    q.dt_s = dt;
    q.specific_force = (1.0 - u) * a.specific_force + u * b.specific_force;
    q.angular_velocity = (1.0 - u) * a.angular_velocity + u * b.angular_velocity;
    q.angular_acceleration = (1.0 - u) * a.angular_acceleration + u * b.angular_acceleration;
    q.euler = (1.0 - u) * a.euler + u * b.euler;
    q.velocity = (1.0 - u) * a.velocity + u * b.velocity;
  }
  p.count = static_cast<std::uint16_t>(n);
  return p;
}

}  // namespace otolith::prediction

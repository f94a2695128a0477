#include "controllers/prediction/car_future.hpp"

#include <algorithm>
#include <cmath>

namespace otolith::prediction {
namespace {
FeltInput felt_input(const Vec3& f, const Vec3& w) {
  FeltInput x;
  x << f + Vec3(0.0, 0.0, kGravity), w;
  return x;
}
// x moves towards target by at most dt / time (time 0: at once).
double ramp(double x, double target, double dt, double time) {
  if (!(time > 0.0)) return target;
  return x + std::clamp(target - x, -dt / time, dt / time);
}
}  // namespace

const char* predictor_name(Predictor p) {
  switch (p) {
    case Predictor::kModel:
      return "model";
    case Predictor::kPedals:
      return "pedals";
    case Predictor::kRoute:
      return "route";
    case Predictor::kPreview:
      return "preview";
  }
  return "?";
}

const char* preview_verdict_name(PreviewVerdict v) {
  switch (v) {
    case PreviewVerdict::kNone:
      return "none";
    case PreviewVerdict::kUsed:
      return "used";
    case PreviewVerdict::kStale:
      return "stale";
    case PreviewVerdict::kInconsistent:
      return "inconsistent";
    case PreviewVerdict::kImplausible:
      return "implausible";
  }
  return "?";
}

void CarFuture::configure(const PredictionSettings& settings, std::shared_ptr<const RouteLaps> route, double dt_s) {
  settings_ = settings;
  dt_ = dt_s;
  pedals_.configure(settings.pedals);
  route_.configure(settings.use_route ? std::move(route) : nullptr, settings.route);
  reset();
}

void CarFuture::reset() {
  pedals_.reset();
  route_.reset();
  have_preview_ = false;
  judged_any_ = false;
  arrival_ = verdict_ = PreviewVerdict::kNone;
  preview_weight_ = pedal_weight_ = 0.0;
  present_stamp_ns_ = 0;
  witness_next_ = witness_count_ = 0;
}

PreviewVerdict CarFuture::judge(const VehiclePreview& p, const VehicleSample& present, std::int64_t stamp_ns,
                                std::uint64_t sequence) const {
  if (preview_implausibility(p) != nullptr) return PreviewVerdict::kImplausible;
  if (p.count == 0) return PreviewVerdict::kInconsistent;
  const std::int64_t age_ns = stamp_ns - p.stamp_ns;  // differences of stamps: no overflow in practice
  // It must refer to a state the stamps agree with: the one in use at its stamp, an older one at an
  // older stamp, a newer one at a newer stamp.
  if (p.state_sequence_number == sequence ? age_ns != 0 : (p.state_sequence_number < sequence) != (age_ns > 0))
    return PreviewVerdict::kInconsistent;
  const double age = static_cast<double>(age_ns) * 1e-9;
  if (std::abs(age) > settings_.preview_max_age_s) return PreviewVerdict::kStale;
  // Its start against the present: the preview at the present instant (the first sample, and the
  // change allowed over the time it lies ahead, when the present is before it).
  Vec3 f = p.samples[0].specific_force, w = p.samples[0].angular_velocity;
  double lead = p.samples[0].dt_s - age;
  if (lead < 0.0) {
    std::size_t i = 0;
    while (i + 1 < p.count && p.samples[i + 1].dt_s < age) ++i;
    const PreviewPoint& a = p.samples[i];
    const PreviewPoint& b = p.samples[std::min<std::size_t>(i + 1, p.count - 1)];
    const double span = b.dt_s - a.dt_s;
    const double u = span > 0.0 ? std::clamp((age - a.dt_s) / span, 0.0, 1.0) : 0.0;
    f = (1.0 - u) * a.specific_force + u * b.specific_force;
    w = (1.0 - u) * a.angular_velocity + u * b.angular_velocity;
    lead = 0.0;
  }
  const double tf = settings_.preview_force_tolerance_m_s2 + settings_.preview_force_allowance_m_s3 * lead;
  const double tw = settings_.preview_rate_tolerance_rad_s + settings_.preview_rate_allowance_rad_s2 * lead;
  if (((f - present.specific_force).cwiseAbs().maxCoeff() > tf ||
       (w - present.angular_velocity).cwiseAbs().maxCoeff() > tw) &&
      !vouched_for(present, stamp_ns))
    return PreviewVerdict::kInconsistent;
  return PreviewVerdict::kUsed;
}

// The newest preview used that reaches the present (its first point at or before it, its last
// remembered one at or after) predicted the present within the tolerances, with no allowance: the
// source has just told the truth about now. A source that starts to lie is believed for at most
// one first point's lead (sim: 0.05 s): by then its lie is the newest witness, and it is wrong.
bool CarFuture::vouched_for(const VehicleSample& present, std::int64_t stamp_ns) const {
  for (std::size_t n = 0; n < witness_count_; ++n) {
    const Witness& w = witnesses_[(witness_next_ + kWitnesses - 1 - n) % kWitnesses];
    const double age = static_cast<double>(stamp_ns - w.stamp_ns) * 1e-9;
    if (w.count == 0 || age < w.dt_s[0] - 1e-6 || age > w.dt_s[w.count - 1] + 1e-6) continue;  // stamps in ns
    std::size_t i = 0;
    while (i + 2 < w.count && w.dt_s[i + 1] < age) ++i;
    const std::size_t j = std::min(i + 1, w.count - 1);
    const double span = w.dt_s[j] - w.dt_s[i];
    const double u = span > 0.0 ? std::clamp((age - w.dt_s[i]) / span, 0.0, 1.0) : 0.0;
    const Eigen::Vector3d f = (1.0 - u) * w.force[i] + u * w.force[j];
    const Eigen::Vector3d r = (1.0 - u) * w.rate[i] + u * w.rate[j];
    return (f - present.specific_force).cwiseAbs().maxCoeff() <= settings_.preview_force_tolerance_m_s2 &&
           (r - present.angular_velocity).cwiseAbs().maxCoeff() <= settings_.preview_rate_tolerance_rad_s;
  }
  return false;
}

void CarFuture::remember(const VehiclePreview& p) {
  Witness& w = witnesses_[witness_next_];
  w.stamp_ns = p.stamp_ns;
  w.count = std::min<std::size_t>({static_cast<std::size_t>(p.count), kWitnessPoints, kMaxPreviewSamples});
  for (std::size_t i = 0; i < w.count; ++i) {
    w.dt_s[i] = p.samples[i].dt_s;
    w.force[i] = p.samples[i].specific_force;
    w.rate[i] = p.samples[i].angular_velocity;
  }
  witness_next_ = (witness_next_ + 1) % kWitnesses;
  witness_count_ = std::min(witness_count_ + 1, kWitnesses);
}

void CarFuture::observe(const VehicleSample& present, const FutureView& view) {
  present_stamp_ns_ = view.state_stamp_ns;
  present_velocity_ = present.velocity;
  present_pitch_ = present.euler.y();
  input_fade_ = view.input_fade;
  fade_rate_per_s_ = view.fade_rate_per_s;
  const double speed = std::max(present.velocity.x(), 0.0);
  const bool pedals = settings_.use_pedals && present.driver.valid;
  if (pedals) pedals_.observe(present.driver, speed, dt_);
  pedal_weight_ = ramp(pedal_weight_, pedals ? 1.0 : 0.0, dt_, settings_.blend_time_s);
  route_.observe(present, dt_, view.input_fade, view.fade_rate_per_s);

  PreviewVerdict v = PreviewVerdict::kNone;
  if (settings_.use_preview && view.preview != nullptr) {
    const VehiclePreview& p = *view.preview;
    if (!judged_any_ || p.sequence_number != judged_sequence_ || p.stamp_ns != judged_stamp_) {
      arrival_ = judge(p, present, view.state_stamp_ns, view.state_sequence);
      ++verdicts_[static_cast<std::size_t>(arrival_)];
      judged_any_ = true;
      judged_sequence_ = p.sequence_number;
      judged_stamp_ = p.stamp_ns;
      if (arrival_ == PreviewVerdict::kUsed) {
        preview_ = p;
        have_preview_ = true;
        remember(p);
      }
    }
    v = arrival_;
    // A preview that stops coming grows old.
    if (v == PreviewVerdict::kUsed &&
        static_cast<double>(view.state_stamp_ns - preview_.stamp_ns) * 1e-9 > settings_.preview_max_age_s)
      v = PreviewVerdict::kStale;
  }
  verdict_ = v;
  preview_weight_ = ramp(preview_weight_, v == PreviewVerdict::kUsed ? 1.0 : 0.0, dt_, settings_.blend_time_s);
  if (!have_preview_) preview_weight_ = 0.0;
}

Predictor CarFuture::predictor() const {
  if (preview_weight_ >= 0.5) return Predictor::kPreview;
  if ((1.0 - preview_weight_) * route_weight() >= 0.5) return Predictor::kRoute;
  if (pedal_weight_ >= 0.5) return Predictor::kPedals;
  return Predictor::kModel;
}

PreviewEnd CarFuture::fill(const FeltInput& now, Eigen::Ref<Matrix6X> out, const FeltInput& mean,
                           double mean_gain) const {
  out.setZero();
  PreviewEnd end;
  end.column = out.cols();
  if (preview_weight_ > 0.0) end = fill_preview(now, preview_weight_, out, mean, mean_gain);
  const double route = (1.0 - preview_weight_) * route_weight();
  if (route > 0.0) route_.add_prediction(now, dt_, route, out);
  return end;
}

// Piecewise linear through the present (τ = 0) and the preview's samples still ahead (τ_i = dt_i −
// the preview's age), up to its last; beyond it nothing (the caller's model continues from there).
PreviewEnd CarFuture::fill_preview(const FeltInput& now, double weight, Eigen::Ref<Matrix6X> out, const FeltInput& mean,
                                   double mean_gain) const {
  const VehiclePreview& p = preview_;
  const double age = static_cast<double>(present_stamp_ns_ - p.stamp_ns) * 1e-9;
  PreviewEnd end;
  end.column = out.cols();
  end.weight = weight;
  end.mean = mean;
  double tau_a = 0.0;
  FeltInput a = now;
  std::size_t next = 0;
  while (next < p.count && p.samples[next].dt_s - age <= 0.0) ++next;
  double tau_b = 0.0;
  FeltInput b = now;
  // For force_x_held: gravity's share of f_x at a and b, g·sin θ; the velocity at a, b and before
  // a; how far the preview's f_x is from what its velocities and pitch make, summed over its ticks.
  double gravity_a = kGravity * std::sin(present_pitch_), gravity_b = gravity_a;
  double tau_before = 0.0;
  Vec3 v_before = present_velocity_, v_a = present_velocity_, v_b = present_velocity_;
  double unexplained = 0.0;
  auto load = [&](std::size_t i) {
    tau_b = p.samples[i].dt_s - age;
    b = felt_input(p.samples[i].specific_force, p.samples[i].angular_velocity);
    gravity_b = kGravity * std::sin(p.samples[i].euler.y());
    v_b = p.samples[i].velocity;
  };
  // The engine fades the preview's forces, rates and angles but not its velocities (CueingEngine):
  // the car's acceleration from them is weighted by the fade's weight at τ.
  auto fade_at = [&](double tau) { return fade_weight(std::min(1.0, input_fade_ + tau * fade_rate_per_s_)); };
  bool beyond = next >= p.count;
  if (!beyond) load(next);
  for (Eigen::Index k = 0; k < out.cols(); ++k) {
    const double tau = static_cast<double>(k) * dt_;
    while (!beyond && tau > tau_b) {
      tau_before = tau_a;
      v_before = v_a;
      tau_a = tau_b;
      a = b;
      gravity_a = gravity_b;
      v_a = v_b;
      if (++next < p.count)
        load(next);
      else
        beyond = true;
    }
    if (beyond) {
      end.column = k;
      end.last = a;
      end.tau = tau_a;
      // a_x = v̇_x + ω_y v_z − ω_z v_y over the last span, plus g·sin θ. A preview whose f_x its
      // velocities and pitch do not explain (on average over it, beyond the start check's force
      // tolerance: velocities left at 0, another frame) keeps its last f_x held, as before.
      const double span = tau_a - tau_before;
      const double v_dot = span > 0.0 ? (v_a.x() - v_before.x()) / span : 0.0;
      end.force_x_held = fade_at(tau_a) * v_dot + a(4) * v_a.z() - a(5) * v_a.y() + gravity_a;
      if (k > 1 && std::abs(unexplained) / static_cast<double>(k - 1) > settings_.preview_force_tolerance_m_s2)
        end.force_x_held = a(0);
      return end;
    }
    const double span = tau_b - tau_a;
    const double u = span > 0.0 ? (tau - tau_a) / span : 1.0;
    const FeltInput w = (1.0 - u) * a + u * b;
    out.col(k) += weight * w;
    if (k > 0) {
      end.mean += (w - end.mean) * mean_gain;
      const Vec3 v = (1.0 - u) * v_a + u * v_b;
      const double v_dot = span > 0.0 ? (v_b.x() - v_a.x()) / span : 0.0;
      unexplained +=
          w(0) - ((1.0 - u) * gravity_a + u * gravity_b) - (w(4) * v.z() - w(5) * v.y()) - fade_at(tau) * v_dot;
    }
  }
  return end;
}

}  // namespace otolith::prediction

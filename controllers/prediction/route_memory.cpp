#include "controllers/prediction/route_memory.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace otolith::prediction {
namespace {
constexpr double kMovingSpeed = 0.5;     // [m/s]: slower is standing (waiting at a stop)
constexpr double kRatioSpeed = 1.0;      // the speed ratio is measured above this lap speed
constexpr double kErrorTime = 0.3;       // [s] low-pass of the disagreement as it grows
constexpr double kForgetTime = 2.0;      // [s] … and as it shrinks: a lap that disagreed is not trusted
                                         // again at its first coincidental agreement (another route)
constexpr double kStopReach = 1.0;       // [m]: a standing present is at the lap's stop this close ahead
constexpr double kMinInformation = 0.1;  // share of the rise rate where the lap says nothing
constexpr double kMinFade = 0.1;         // below this engage-fade weight the present says too little
double keep(double dt, double tau) {
  return tau > 0.0 ? std::exp(-dt / tau) : 0.0;
}
}  // namespace

std::shared_ptr<const RouteLaps> make_route_laps(
    const std::vector<std::pair<std::string, std::vector<VehicleSample>>>& drives) {
  auto laps = std::make_shared<RouteLaps>();
  for (const auto& [name, samples] : drives) {
    if (samples.size() < 2) throw std::invalid_argument("route lap " + name + ": fewer than two samples");
    RouteLap lap;
    lap.name = name;
    const std::size_t n = samples.size();
    lap.dt_s = (samples.back().t - samples.front().t) / static_cast<double>(n - 1);
    if (!(lap.dt_s > 0.0)) throw std::invalid_argument("route lap " + name + ": time does not advance");
    lap.input.reserve(n);
    lap.speed.reserve(n);
    lap.distance.reserve(n);
    double top = 0.0;
    for (std::size_t k = 0; k < n; ++k) {
      const VehicleSample& s = samples[k];
      if (std::abs(s.t - samples.front().t - static_cast<double>(k) * lap.dt_s) > 0.01 * lap.dt_s)
        throw std::invalid_argument("route lap " + name + ": not uniformly sampled");
      FeltInput w;
      w << s.specific_force + Vec3(0.0, 0.0, kGravity), s.angular_velocity;
      lap.input.push_back(w);
      const double v = std::max(s.velocity.x(), 0.0);
      top = std::max(top, v);
      lap.distance.push_back(k == 0 ? 0.0 : lap.distance.back() + 0.5 * (v + lap.speed.back()) * lap.dt_s);
      lap.speed.push_back(v);
    }
    // The road's shake, through the same causal low-pass as the present's (observe()).
    lap.road.reserve(n);
    const double gain = 1.0 - keep(lap.dt_s, kRoadSmoothingS);
    Eigen::Vector3d slow = lap.input.front().segment<3>(2);
    for (const FeltInput& w : lap.input) {
      slow += (w.segment<3>(2) - slow) * gain;
      lap.road.push_back(w.segment<3>(2) - slow);
    }
    if (top < 1.0)
      throw std::invalid_argument("route lap " + name +
                                  ": no forward speed (v_x) in it: route memory needs the velocity");
    laps->laps.push_back(std::move(lap));
  }
  return laps;
}

void RouteTracker::configure(std::shared_ptr<const RouteLaps> laps, const RouteSettings& settings) {
  laps_ = std::move(laps);
  settings_ = settings;
  follow_.assign(laps_ ? laps_->laps.size() : 0, Follow{});
  reset();
}

void RouteTracker::reset() {
  for (Follow& f : follow_) f = Follow{};
  distance_ = 0.0;
  speed_ = -1.0;
  fade_ = 1.0;
  fade_rate_ = 0.0;
  road_slow_.setZero();
  have_road_ = false;
  best_ = follow_.empty() ? -1 : 0;
}

namespace {
// v at a fractional sample index, linearly between its samples (clamped to the lap).
template <class T>
T interpolate(const std::vector<T>& v, double index) {
  const double at = std::clamp(index, 0.0, static_cast<double>(v.size() - 1));
  const auto k = static_cast<std::size_t>(at);
  const std::size_t k1 = std::min(k + 1, v.size() - 1);
  const double u = at - static_cast<double>(k);
  return (1.0 - u) * v[k] + u * v[k1];
}
}  // namespace

Eigen::Vector3d RouteTracker::lap_road_at(const RouteLap& lap, double index) const {
  return interpolate(lap.road, index);
}

double RouteTracker::lap_value(const std::vector<double>& v, double index) const {
  return interpolate(v, index);
}

FeltInput RouteTracker::lap_input(const RouteLap& lap, double index) const {
  return interpolate(lap.input, index);
}

namespace {
// The lap's (f − f_rest, ω) as the present's speed would feel it: the road's curvature and its
// bumps lie at places, so lateral and vertical force go with v² (a_y = v²κ, z̈ = v²h''), the rates
// with v (r = vκ); the longitudinal force is the driver's, not warped.
FeltInput warped(FeltInput w, double ratio) {
  w(1) *= ratio * ratio;
  w(2) *= ratio * ratio;
  w.tail<3>() *= ratio;
  return w;
}
// The agreement scale of channel c of (f − f_rest, ω).
double tolerance(const RouteSettings& s, int c) {
  switch (c) {
    case 0:
    case 1:
      return s.force_tolerance_m_s2;
    case 2:
      return s.road_tolerance_m_s2;
    case 3:
    case 4:
      return s.road_rate_tolerance_rad_s;
    default:
      return s.rate_tolerance_rad_s;
  }
}
double ratio_of(double v, double v_lap) {
  if (v_lap < kRatioSpeed || v < kRatioSpeed) return 1.0;
  return std::clamp(v / v_lap, 0.5, 2.0);
}
}  // namespace

void RouteTracker::observe(const VehicleSample& present, double dt, double fade, double fade_rate_per_s) {
  if (!enabled()) return;
  fade_ = fade;
  fade_rate_ = fade_rate_per_s;
  const double weight = fade_weight(fade);
  const double v = std::max(present.velocity.x(), 0.0);
  // The distance driven over this tick (the first sample is the start: distance 0).
  const double moved = speed_ >= 0.0 ? 0.5 * (v + speed_) * dt : 0.0;
  const double before = distance_;
  distance_ += moved;
  speed_ = v;
  // The present's motion unfaded (the velocity is not faded): while the engage fade is in its first
  // part it says too little to judge a lap by (was: the faded present against the lap, a
  // disagreement of the whole lap's motion at the start of every drive).
  FeltInput now;
  now << present.specific_force + Vec3(0.0, 0.0, kGravity), present.angular_velocity;
  const bool judge = weight >= kMinFade;
  if (judge) {
    now /= weight;
    if (!have_road_) road_slow_ = now.segment<3>(2);
    have_road_ = true;
    road_slow_ += (now.segment<3>(2) - road_slow_) * (1.0 - keep(dt, kRoadSmoothingS));
  }
  const Eigen::Vector3d road_now = now.segment<3>(2) - road_slow_;
  const RouteSettings& s = settings_;
  double best_confidence = -1.0;
  for (std::size_t j = 0; j < follow_.size(); ++j) {
    const RouteLap& lap = laps_->laps[j];
    Follow& f = follow_[j];
    const double last = static_cast<double>(lap.speed.size() - 1);
    const double v_lap = lap_value(lap.speed, f.index);
    if (v_lap > kMovingSpeed) {
      // The lap advances by the distance the present drove this tick, corrected towards the present's
      // distance where it was before it (was: the distance after it, which kept every lap one tick of
      // driving ahead of the present for good).
      const double ds = before - lap_value(lap.distance, f.index);
      const double step = (moved + dt * s.distance_gain_per_s * ds) / v_lap / lap.dt_s;
      f.index += std::clamp(step, 0.0, 3.0 * dt / lap.dt_s);
      if (v < kMovingSpeed) {
        // The present stands where the lap still rolls: at the lap's stop if it lies within
        // kStopReach ahead (the pull alone only approaches it).
        auto k = static_cast<std::size_t>(std::ceil(f.index));
        while (k + 1 < lap.speed.size() && lap.speed[k] > kMovingSpeed && lap.distance[k] - distance_ <= kStopReach)
          ++k;
        if (k < lap.speed.size() && lap.speed[k] <= kMovingSpeed && lap.distance[k] - distance_ <= kStopReach)
          f.index = static_cast<double>(k);
      }
    } else if (v < kMovingSpeed) {
      f.index += dt / lap.dt_s;  // both standing: the lap's stop runs its course with the present's
    } else {
      // The present drives off where the lap still stands: to the lap's departure.
      auto k = static_cast<std::size_t>(f.index);
      while (k + 1 < lap.speed.size() && lap.speed[k] <= kMovingSpeed) ++k;
      f.index = static_cast<double>(k);
    }
    f.index = std::min(f.index, last);
    if (!judge) {
      if (f.confidence > best_confidence) {
        best_confidence = f.confidence;
        best_ = static_cast<int>(j);
      }
      continue;
    }

    // Agreement with the lap where the present is now, the lap warped by the speed ratio: the
    // planar signals (f_x, f_y, yaw rate) and the road's (f_z, roll and pitch rates: bumps lie at
    // places along the road) in tolerance units, the planar ones' mean square and the road's sum of
    // squares, the worse of the two (was: the planar ones only; a rough road was a lap that said
    // nothing).
    const double ratio = ratio_of(v, lap_value(lap.speed, f.index));
    const FeltInput w = warped(lap_input(lap, f.index), ratio);
    auto units = [&](int c) { return (now(c) - w(c)) / tolerance(s, c); };
    auto square = [](double x) { return x * x; };
    const double planar = (square(units(0)) + square(units(1)) + square(units(5))) / 3.0;
    // The road's shake (f_z by v², roll and pitch rates by v) against the present's; the body's
    // slower pitch and roll (braking, cornering, whose timing is the driver's) are not compared.
    const Eigen::Vector3d lap_road = lap_road_at(lap, f.index);
    double road = 0.0;
    for (int c = 0; c < 3; ++c)
      road += square((road_now(c) - lap_road(c) * (c == 0 ? ratio * ratio : ratio)) / tolerance(s, c + 2));
    double e2 = std::max(planar, road);
    const bool at_limit = (ratio <= 0.5 || ratio >= 2.0) && v > 3.0;
    if (at_limit || f.index >= last) e2 = 9.0;  // another speed altogether, or past the lap's end
    f.error += (e2 - f.error) * (1.0 - keep(dt, e2 > f.error ? kErrorTime : kForgetTime));
    const double agreement = std::clamp(2.0 - std::sqrt(f.error), 0.0, 1.0);
    // Where the lap says something: a force or rate beyond its tolerance, or a stop the present
    // stands at too (a place along the route; was: a stop said nothing, so a lap that starts from
    // rest was hardly trusted when the present drove off).
    double said = 0.0;
    for (int c = 0; c < 6; ++c) said = std::max(said, std::abs(w(c)) / tolerance(s, c));
    if (v < kMovingSpeed && lap_value(lap.speed, f.index) < kMovingSpeed) said = 1.0;
    const double information = std::clamp(said, kMinInformation, 1.0);
    if (agreement < f.confidence)
      f.confidence += (agreement - f.confidence) * (1.0 - keep(dt, s.fall_time_s));
    else
      f.confidence += (agreement - f.confidence) * (1.0 - keep(dt * information, s.rise_time_s));
    if (f.confidence > best_confidence) {
      best_confidence = f.confidence;
      best_ = static_cast<int>(j);
    }
  }
}

double RouteTracker::confidence() const {
  return best_ >= 0 ? follow_[static_cast<std::size_t>(best_)].confidence : 0.0;
}

double RouteTracker::lap_time_s() const {
  if (best_ < 0) return -1.0;
  return follow_[static_cast<std::size_t>(best_)].index * laps_->laps[static_cast<std::size_t>(best_)].dt_s;
}

double RouteTracker::speed_ratio() const {
  if (best_ < 0 || speed_ < 0.0) return 1.0;
  const RouteLap& lap = laps_->laps[static_cast<std::size_t>(best_)];
  return ratio_of(speed_, lap_value(lap.speed, follow_[static_cast<std::size_t>(best_)].index));
}

void RouteTracker::add_prediction(const FeltInput& now, double dt, double weight,
                                  Eigen::Ref<Eigen::Matrix<double, 6, Eigen::Dynamic>> out) const {
  if (best_ < 0 || weight <= 0.0) return;
  const RouteLap& lap = laps_->laps[static_cast<std::size_t>(best_)];
  const Follow& f = follow_[static_cast<std::size_t>(best_)];
  const double ratio = speed_ratio();
  auto scaled = [&](double index) { return warped(lap_input(lap, index), ratio); };
  // Faded as the present will be at τ (the engage fade runs on: fade + τ·rate); was: unfaded, a
  // prediction of the whole lap's motion from a present faded towards rest.
  auto fade_at = [&](double tau) { return fade_weight(fade_rate_ > 0.0 ? fade_ + tau * fade_rate_ : fade_); };
  const FeltInput offset = now - fade_at(0.0) * scaled(f.index);
  const double step = ratio * dt / lap.dt_s;
  const double decay = keep(dt, settings_.offset_time_s);
  double fade = 1.0;
  for (Eigen::Index k = 0; k < out.cols(); ++k) {
    const double tau = static_cast<double>(k) * dt;
    out.col(k) += weight * (fade_at(tau) * scaled(f.index + step * static_cast<double>(k)) + fade * offset);
    fade *= decay;
  }
}

}  // namespace otolith::prediction

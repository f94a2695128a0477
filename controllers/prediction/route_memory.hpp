// Route memory (docs/design/prediction.md#route-memory): earlier laps of the same route predict the
// car's future from where it is along the route. Each lap is indexed by distance travelled; a
// tracker follows the present car along every lap (the lap's time advanced by the speed ratio,
// pulled towards the present's distance, waiting at the lap's stops as long as the present car
// stands) and predicts the lap's samples ahead of that point, time-warped by the present speed
// ratio (lateral force by its square, yaw rate by it: a_y = v²κ, r = vκ), its offset from the
// present decaying over the horizon. A confidence per lap rises while the present agrees with the
// lap where the lap says something (a corner, braking) and falls quickly when it disagrees: a lap of
// another route, or a driver who does something else, hands the prediction back to the model.
// configure() allocates; reset(), observe() and fill() do not.
#pragma once

#include <Eigen/Dense>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "controllers/core/types.hpp"

namespace otolith::prediction {

using FeltInput = Eigen::Matrix<double, 6, 1>;  ///< (f − f_rest, ω): f_rest = (0, 0, −g)

/// One recorded lap, at the driver's head, uniformly sampled.
struct RouteLap {
  std::string name;
  double dt_s = 0.01;
  std::vector<FeltInput> input;  ///< (f − f_rest, ω) per sample
  std::vector<double> speed;     ///< forward speed [m/s]
  std::vector<double> distance;  ///< travelled from the lap's start [m]
  /// The road's shake: (f_z − f_rest,z, ω_x, ω_y) less its causal low-pass (kRoadSmoothingS), what a
  /// rough road adds to the car body's slower heave, pitch and roll (braking, cornering).
  std::vector<Eigen::Vector3d> road;
};

inline constexpr double kRoadSmoothingS = 0.2;  ///< the road's shake is faster than this

struct RouteLaps {
  std::vector<RouteLap> laps;
};

/// Laps from drives already at the driver's head (name, samples; uniform sampling, a velocity).
/// Throws std::invalid_argument naming the lap: fewer than two samples, non-uniform time, no speed.
std::shared_ptr<const RouteLaps> make_route_laps(
    const std::vector<std::pair<std::string, std::vector<VehicleSample>>>& drives);

/// The engage fade's weight on the motion at fade 0..1 (CueingEngine::faded: a smoothstep).
inline double fade_weight(double fade) {
  const double x = fade < 0.0 ? 0.0 : (fade > 1.0 ? 1.0 : fade);
  return x * x * (3.0 - 2.0 * x);
}

struct RouteSettings {
  double force_tolerance_m_s2 = 1.0;        ///< agreement scale of f_x, f_y
  double rate_tolerance_rad_s = 0.05;       ///< of the yaw rate
  double road_tolerance_m_s2 = 0.7;         ///< of the road's shake in f_z (RouteLap::road)
  double road_rate_tolerance_rad_s = 0.05;  ///< … and in the roll and pitch rates
  double rise_time_s = 1.0;                 ///< confidence rises with this time constant where the lap is informative
  double fall_time_s = 0.2;                 ///< and falls with this one
  double offset_time_s = 0.3;               ///< the present's offset from the lap decays over the horizon so
  double distance_gain_per_s = 1.0;         ///< the lap's position is pulled towards the present's distance
};

class RouteTracker {
 public:
  void configure(std::shared_ptr<const RouteLaps> laps, const RouteSettings& settings);
  bool enabled() const { return laps_ != nullptr && !laps_->laps.empty(); }
  void reset();
  /// One loop tick: the present at the head (its velocity for the distance and the speed ratio),
  /// its motion faded in by fade_weight(fade) (the engage fade, growing by fade_rate_per_s): the
  /// lap is compared with the present unfaded, and predicted faded as the present will be.
  void observe(const VehicleSample& present, double dt_s, double fade = 1.0, double fade_rate_per_s = 0.0);
  /// The best lap's confidence 0..1 (0 without laps).
  double confidence() const;
  int best_lap() const { return best_; }
  /// The speed ratio present / best lap now.
  double speed_ratio() const;
  /// Where the present is in the best lap: its time there [s] (−1 without laps).
  double lap_time_s() const;
  /// out.col(k) += weight · the best lap's prediction at τ = k·dt_s (k = 0: the present `now`).
  void add_prediction(const FeltInput& now, double dt_s, double weight,
                      Eigen::Ref<Eigen::Matrix<double, 6, Eigen::Dynamic>> out) const;

 private:
  struct Follow {
    double index = 0.0;  // fractional sample index into the lap
    double error = 0.0;  // low-passed squared disagreement, tolerance units
    double confidence = 0.0;
  };
  FeltInput lap_input(const RouteLap& lap, double index) const;
  double lap_value(const std::vector<double>& v, double index) const;
  Eigen::Vector3d lap_road_at(const RouteLap& lap, double index) const;

  std::shared_ptr<const RouteLaps> laps_;
  RouteSettings settings_;
  std::vector<Follow> follow_;
  double distance_ = 0.0;                                // the present's, since reset
  double speed_ = -1.0;                                  // the present's, last tick (−1: none yet)
  double fade_ = 1.0, fade_rate_ = 0.0;                  // the present's engage fade, last tick
  Eigen::Vector3d road_slow_ = Eigen::Vector3d::Zero();  // the present's road signals low-passed
  bool have_road_ = false;
  int best_ = -1;
};

}  // namespace otolith::prediction

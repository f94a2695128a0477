#include "controllers/vehicle/scenarios.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>
#include <random>
#include <stdexcept>
#include <utility>

#include "controllers/vehicle/driver.hpp"
#include "controllers/vehicle/single_track_model.hpp"

namespace otolith::vehicle {
namespace {

constexpr double kPi = 3.14159265358979323846;

constexpr double kmh(double speed_km_h) {
  return speed_km_h / 3.6;
}

/// Everything that defines a scenario besides its name and duration.
struct ScenarioDefinition {
  double initial_speed_m_s = 0.0;
  Path path;
  std::vector<LongitudinalPhase> phases;
  RoadProfile road;
  DriverParams driver;
};

LongitudinalPhase phase(PhaseTrigger trigger, double trigger_value, LongitudinalMode mode, double target = 0.0,
                        double ramp_m_s2 = 2.0) {
  LongitudinalPhase p;
  p.trigger = trigger;
  p.trigger_value = trigger_value;
  p.mode = mode;
  p.target = target;
  p.ramp_m_s2 = ramp_m_s2;
  return p;
}

LongitudinalPhase speed_at_time(double t_s, double speed_m_s, double ramp_m_s2 = 2.0) {
  return phase(PhaseTrigger::kTime, t_s, LongitudinalMode::kSpeed, speed_m_s, ramp_m_s2);
}

LongitudinalPhase speed_at_distance(double s_m, double speed_m_s, double ramp_m_s2 = 2.0) {
  return phase(PhaseTrigger::kDistance, s_m, LongitudinalMode::kSpeed, speed_m_s, ramp_m_s2);
}

LongitudinalPhase brake_at_distance(double s_m, double deceleration_g) {
  return phase(PhaseTrigger::kDistance, s_m, LongitudinalMode::kAcceleration, -deceleration_g * kGravity);
}

LongitudinalPhase hold_from_start() {
  return phase(PhaseTrigger::kTime, 0.0, LongitudinalMode::kHold);
}

/// Road profile of ISO 8608 class `class_reference` G_d(n0) [m^3] (class B 64e-6, class C
/// 256e-6, geometric means), waviness 2, by the sum of sinusoids with random phases (Cebon,
/// Handbook of Vehicle-Road Interaction, 1999, ch. 3), pre-sampled on a 5 cm grid and linearly
/// interpolated. Own PRNG use only (raw mt19937_64 output), so it is the same on every platform.
class RoughRoad {
 public:
  RoughRoad(double class_reference_m3, double length_m, std::uint64_t seed)
      : heights_(std::make_shared<std::vector<double>>()) {
    constexpr int kWaves = 200;
    constexpr double kReferenceFrequency = 0.1;  // n0 [cycles/m]
    constexpr double kLowest = 0.011;            // ISO 8608 band [cycles/m]
    constexpr double kHighest = 2.83;
    std::mt19937_64 generator(seed);
    std::vector<double> amplitude(kWaves);
    std::vector<double> frequency(kWaves);
    std::vector<double> phase_rad(kWaves);
    const double ratio = kHighest / kLowest;
    for (int i = 0; i < kWaves; ++i) {
      const double lower = kLowest * std::pow(ratio, static_cast<double>(i) / kWaves);
      const double upper = kLowest * std::pow(ratio, static_cast<double>(i + 1) / kWaves);
      const double n = std::sqrt(lower * upper);
      const double psd = class_reference_m3 * std::pow(n / kReferenceFrequency, -2.0);
      frequency[i] = n;
      amplitude[i] = std::sqrt(2.0 * psd * (upper - lower));
      // 53 random bits -> [0, 1).
      phase_rad[i] = 2.0 * kPi * static_cast<double>(generator() >> 11) * 0x1.0p-53;
    }
    const auto count = static_cast<std::size_t>(std::ceil((length_m - kStart_m) / kGrid_m)) + 2;
    heights_->resize(count);
    for (std::size_t k = 0; k < count; ++k) {
      const double s = kStart_m + kGrid_m * static_cast<double>(k);
      double height = 0.0;
      for (int i = 0; i < kWaves; ++i) {
        height += amplitude[i] * std::cos(2.0 * kPi * frequency[i] * s + phase_rad[i]);
      }
      // Fade in over the first metres so the car does not start on a step.
      const double u = std::clamp((s - kFadeStart_m) / (kFadeEnd_m - kFadeStart_m), 0.0, 1.0);
      (*heights_)[k] = height * u * u * (3.0 - 2.0 * u);
    }
  }

  double operator()(double s_m) const {
    const double position = (s_m - kStart_m) / kGrid_m;
    if (position <= 0.0) return heights_->front();
    const auto k = static_cast<std::size_t>(position);
    if (k + 1 >= heights_->size()) return heights_->back();
    const double u = position - static_cast<double>(k);
    return (*heights_)[k] + u * ((*heights_)[k + 1] - (*heights_)[k]);
  }

 private:
  static constexpr double kStart_m = -10.0;
  static constexpr double kGrid_m = 0.05;
  static constexpr double kFadeStart_m = 10.0;
  static constexpr double kFadeEnd_m = 30.0;
  std::shared_ptr<std::vector<double>> heights_;
};

// ------------------------------------------------------------------------------------------------
// Scenario definitions. Lane changes go to the left (y < 0), as an overtaking manoeuvre in
// right-hand traffic.

ScenarioDefinition thesis_lane_change_brake() {
  // Thesis Figs. 4.1/4.4: 1.5 s steady at 45 km/h, one 3.5 m lane change over 2.75 s, then a
  // 0.55 g stop.
  ScenarioDefinition d;
  const double v = kmh(45.0);
  const double approach = 1.5 * v;
  const double change = 2.75 * v;
  d.initial_speed_m_s = v;
  d.path.straight(approach).lane_change(-3.5, change).straight(300.0);
  d.phases = {speed_at_time(0.0, v), brake_at_distance(approach + change + 2.0, 0.55)};
  return d;
}

ScenarioDefinition thesis_accelerate_lane_change_brake() {
  ScenarioDefinition d;
  d.path.straight(510.0).lane_change(-3.5, 125.0).straight(2000.0);
  d.phases = {hold_from_start(), speed_at_time(1.0, kmh(100.0), 3.0), brake_at_distance(950.0, 0.45)};
  return d;
}

ScenarioDefinition double_lane_change() {
  // ISO 3888-1 gates: 15 m entry lane, 30 m transition, 25 m offset lane (3.5 m), 25 m
  // transition, 30 m exit lane. The 3.5 m centre-line offset within the 30 m and 25 m sections
  // alone would need ~1.0 g and ~1.4 g at 80 km/h, so the driver's line uses the lane widths and
  // starts each cosine transition 5 m early: 40 m out, 35 m back (peak demand 0.55 g / 0.7 g).
  ScenarioDefinition d;
  const double v = kmh(80.0);
  const auto cosine = [](double offset_m, double length_m) {
    return [offset_m, length_m](double xi) {
      const double u = std::clamp(xi / length_m, 0.0, 1.0);
      return offset_m * 0.5 * (1.0 - std::cos(kPi * u));
    };
  };
  d.initial_speed_m_s = v;
  d.path.straight(2.0 * v + 10.0)
      .lateral_shift(40.0, cosine(-3.5, 40.0))
      .straight(15.0)
      .lateral_shift(35.0, cosine(3.5, 35.0))
      .straight(230.0);
  d.phases = {speed_at_time(0.0, v)};
  // A known, severe manoeuvre: the driver smooths more and looks further ahead.
  d.driver.feedforward_smoothing_s = 0.2;
  d.driver.preview_time_s = 0.4;
  return d;
}

ScenarioDefinition slalom() {
  // Eight cones 18 m apart on a straight line; the path passes them alternately ±1 m off the
  // cone line (entry and exit over one spacing, cosine arcs between cones). The driver cuts the
  // weave to about ±0.75 m.
  ScenarioDefinition d;
  const double v = kmh(60.0);
  constexpr double kSpacing = 18.0;
  constexpr int kCones = 8;
  constexpr double kAmplitude = 1.0;
  const double weave_end = kSpacing * kCones;  // the last cone
  d.initial_speed_m_s = v;
  d.path.straight(50.0)
      .lateral_shift(weave_end + kSpacing,
                     [=](double xi) {
                       if (xi <= kSpacing) {
                         const double u = std::clamp(xi / kSpacing, 0.0, 1.0);
                         return kAmplitude * 0.5 * (1.0 - std::cos(kPi * u));
                       }
                       if (xi <= weave_end) {
                         return kAmplitude * std::cos(kPi * (xi - kSpacing) / kSpacing);
                       }
                       // An even number of cones ends on the −A side.
                       const double u = std::clamp((xi - weave_end) / kSpacing, 0.0, 1.0);
                       return -kAmplitude * 0.5 * (1.0 + std::cos(kPi * u));
                     })
      .straight(200.0);
  d.phases = {speed_at_time(0.0, v)};
  return d;
}

ScenarioDefinition step_brake() {
  ScenarioDefinition d;
  d.initial_speed_m_s = kmh(100.0);
  d.path.straight(500.0);
  d.phases = {speed_at_time(0.0, kmh(100.0)),
              phase(PhaseTrigger::kTime, 1.0, LongitudinalMode::kAcceleration, -0.8 * kGravity)};
  return d;
}

ScenarioDefinition steady_corner() {
  // 60 km/h on R = 63 m: v²/R = 4.4 m/s² (0.45 g) for 15 s, 40 m clothoids in and out.
  ScenarioDefinition d;
  const double v = kmh(60.0);
  constexpr double kRadius = 63.0;
  constexpr double kTransition = 40.0;
  const double arc = 15.0 * v;
  d.initial_speed_m_s = v;
  d.path.straight(40.0).turn(kRadius, (arc + kTransition) / kRadius, kTransition).straight(300.0);
  d.phases = {speed_at_time(0.0, v)};
  return d;
}

ScenarioDefinition full_throttle() {
  ScenarioDefinition d;
  d.path.straight(1000.0);
  d.phases = {hold_from_start(), phase(PhaseTrigger::kTime, 1.0, LongitudinalMode::kFullThrottle)};
  return d;
}

ScenarioDefinition bumpy_road() {
  ScenarioDefinition d;
  const double v = kmh(70.0);
  d.initial_speed_m_s = v;
  d.path.straight(600.0);
  d.phases = {speed_at_time(0.0, v)};
  d.road = RoughRoad(256e-6, 600.0, 0x07011711ULL);  // ISO 8608 class C
  return d;
}

ScenarioDefinition mixed_drive() {
  // Laid out in distance so every corner is met at the speed it is meant for (nominal arrival
  // times in the comments).
  ScenarioDefinition d;
  d.path.straight(200.0)
      .turn(60.0, kPi / 2.0, 25.0)  // s 200-319, right corner at 50 km/h (0.33 g), t ~20-29 s
      .straight(700.0)              // to 90 km/h from s 340
      .lane_change(-3.5, 100.0)     // s 1019, t ~58 s
      .straight(300.0)
      .lane_change(3.5, 100.0)  // s 1419, t ~74 s
      .straight(300.0)
      .turn(300.0, -kPi / 3.0, 60.0)  // s 1819-2193, long left bend at 90 km/h (0.21 g)
      .straight(400.0)                // brake to 40 km/h from s 2393 (0.3 g)
      .turn(35.0, -kPi / 2.0, 20.0)   // s 2593-2668, left corner at 40 km/h (0.36 g), t ~130 s
      .straight(150.0)                // stop (0.35 g) from s 2718, stand 6 s, go to 70 km/h
      .turn(120.0, kPi / 2.0, 40.0)   // s 2818-3046, right bend at 70 km/h (0.32 g)
      .straight(400.0)
      .turn(150.0, -kPi / 4.0, 30.0)  // s 3446-3742, S-bend at 70 km/h (0.26 g)
      .turn(150.0, kPi / 4.0, 30.0)
      .straight(3000.0);  // brake (0.5 g) to a stop from s 4240, t ~230 s
  d.phases = {hold_from_start(),
              speed_at_time(2.0, kmh(50.0), 2.0),
              speed_at_distance(340.0, kmh(90.0), 2.0),
              speed_at_distance(2393.0, kmh(40.0), 3.0),
              brake_at_distance(2718.0, 0.35),
              phase(PhaseTrigger::kStoppedFor, 6.0, LongitudinalMode::kSpeed, kmh(70.0), 2.5),
              brake_at_distance(4240.0, 0.5)};
  return d;
}

ScenarioDefinition braking_into_turn() {
  // Yaw during a sustained pitch tilt, both ways (issue 24: the canals feel body rates, and with the
  // cab pitched a yaw is felt in roll, ω_x = φ̇ − ψ̇ sin θ): from 90 km/h a 0.36 g brake to 30 km/h
  // from s = 75 m (t ≈ 3 s, after the engage fade), turning into a 90° right corner (R 30 m, 20 m
  // clothoids) from s = 130 m while still braking (the cab pitched nose-down, about 16 m/s at the
  // turn-in), then powering out at 0.3 g from s = 165 m, mid-corner, through a 45° left bend (R 80 m)
  // to 60 km/h (pitched nose-up while it yaws the other way).
  ScenarioDefinition d;
  const double v = kmh(90.0);
  d.initial_speed_m_s = v;
  d.path.straight(130.0).turn(30.0, kPi / 2.0, 20.0).straight(10.0).turn(80.0, -kPi / 4.0, 25.0).straight(400.0);
  d.phases = {speed_at_time(0.0, v), speed_at_distance(75.0, kmh(30.0), 3.5), speed_at_distance(165.0, kmh(60.0), 3.0)};
  return d;
}

struct Entry {
  ScenarioInfo info;
  ScenarioDefinition (*define)();
};

const std::vector<Entry>& entries() {
  static const std::vector<Entry> kEntries = {
      {{"thesis-lane-change-brake",
        "45 km/h, one 3.5 m lane change, then a 0.55 g stop (thesis Figs. 4.1/4.4): lateral and "
        "longitudinal cues in sequence.",
        10.0},
       &thesis_lane_change_brake},
      {{"thesis-accelerate-lane-change-brake",
        "From rest to 100 km/h, a 4.5 s lane change at speed, cruise and a 0.45 g stop: "
        "sustained acceleration and tilt coordination.",
        60.0},
       &thesis_accelerate_lane_change_brake},
      {{"double-lane-change", "ISO 3888-1 double lane change at 80 km/h: near-limit lateral transients and yaw.", 12.0},
       &double_lane_change},
      {{"slalom", "60 km/h slalom through 8 cones 18 m apart: periodic lateral force and roll.", 15.0}, &slalom},
      {{"step-brake", "0.8 g step brake from 100 km/h to standstill: pitch dive, stop jerk and rebound.", 8.0},
       &step_brake},
      {{"steady-corner",
        "0.45 g constant-radius corner held for 15 s: sustained lateral specific force (tilt "
        "coordination).",
        26.0},
       &steady_corner},
      {{"full-throttle", "Full throttle from rest for 15 s: sustained longitudinal force fading with power.", 16.0},
       &full_throttle},
      {{"bumpy-road", "70 km/h over an ISO 8608 class C rough road: heave and pitch vibration at a few Hz.", 20.0},
       &bumpy_road},
      {{"braking-into-turn",
        "From 90 km/h, a 0.36 g brake into a 90° right corner, turning in while still braking, then "
        "powering out at 0.3 g through a left bend: yaw during a sustained pitch tilt, nose-down and "
        "nose-up.",
        20.0},
       &braking_into_turn},
      {{"mixed-drive",
        "Four minutes of driving with corners both ways, lane changes, braking and a stop: "
        "a general endurance test.",
        240.0},
       &mixed_drive},
  };
  return kEntries;
}

std::vector<VehicleSample> simulate(const ScenarioDefinition& definition, double duration_s, double sample_rate_hz,
                                    const CarVariation& car) {
  VehicleParams vehicle;
  vehicle.brake_lag_s = car.brake_lag_s;
  vehicle.engine_lag_s = car.engine_lag_s;
  SingleTrackModel model(vehicle, definition.road);
  VehicleState initial;
  initial.vx_m_s = definition.initial_speed_m_s;
  const PathPoint start = definition.path.at(0.0);
  initial.x_m = start.x_m;
  initial.y_m = start.y_m;
  initial.yaw_rad = start.heading_rad;
  model.set_state(initial);
  Driver driver(definition.path, definition.phases, vehicle, definition.driver);
  if (definition.initial_speed_m_s > 0.0) driver.initialize(observe(initial, 0.0, 0.0));

  const auto count = static_cast<std::size_t>(std::llround(duration_s * sample_rate_hz)) + 1;
  const double dt = 1.0 / sample_rate_hz;
  std::vector<VehicleSample> samples;
  samples.reserve(count);
  double accel_x = 0.0;
  for (std::size_t k = 0; k < count; ++k) {
    const double t = static_cast<double>(k) / sample_rate_hz;
    const VehicleInputs inputs = driver.update(observe(model.state(), t, accel_x), dt);
    if (k == 0) model.settle_actuators(inputs);  // the car was already driving so: no lag transient
    const VehicleOutputs out = model.outputs(t, inputs);
    samples.push_back(out.sample);
    accel_x = out.accel_x_m_s2;
    if (k + 1 < count) model.step(inputs, dt);
  }
  return samples;
}

}  // namespace

const std::vector<ScenarioInfo>& builtin_scenarios() {
  static const std::vector<ScenarioInfo> kInfos = [] {
    std::vector<ScenarioInfo> infos;
    for (const Entry& e : entries()) infos.push_back(e.info);
    return infos;
  }();
  return kInfos;
}

std::vector<VehicleSample> generate_scenario(std::string_view name, double sample_rate_hz) {
  return generate_scenario(name, sample_rate_hz, DriverVariation{});
}

std::vector<VehicleSample> generate_scenario(std::string_view name, double sample_rate_hz,
                                             const DriverVariation& driver) {
  return generate_scenario(name, sample_rate_hz, driver, CarVariation{});
}

std::vector<VehicleSample> generate_scenario(std::string_view name, double sample_rate_hz,
                                             const DriverVariation& driver, const CarVariation& car) {
  if (!(car.brake_lag_s >= 0.0 && car.brake_lag_s <= 2.0) || !(car.engine_lag_s >= 0.0 && car.engine_lag_s <= 2.0))
    throw std::invalid_argument("car variation: brake and engine lags within 0 .. 2 s");
  if (!std::isfinite(sample_rate_hz) || !(sample_rate_hz > 0.0)) {
    throw std::invalid_argument("sample rate must be finite and > 0");
  }
  if (!(driver.speed_scale >= 0.5 && driver.speed_scale <= 1.5) || !(driver.reaction_delay_s >= 0.0) ||
      !(driver.steering_noise_rad >= 0.0))
    throw std::invalid_argument("driver variation: speed scale within 0.5 .. 1.5, delay and noise >= 0");
  for (const Entry& e : entries()) {
    if (e.info.name != name) continue;
    ScenarioDefinition d = e.define();
    if (driver.speed_scale != 1.0 || driver.reaction_delay_s > 0.0 || driver.steering_noise_rad > 0.0) {
      d.initial_speed_m_s *= driver.speed_scale;
      for (LongitudinalPhase& p : d.phases)
        if (p.mode == LongitudinalMode::kSpeed) p.target *= driver.speed_scale;
      d.driver.reaction_delay_s = driver.reaction_delay_s;
      d.driver.steering_noise_rad = driver.steering_noise_rad;
      d.driver.noise_seed = driver.seed;
    }
    return simulate(d, e.info.duration_s, sample_rate_hz, car);
  }
  std::string message = "unknown scenario '" + std::string(name) + "' (known: ";
  for (std::size_t i = 0; i < entries().size(); ++i) {
    if (i > 0) message += ", ";
    message += entries()[i].info.name;
  }
  message += ")";
  throw std::invalid_argument(message);
}

}  // namespace otolith::vehicle

#include "controllers/evaluation/evaluation.hpp"

#include <chrono>
#include <cmath>

namespace otolith::evaluation {
namespace {
// A signal is perceived when its mechanical response exceeds the threshold (the dead zone's output
// is nonzero); the adaptation stage's slowly decaying tail afterwards is not a new perception.
constexpr double kFelt = 1e-12;

double channel(const vestibular::Sensation& s, std::size_t c) {
  return c < 3 ? s.specific_force(static_cast<Eigen::Index>(c))
               : s.angular_velocity(static_cast<Eigen::Index>(c - 3));
}
double excess(const vestibular::Sensation& s, std::size_t c) {
  return c < 3 ? s.specific_force_excess(static_cast<Eigen::Index>(c))
               : s.angular_velocity_excess(static_cast<Eigen::Index>(c - 3));
}
}  // namespace

double felt_score(const std::vector<SampleRecord>& samples, const vestibular::VestibularParameters& p) {
  if (samples.empty()) return 0.0;
  double sum = 0.0;
  for (const SampleRecord& r : samples)
    for (std::size_t c = 0; c < 6; ++c) {
      const double threshold = c < 3 ? p.otolith[c].threshold_m_s2 : p.canal[c - 3].threshold_rad_s;
      const double e = (channel(r.felt_platform, c) - channel(r.felt_vehicle, c)) / threshold;
      sum += e * e;
    }
  return std::sqrt(sum / (6.0 * static_cast<double>(samples.size())));
}

bool is_false_cue(double felt_vehicle, double felt_platform) {
  const bool platform_felt = std::abs(felt_platform) > kFelt;
  const bool vehicle_felt = std::abs(felt_vehicle) > kFelt;
  if (!platform_felt) return false;
  return !vehicle_felt || (felt_vehicle > 0) != (felt_platform > 0);
}

AlgorithmEvaluation evaluate(const std::vector<VehicleSample>& motion,
                             std::unique_ptr<cueing::MotionCueingAlgorithm> configured_algorithm,
                             const EvaluationSettings& settings) {
  AlgorithmEvaluation result;
  result.algorithm = std::string(configured_algorithm->name());
  const double dt = settings.context.sample_time_s;
  {
    auto drive = std::make_shared<std::vector<cueing::CueInput>>();
    drive->reserve(motion.size());
    for (const VehicleSample& s : motion) drive->push_back(cueing::vehicle_at_head(s, settings.engine.vehicle_head_offset_m));
    configured_algorithm->set_known_drive(std::move(drive));
  }
  cueing::CueingEngine engine(settings.context, settings.engine, std::move(configured_algorithm));
  PerceptionMonitor linear(settings.context.vestibular, dt, settings.simulator_head_offset_m, false);
  PerceptionMonitor thresholded(settings.context.vestibular, dt, settings.simulator_head_offset_m, true);

  result.samples.reserve(motion.size());
  std::vector<double> step_us;
  step_us.reserve(motion.size());
  for (const VehicleSample& sample : motion) {
    const auto start = std::chrono::steady_clock::now();
    const cueing::EngineOutput& out = engine.step(&sample, true);
    step_us.push_back(std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start).count());

    SampleRecord r;
    r.t = sample.t;
    const Felt& felt = linear.step(out.vehicle_at_head, out.command);
    r.felt_vehicle = felt.vehicle;
    r.felt_platform = felt.platform;
    r.command = out.command;
    r.mode = out.mode;
    r.limiter_active = out.limiter_active;
    result.samples.push_back(r);

    const Felt& sensed = thresholded.step(out.vehicle_at_head, out.command);
    bool any_false = false;
    for (std::size_t c = 0; c < 6; ++c) {
      if (is_false_cue(excess(sensed.vehicle, c), excess(sensed.platform, c))) {
        ++result.channel_false_cues[c];
        any_false = true;
      }
    }
    result.false_cues += any_false ? 1 : 0;
    // Box violations where the box is enforced (workspace actuators may leave it; legs: leg_metrics).
    result.violations += platform::enforces_box(settings.context.workspace) &&
                                 platform::check(out.command, settings.context.limits).has_value() ? 1 : 0;
    result.limiter_active_samples += out.limiter_active ? 1 : 0;
    const platform::Usage u = platform::usage(out.command, settings.context.limits);
    for (std::size_t i = 0; i < kDofCount; ++i) {
      result.workspace.position[i] = std::max(result.workspace.position[i], u.position[i]);
      result.workspace.velocity[i] = std::max(result.workspace.velocity[i], u.velocity[i]);
      result.workspace.acceleration[i] = std::max(result.workspace.acceleration[i], u.acceleration[i]);
    }
  }

  for (std::size_t c = 0; c < 6; ++c) {
    std::vector<double> v(result.samples.size()), p(result.samples.size());
    for (std::size_t k = 0; k < result.samples.size(); ++k) {
      v[k] = channel(result.samples[k].felt_vehicle, c);
      p[k] = channel(result.samples[k].felt_platform, c);
    }
    result.channels[c] = channel_metrics(v, p, dt);
  }
  result.felt_score = felt_score(result.samples, settings.context.vestibular);
  result.step_time_median_us = percentile(step_us, 0.5);
  result.step_time_p99_us = percentile(step_us, 0.99);
  result.step_time_max_us = step_us.empty() ? 0.0 : percentile(step_us, 1.0);
  return result;
}

}  // namespace otolith::evaluation

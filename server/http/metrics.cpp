#include "server/http/metrics.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <vector>

#include "server/realtime/clock.hpp"

namespace otolith::server::api {

std::string metrics_text(CueingServer& server) {
  std::ostringstream m;
  const auto& c = server.counters();
  const Telemetry& t = server.telemetry();
  auto histogram = [&](const char* name, const char* help, const TimingHistogram<>& h,
                       const std::vector<double>& buckets_us) {
    m << "# HELP " << name << ' ' << help << "\n# TYPE " << name << " histogram\n";
    // Read the total first: a tick recorded meanwhile makes +Inf ≥ every bucket, never less.
    const std::uint64_t total = h.count();
    const double sum_s = h.sum() * 1e-6;
    std::uint64_t previous = 0;
    for (double b : buckets_us) {
      previous = std::min(total, std::max(previous, h.count_below(b)));  // cumulative and monotone
      m << name << "_bucket{le=\"" << b * 1e-6 << "\"} " << previous << '\n';
    }
    m << name << "_bucket{le=\"+Inf\"} " << total << '\n'
      << name << "_sum " << sum_s << '\n'
      << name << "_count " << total << '\n';
  };
  // Bucket bounds at the histogram's bin edges (whole µs up to 20 ms, whole ms up to 1 s).
  const double nominal_us = 1e6 / server.config().loop.rate_hz;
  std::vector<double> period_buckets;
  for (double f : {0.5, 0.9, 0.95, 0.99, 1.01, 1.05, 1.1, 1.2, 1.5, 2.0, 0.0}) {
    const double v = f == 0.0 ? 20000.0 : nominal_us * f;
    const double edge = v < 20000.0 ? std::round(v) : 1000.0 * std::round(v * 1e-3);
    if (period_buckets.empty() || edge > period_buckets.back()) period_buckets.push_back(edge);
  }
  for (double b : {50000.0, 100000.0, 250000.0, 1000000.0})
    if (b > period_buckets.back()) period_buckets.push_back(b);
  histogram("otolith_loop_period_seconds", "Control loop tick period.", server.period_histogram(), period_buckets);
  histogram("otolith_step_time_seconds", "Compute time of one control tick.", server.step_histogram(),
            {5, 10, 20, 50, 100, 200, 500, 1000, 2000, 5000, 10000, 20000, 100000, 1000000});
  m << "# HELP otolith_input_samples_total Vehicle samples by outcome.\n# TYPE otolith_input_samples_total counter\n"
    << "otolith_input_samples_total{outcome=\"accepted\"} " << c.accepted_samples.load() << '\n'
    << "otolith_input_samples_total{outcome=\"rejected\"} " << c.rejected_samples.load() << '\n'
    << "otolith_input_samples_total{outcome=\"stale_sequence\"} " << c.stale_sequence.load() << '\n'
    << "otolith_input_samples_total{outcome=\"stale_stamp\"} " << c.stale_stamp.load() << '\n'
    << "otolith_input_samples_total{outcome=\"sequence_jump\"} " << c.sequence_jumps.load() << '\n'
    << "otolith_input_samples_total{outcome=\"foreign_publisher\"} " << c.foreign_samples.load() << '\n';
  m << "# HELP otolith_input_foreign_publishers Other publishers than the followed one heard within the input "
       "timeout.\n"
       "# TYPE otolith_input_foreign_publishers gauge\notolith_input_foreign_publishers "
    << (c.foreign_heard_ns.load() != 0 && static_cast<double>(monotonic_ns() - c.foreign_heard_ns.load()) * 1e-9 <=
                                              server.config().loop.input_timeout_s
            ? c.foreign_publishers.load()
            : 0)
    << '\n';
  // Before the first sample there is no age: the series is absent (Prometheus: absent() / no data),
  // not -1, which would read as a fresh sample in any comparison.
  m << "# HELP otolith_input_age_seconds Age of the newest vehicle sample (absent before the first).\n"
       "# TYPE otolith_input_age_seconds gauge\n";
  if (t.input_age_s >= 0.0) m << "otolith_input_age_seconds " << t.input_age_s << '\n';
  m << "# HELP otolith_prediction_inputs_total Prediction inputs (VehiclePreview, DriverInput) received, by outcome at "
       "the edge.\n"
       "# TYPE otolith_prediction_inputs_total counter\n"
    << "otolith_prediction_inputs_total{topic=\"vehicle_preview\",outcome=\"accepted\"} " << c.previews_accepted.load()
    << '\n'
    << "otolith_prediction_inputs_total{topic=\"vehicle_preview\",outcome=\"refused\"} " << c.previews_refused.load()
    << '\n'
    << "otolith_prediction_inputs_total{topic=\"driver_input\",outcome=\"accepted\"} "
    << c.driver_inputs_accepted.load() << '\n'
    << "otolith_prediction_inputs_total{topic=\"driver_input\",outcome=\"refused\"} " << c.driver_inputs_refused.load()
    << '\n';
  if (t.predicts) {
    m << "# HELP otolith_predictor The source the reference follows (1 for the current one).\n# TYPE otolith_predictor "
         "gauge\n";
    for (std::size_t i = 0; i < prediction::kPredictorCount; ++i) {
      const auto p = static_cast<prediction::Predictor>(i);
      m << "otolith_predictor{source=\"" << prediction::predictor_name(p) << "\"} " << (p == t.predictor ? 1 : 0)
        << '\n';
    }
    m << "# HELP otolith_predictor_weight Each source's share of the reference (0..1).\n# TYPE "
         "otolith_predictor_weight gauge\n"
      << "otolith_predictor_weight{source=\"preview\"} " << t.preview_weight << '\n'
      << "otolith_predictor_weight{source=\"route\"} " << t.route_weight << '\n'
      << "otolith_predictor_weight{source=\"pedals\"} " << t.pedal_weight << '\n'
      << "# HELP otolith_route_confidence Route memory's confidence in its best lap (0..1).\n"
         "# TYPE otolith_route_confidence gauge\notolith_route_confidence "
      << t.route_confidence << '\n';
  }
  m << "# HELP otolith_ticks_total Control loop ticks.\n# TYPE otolith_ticks_total counter\notolith_ticks_total "
    << c.ticks.load()
    << "\n# HELP otolith_overruns_total Ticks started a full period late.\n# TYPE otolith_overruns_total counter\n"
    << "otolith_overruns_total " << c.overruns.load() << '\n';
  m << "# HELP otolith_limiter_active_ticks_total Ticks in which the safety limiter changed the command.\n"
       "# TYPE otolith_limiter_active_ticks_total counter\notolith_limiter_active_ticks_total "
    << c.limiter_active_ticks.load() << '\n';
  m << "# HELP otolith_mode Cueing mode (1 for the current one).\n# TYPE otolith_mode gauge\n";
  for (auto mode : {cueing::CueingMode::kParked, cueing::CueingMode::kEngaging, cueing::CueingMode::kActive,
                    cueing::CueingMode::kParking, cueing::CueingMode::kFault})
    m << "otolith_mode{mode=\"" << cueing::mode_name(mode) << "\"} " << (mode == t.mode ? 1 : 0) << '\n';
  m << "# HELP otolith_active_algorithm The active algorithm (1).\n# TYPE otolith_active_algorithm gauge\n"
    << "otolith_active_algorithm{name=\"" << t.algorithm.data() << "\"} 1\n";
  m << "# HELP otolith_workspace_usage Current |q| / limit.\n# TYPE otolith_workspace_usage gauge\n";
  for (std::size_t i = 0; i < kDofCount; ++i) {
    m << "otolith_workspace_usage{dof=\"" << kDofNames[i] << "\",quantity=\"position\"} " << t.usage.position[i] << '\n'
      << "otolith_workspace_usage{dof=\"" << kDofNames[i] << "\",quantity=\"velocity\"} " << t.usage.velocity[i] << '\n'
      << "otolith_workspace_usage{dof=\"" << kDofNames[i] << "\",quantity=\"acceleration\"} " << t.usage.acceleration[i]
      << '\n';
  }
  m << "# HELP otolith_leg_usage Current leg usage: |l - l_mid| / half stroke, |v| / v_max, |a| / a_max.\n"
       "# TYPE otolith_leg_usage gauge\n";
  for (std::size_t i = 0; i < kinematics::kLegCount; ++i) {
    m << "otolith_leg_usage{leg=\"" << i + 1 << "\",quantity=\"length\"} " << t.leg_usage.length[i] << '\n'
      << "otolith_leg_usage{leg=\"" << i + 1 << "\",quantity=\"velocity\"} " << t.leg_usage.velocity[i] << '\n'
      << "otolith_leg_usage{leg=\"" << i + 1 << "\",quantity=\"acceleration\"} " << t.leg_usage.acceleration[i] << '\n';
  }
  return m.str();
}

}  // namespace otolith::server::api

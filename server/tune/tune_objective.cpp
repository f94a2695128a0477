#include "server/tune/tune_objective.hpp"
#include "controllers/registry/algorithm_registry.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <stdexcept>
#include <thread>

namespace otolith::server::tune {

double geometric_mean_felt(const std::vector<DriveScore>& drives) {
  if (drives.empty()) return std::numeric_limits<double>::infinity();
  double log_sum = 0.0;
  for (const auto& d : drives) {
    if (!(d.felt_score > 0.0) || !std::isfinite(d.felt_score)) return std::numeric_limits<double>::infinity();
    log_sum += std::log(d.felt_score);
  }
  return std::exp(log_sum / static_cast<double>(drives.size()));
}

TuningObjective::TuningObjective(cueing::CueingContext context, evaluation::EvaluationSettings settings,
                                 std::string algorithm, std::map<std::string, ParameterValue> base,
                                 std::vector<FreeParameter> free, std::vector<Drive> drives, int threads,
                                 FeasibilityRules rules)
    : context_(std::move(context)),
      settings_(std::move(settings)),
      algorithm_(std::move(algorithm)),
      base_(std::move(base)),
      free_(std::move(free)),
      drives_(std::move(drives)),
      threads_(threads < 1 ? 1 : threads),
      rules_(std::move(rules)) {
  if (!rules_.force_false_cue_caps.empty() && rules_.force_false_cue_caps.size() != drives_.size())
    throw std::invalid_argument("tune: one false specific-force cue cap per drive");
}

std::vector<double> TuningObjective::start_unit() const {
  std::vector<double> u;
  for (const auto& p : free_) u.push_back(to_unit(p, p.start));
  return u;
}

Evaluation TuningObjective::evaluate_values(const std::map<std::string, ParameterValue>& values) const {
  Evaluation e;
  e.drives.resize(drives_.size());
  std::vector<std::string> errors(drives_.size());
  std::atomic<std::size_t> next{0};
  // Each worker takes the next drive and runs it with its own, freshly configured instance.
  auto work = [&] {
    for (std::size_t i = next++; i < drives_.size(); i = next++) {
      DriveScore& score = e.drives[i];
      score.drive = drives_[i].name;
      try {
        auto algorithm = cueing::make_algorithm(algorithm_);
        if (!algorithm) throw std::invalid_argument("unknown algorithm '" + algorithm_ + "'");
        algorithm->configure(context_, ParameterValues::resolve(algorithm->parameter_specs(), values));
        const evaluation::AlgorithmEvaluation r =
            evaluation::evaluate(drives_[i].motion, std::move(algorithm), settings_);
        score.felt_score = r.felt_score;
        score.violations = r.violations;
        score.limiter_active_samples = r.limiter_active_samples;
        score.rotation_false_cues = r.channel_false_cues[3] + r.channel_false_cues[4] + r.channel_false_cues[5];
        score.force_false_cues = r.channel_false_cues[0] + r.channel_false_cues[1] + r.channel_false_cues[2];
        score.samples = static_cast<int>(r.samples.size());
      } catch (const std::exception& ex) {
        errors[i] = ex.what();
      }
    }
  };
  const int n = std::min<int>(threads_, static_cast<int>(drives_.size()));
  std::vector<std::thread> workers;
  for (int t = 1; t < n; ++t) workers.emplace_back(work);
  work();
  for (auto& w : workers) w.join();

  for (std::size_t i = 0; i < errors.size(); ++i)
    if (!errors[i].empty()) {
      e.error = drives_[i].name + ": " + errors[i];
      return e;  // not configured
    }
  e.configured = true;
  e.felt = geometric_mean_felt(e.drives);
  double sum = 0.0;
  const bool capped = !rules_.force_false_cue_caps.empty();
  for (std::size_t i = 0; i < e.drives.size(); ++i) {
    const DriveScore& d = e.drives[i];
    if (d.samples <= 0) {
      sum += 1.0;
      continue;
    }
    double count = d.violations + d.limiter_active_samples, terms = 2.0;
    if (rules_.forbid_rotation_false_cues) {
      count += d.rotation_false_cues / 3.0;
      terms += 1.0;
    }
    if (capped) {
      count += std::max(0, d.force_false_cues - rules_.force_false_cue_caps[i]) / 3.0;
      terms += 1.0;
    }
    sum += count / (terms * d.samples);
  }
  e.infeasibility = drives_.empty() ? 1.0 : sum / static_cast<double>(drives_.size());
  return e;
}

double TuningObjective::penalised(const Evaluation& e, double penalty) {
  if (!e.configured || !std::isfinite(e.felt)) return 3.0 * penalty;
  if (e.feasible()) return e.felt;
  // √: a share of a few samples in ten thousand (7 limiter samples over eight drives: 2e-4) must
  // outweigh the felt score's differences, or the search walks along the felt score and never out
  // of the infeasible region. Measured (the MPC with a 4 s horizon from an infeasible start, 500
  // evaluations): linear, no feasible set, the same 7 false rotation cues from evaluation 61 on;
  // with the root, the first feasible set at evaluation 496.
  return e.felt + penalty * (1.0 + std::sqrt(e.infeasibility));
}

}  // namespace otolith::server::tune

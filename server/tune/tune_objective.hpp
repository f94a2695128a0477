// The objective of `otolith tune`: one parameter set, run by the real offline evaluator
// (evaluation::evaluate) on every drive, scored by the geometric mean of felt_score, feasible only
// with zero violations and zero safety-limiter samples on every drive — and, when asked (the CLI's
// default), zero false rotation cues (issue 10's target: the felt score weighs a false rotation no
// more than any other error, but a driver notices a rotation the car did not make) and, when asked,
// no more false specific-force cue samples on each drive than a cap (the CLI's: the start's own; issue
// 24: the felt score rewards tracking, and a search left free buys it with false cues the driver notices).
//
// Why the geometric mean: the drives' felt scores differ several-fold (a hill vs a slalom), and an
// arithmetic mean would let the hardest drive decide alone; the geometric mean counts the same
// relative improvement the same on every drive (and is what issue 10's yardsticks average with).
#pragma once

#include <limits>
#include <map>
#include <string>
#include <vector>

#include "controllers/evaluation/evaluation.hpp"
#include "server/config/server_config.hpp"
#include "server/tune/tune_parameters.hpp"

namespace otolith::server::tune {

struct Drive {
  std::string name;                   ///< scenario name or CSV path
  std::vector<VehicleSample> motion;  ///< at the loop rate, from t = 0
};

struct DriveScore {
  std::string drive;
  double felt_score = std::numeric_limits<double>::quiet_NaN();
  int violations = 0;
  int limiter_active_samples = 0;
  int rotation_false_cues =
      0;  ///< channel-samples of false cues on ω_x, ω_y, ω_z (docs/design/evaluation.md#false-cues)
  int force_false_cues = 0;  ///< channel-samples of false cues on f_x, f_y, f_z
  int samples = 0;
};

/// What makes a parameter set infeasible besides violations and limiter action.
struct FeasibilityRules {
  bool forbid_rotation_false_cues = false;
  /// Per drive, in the drives' order: at most this many false specific-force cue samples (empty: no
  /// cap; else one per drive).
  std::vector<int> force_false_cue_caps;
};

/// One parameter set on every drive.
struct Evaluation {
  bool configured = false;  ///< false: configure() (or the run) refused the set; `error` says why
  std::string error;
  std::vector<DriveScore> drives;
  double felt = std::numeric_limits<double>::infinity();  ///< geometric mean of felt_score
  /// Mean over the drives of (violations + limiter samples) / (2 · samples) — with false rotation
  /// cues forbidden (violations + limiter samples + rotation false cues / 3) / (3 · samples); with
  /// force caps the samples over the cap / 3 join the sum and one more term the divisor — in [0, 1];
  /// 0: feasible.
  double infeasibility = 1.0;
  bool feasible() const { return configured && infeasibility == 0.0 && std::isfinite(felt); }
};

/// Geometric mean of the drives' felt scores (+∞ for none or a non-positive / non-finite one).
double geometric_mean_felt(const std::vector<DriveScore>& drives);

class TuningObjective {
 public:
  /// `algorithm` is a name of cueing::algorithm_names(); `base` its complete starting values;
  /// `threads` ≥ 1 drives are evaluated at once (results are gathered in drive order: the same
  /// parameters give the same Evaluation whatever the thread count).
  TuningObjective(cueing::CueingContext context, evaluation::EvaluationSettings settings, std::string algorithm,
                  std::map<std::string, ParameterValue> base, std::vector<FreeParameter> free,
                  std::vector<Drive> drives, int threads, FeasibilityRules rules = {});

  Evaluation evaluate_values(const std::map<std::string, ParameterValue>& values) const;
  Evaluation evaluate_unit(const std::vector<double>& unit) const { return evaluate_values(values_at(unit)); }
  std::map<std::string, ParameterValue> values_at(const std::vector<double>& unit) const {
    return apply_unit(free_, unit, base_);
  }

  /// What the penalty methods minimise: the felt score when feasible; when not, the felt score plus
  /// `penalty` · (1 + √infeasibility), so that any feasible set within `penalty` of the start's felt
  /// score beats every infeasible one and the infeasible ones lead towards feasibility (the square
  /// root makes a few samples' difference outweigh the felt score's); a set that does not configure
  /// costs 3 · penalty.
  static double penalised(const Evaluation& e, double penalty);

  const std::vector<FreeParameter>& free() const { return free_; }
  const std::vector<Drive>& drives() const { return drives_; }
  const std::string& algorithm() const { return algorithm_; }
  const FeasibilityRules& rules() const { return rules_; }
  std::vector<double> start_unit() const;

 private:
  cueing::CueingContext context_;
  evaluation::EvaluationSettings settings_;
  std::string algorithm_;
  std::map<std::string, ParameterValue> base_;
  std::vector<FreeParameter> free_;
  std::vector<Drive> drives_;
  int threads_;
  FeasibilityRules rules_;
};

}  // namespace otolith::server::tune

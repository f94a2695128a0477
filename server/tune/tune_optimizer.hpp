// The search of `otolith tune`: NLopt's derivative-free local methods over the unit cube of the
// free parameters (tune_parameters.hpp), on a TuningObjective.
//
//   sbplx       LN_SBPLX (Subplex, the default): the penalised objective (TuningObjective::penalised);
//               robust to the jumps the penalty and a refused configuration put in it.
//   cobyla      LN_COBYLA: the felt score with the constraint infeasibility ≤ 0 given to NLopt.
//   bobyqa      LN_BOBYQA: the penalised objective through quadratic models (best when the start
//               and the optimum are feasible and the score is smooth).
//   neldermead  LN_NELDERMEAD: the penalised objective.
// All four are deterministic. Whatever the method, the best *feasible* set seen is the result.
//
// Feasibility first (the penalty methods, from an infeasible start): the search first minimises
// the infeasibility alone (its square root; the felt score only breaks ties, 1e-6 of it), and
// stops at the first feasible set; the penalised search then starts from that set with what is
// left of the budget. With one penalised search from the start, the felt score it can still gain
// while infeasible competes with the few samples that keep it infeasible, and the search followed
// it (measured: 496 evaluations to the first feasible set, docs/results/tuning.md).
#pragma once

#include <atomic>
#include <functional>
#include <string>
#include <vector>

#include "server/tune/tune_objective.hpp"

namespace otolith::server::tune {

const std::vector<std::string>& method_names();
/// "LN_SBPLX" for "sbplx"; "" for an unknown name.
std::string nlopt_algorithm_name(const std::string& method);

struct TuningSettings {
  std::string method = "sbplx";
  int max_evaluations = 100;      ///< objective evaluations, the start included
  double initial_step = 0.1;      ///< in unit coordinates (a tenth of each range)
  double x_tolerance = 1e-3;      ///< stop when a step changes every unit coordinate by less
  bool feasibility_first = true;  ///< from an infeasible start, search for feasibility alone first (not COBYLA)
};

struct Progress {
  int evaluation = 0;  ///< from 1 (the start)
  Evaluation result;
  double objective = 0.0;  ///< what the method minimised (the felt score for COBYLA)
  double best_feasible_felt = std::numeric_limits<double>::infinity();
  bool improved = false;           ///< a new best feasible set
  bool feasibility_phase = false;  ///< scored by the infeasibility alone (feasibility first)
  double elapsed_s = 0.0;
};

struct TuningResult {
  std::vector<double> start_unit, best_unit;  ///< best_unit: the best feasible set (the start if none)
  Evaluation start, best;
  bool found_feasible = false;
  int first_feasible_evaluation = 0;  ///< the evaluation that found the first feasible set (0: none)
  int evaluations = 0;
  std::string stop_reason;  ///< "max evaluations", "converged", "interrupted", ...
  double elapsed_s = 0.0;
};

/// Runs the search from the objective's start. `progress` is called after every evaluation;
/// `stop` (e.g. set by SIGINT) ends the search before the next evaluation. Throws
/// std::invalid_argument for an unknown method.
TuningResult run_tuning(const TuningObjective& objective, const TuningSettings& settings,
                        const std::function<void(const Progress&)>& progress, const std::atomic<bool>& stop);

}  // namespace otolith::server::tune

#include "server/tune/tune_optimizer.hpp"

#include <chrono>
#include <cmath>
#include <map>
#include <stdexcept>

#include <nlopt.hpp>

namespace otolith::server::tune {
namespace {
struct Method {
  std::string name;
  nlopt::algorithm algorithm;
  std::string nlopt_name;
};
const std::vector<Method>& methods() {
  static const std::vector<Method> m = {{"sbplx", nlopt::LN_SBPLX, "LN_SBPLX"},
                                        {"cobyla", nlopt::LN_COBYLA, "LN_COBYLA"},
                                        {"bobyqa", nlopt::LN_BOBYQA, "LN_BOBYQA"},
                                        {"neldermead", nlopt::LN_NELDERMEAD, "LN_NELDERMEAD"}};
  return m;
}

// What the NLopt callbacks share: every evaluation is made once (COBYLA asks for the objective
// and the constraint at the same point) and counted, and the best feasible one is kept.
struct Search {
  Search(const TuningObjective& o, const TuningSettings& s, const std::function<void(const Progress&)>& p,
         const std::atomic<bool>& st)
      : objective(o), settings(s), progress(p), stop(st) {}
  const TuningObjective& objective;
  const TuningSettings& settings;
  const std::function<void(const Progress&)>& progress;
  const std::atomic<bool>& stop;
  std::chrono::steady_clock::time_point started = std::chrono::steady_clock::now();
  std::map<std::vector<double>, Evaluation> cache;
  double penalty = 1.0;     // of an infeasible set: 10x start_felt, set by the first evaluation
  double start_felt = 1.0;  // the start's felt score (1 when it has none): phase 1's tie-break scale
  bool cobyla = false;
  bool feasibility_phase = false;  // minimising the infeasibility until a feasible set is found
  bool out_of_budget = false, interrupted = false, reached_feasible = false;
  TuningResult result;

  double objective_of(const Evaluation& e) const {
    if (feasibility_phase) {
      // √infeasibility ∈ [0, 1]; a refused set 3; the felt score (relative to the start's) only
      // breaks ties between sets with the same bad samples.
      if (!e.configured) return 3.0;
      return std::sqrt(e.infeasibility) + 1e-3 * (std::isfinite(e.felt) ? e.felt / start_felt : 10.0);
    }
    if (!cobyla) return TuningObjective::penalised(e, penalty);
    return e.configured && std::isfinite(e.felt) ? e.felt : 3.0 * penalty;
  }

  const Evaluation& at(const std::vector<double>& u) {
    if (const auto it = cache.find(u); it != cache.end()) return it->second;
    if (stop.load()) {
      interrupted = true;
      throw nlopt::forced_stop();
    }
    if (result.evaluations >= settings.max_evaluations) {
      out_of_budget = true;
      throw nlopt::forced_stop();
    }
    Evaluation e = objective.evaluate_unit(u);
    ++result.evaluations;
    if (result.evaluations == 1) {
      // The start: it sets the scales, so that its own objective is the one the search then uses.
      // Any feasible set within 10x the start's felt score beats every infeasible one.
      start_felt = std::isfinite(e.felt) && e.felt > 0.0 ? e.felt : 1.0;
      penalty = 10.0 * start_felt;
    }
    Progress p;
    p.evaluation = result.evaluations;
    p.objective = objective_of(e);
    p.feasibility_phase = feasibility_phase;
    if (e.feasible() && (!result.found_feasible || e.felt < result.best.felt)) {
      if (!result.found_feasible) result.first_feasible_evaluation = result.evaluations;
      result.found_feasible = true;
      result.best = e;
      result.best_unit = u;
      p.improved = true;
    }
    p.best_feasible_felt = result.found_feasible ? result.best.felt : std::numeric_limits<double>::infinity();
    p.elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    p.result = e;
    if (progress) progress(p);
    const Evaluation& kept = cache.emplace(u, std::move(e)).first->second;
    if (feasibility_phase && kept.feasible()) {
      reached_feasible = true;  // phase 1 is over: the penalised search takes it from here
      throw nlopt::forced_stop();
    }
    return kept;
  }

  static double objective_callback(const std::vector<double>& u, std::vector<double>& grad, void* data) {
    (void)grad;  // derivative-free methods only
    auto* s = static_cast<Search*>(data);
    return s->objective_of(s->at(u));
  }
  static double constraint_callback(const std::vector<double>& u, std::vector<double>& grad, void* data) {
    (void)grad;
    auto* s = static_cast<Search*>(data);
    const Evaluation& e = s->at(u);
    return e.configured ? e.infeasibility : 1.0;
  }
};

std::string describe(nlopt::result r) {
  switch (r) {
    case nlopt::MAXEVAL_REACHED:
      return "max evaluations";
    case nlopt::XTOL_REACHED:
      return "converged (parameter tolerance)";
    case nlopt::FTOL_REACHED:
      return "converged (objective tolerance)";
    case nlopt::STOPVAL_REACHED:
      return "stop value reached";
    case nlopt::MAXTIME_REACHED:
      return "time limit";
    default:
      return "converged";
  }
}
}  // namespace

const std::vector<std::string>& method_names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n;
    for (const auto& m : methods()) n.push_back(m.name);
    return n;
  }();
  return names;
}

std::string nlopt_algorithm_name(const std::string& method) {
  for (const auto& m : methods())
    if (m.name == method) return m.nlopt_name;
  return "";
}

TuningResult run_tuning(const TuningObjective& objective, const TuningSettings& settings,
                        const std::function<void(const Progress&)>& progress, const std::atomic<bool>& stop) {
  const Method* method = nullptr;
  for (const auto& m : methods())
    if (m.name == settings.method) method = &m;
  if (method == nullptr) throw std::invalid_argument("unknown method '" + settings.method + "'");
  const std::size_t n = objective.free().size();
  if (n == 0) throw std::invalid_argument("no free parameter");

  Search s(objective, settings, progress, stop);
  s.cobyla = method->algorithm == nlopt::LN_COBYLA;
  s.result.start_unit = objective.start_unit();
  s.result.best_unit = s.result.start_unit;
  s.result.stop_reason = "max evaluations";
  if (settings.max_evaluations < 1) return s.result;
  try {
    s.result.start = s.at(s.result.start_unit);
  } catch (const nlopt::forced_stop&) {
    s.result.stop_reason = "interrupted";
    return s.result;
  }
  if (!s.result.found_feasible) s.result.best = s.result.start;

  // One NLopt search from `x` on the present objective; false when it ended the whole search (the
  // budget, an interruption), true when it converged or phase 1 found a feasible set.
  const auto search = [&](std::vector<double> x) {
    nlopt::opt opt(method->algorithm, static_cast<unsigned>(n));
    opt.set_lower_bounds(0.0);
    opt.set_upper_bounds(1.0);
    opt.set_xtol_abs(settings.x_tolerance);
    opt.set_initial_step(settings.initial_step);
    opt.set_maxeval(0);  // the budget is counted in Search::at (cache hits are free)
    opt.set_min_objective(&Search::objective_callback, &s);
    if (s.cobyla) opt.add_inequality_constraint(&Search::constraint_callback, &s, 0.0);
    double value = 0.0;
    try {
      s.result.stop_reason = describe(opt.optimize(x, value));
    } catch (const nlopt::forced_stop&) {
      if (s.reached_feasible) return true;
      s.result.stop_reason = s.interrupted ? "interrupted" : "max evaluations";
      return false;
    } catch (const nlopt::roundoff_limited&) {
      s.result.stop_reason = "converged (roundoff limited)";
    }
    return true;
  };
  if (settings.feasibility_first && !s.cobyla && s.result.start.configured && !s.result.found_feasible) {
    s.feasibility_phase = true;
    const bool go_on = search(s.result.start_unit);
    s.feasibility_phase = false;
    // The budget ran out or the search was interrupted: done. Else phase 1 found a feasible set or
    // converged on an infeasible one (then the penalised search goes on from the start).
    if (!go_on) {
      s.result.elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - s.started).count();
      return s.result;
    }
  }
  search(s.result.found_feasible ? s.result.best_unit : s.result.start_unit);
  s.result.elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - s.started).count();
  return s.result;
}

}  // namespace otolith::server::tune

#include "server/tune/tune_command.hpp"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <csignal>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <iostream>
#include <sstream>

#include "controllers/registry/algorithm_registry.hpp"
#include "controllers/vehicle/scenarios.hpp"
#include "server/cli/command_line.hpp"
#include "server/eval/eval_inputs.hpp"
#include "server/inputs/route_laps.hpp"
#include "server/tune/tune_report.hpp"

namespace otolith::server {
namespace {
using namespace tune;

constexpr int kReportedDigits = 5;  // significant digits of the tuned values written to the YAML

std::atomic<bool> g_interrupted{false};
static_assert(std::atomic<bool>::is_always_lock_free, "set from a signal handler");

extern "C" void on_sigint(int) {
  g_interrupted = true;
  const char m[] = "\notolith tune: SIGINT: stopping after this evaluation (again to abort)\n";
  (void)!write(STDERR_FILENO, m, sizeof m - 1);
}

// SIGINT sets the flag for the duration of the run; a second one kills (SA_RESETHAND).
struct InterruptScope {
  struct sigaction previous {};
  InterruptScope() {
    g_interrupted = false;
    struct sigaction a {};
    a.sa_handler = on_sigint;
    a.sa_flags = SA_RESETHAND;
    sigemptyset(&a.sa_mask);
    sigaction(SIGINT, &a, &previous);
  }
  ~InterruptScope() { sigaction(SIGINT, &previous, nullptr); }
  InterruptScope(const InterruptScope&) = delete;
  InterruptScope& operator=(const InterruptScope&) = delete;
};

std::string today() {
  const std::time_t now = std::time(nullptr);
  std::tm local{};
  localtime_r(&now, &local);
  char b[16];
  std::strftime(b, sizeof b, "%Y-%m-%d", &local);
  return b;
}

// The MPC reads q/s/r_weights only with weights_preset: custom; tuning them otherwise would move
// numbers that change nothing.
void check_effective(const AlgorithmChoice& choice, const std::map<std::string, ParameterValue>& values,
                     const std::vector<FreeParameter>& free) {
  if (choice.name != "mpc") return;
  const auto preset = values.find("weights_preset");
  if (preset == values.end() || preset->second.choice == "custom") return;
  for (const auto& p : free)
    if (p.name == "q_weights" || p.name == "s_weights" || p.name == "r_weights")
      throw UsageError("otolith tune: --parameters: " + p.label() +
                       ": the MPC uses it only with weights_preset: custom (the configuration says " +
                       preset->second.choice + "): use --algorithm mpc:weights_preset=custom");
}
}  // namespace

int run_tune(const std::vector<std::string>& args, const std::string& default_config) {
  const std::vector<OptionSpec> specs = {
      {"--algorithm", true, "the algorithm to tune; NAME:param=value[:...] fixes parameters first (as in eval)"},
      {"--parameters", true, "the free parameters, comma-separated: NAME, NAME[I] (a vector element), ITEM=LO:HI"},
      {"--scenario", true, "built-in scenario(s), comma-separated (default: all but mixed-drive)"},
      {"--csv", true, "recorded drive(s), comma-separated (docs/reference/motion-csv.md)"},
      {"--config", true, "configuration file, the starting point (default: " + default_config + ")"},
      {"--max-evaluations", true, "evaluations of the whole set of drives, the start included (default 100)"},
      {"--method", true, "sbplx (default), cobyla, bobyqa or neldermead (NLopt's LN_ methods)"},
      {"--threads", true, "drives evaluated at once (default 2; the result does not depend on it)"},
      {"--false-cues", true,
       "rotation (default): a set with any false rotation cue on any drive is infeasible; force: one with "
       "more false specific-force cue samples on any drive than the start has there is infeasible; "
       "rotation,force: both; none: false cues count only through felt_score"},
      {"--out", true, "write the result, a YAML fragment for the config's algorithms: section, here"},
      {"--preview", true,
       "evaluate with the drives' own future S seconds ahead as the simulator's preview (as eval --preview)"},
      {"--route", true, "earlier laps for route memory, comma-separated (as eval --route; every drive sees them)"},
      {"--help", false, "this text"}};
  const ParsedOptions o = parse_options("tune", args, specs);
  if (o.has("--help")) {
    std::cout << usage_text(
                     "otolith tune --algorithm NAME --parameters P[,P...] [--scenario S[,S...]] "
                     "[--csv F[,F...]] [--config FILE] [--max-evaluations N] [--method M] [--out FILE.yaml] "
                     "[--preview S] [--route FILE[,FILE...]]",
                     specs)
              << "\nSearches the free parameters (positive ones in log space) for the lowest geometric mean of\n"
                 "felt_score over the drives, with zero violations, zero safety-limiter samples, (unless\n"
                 "--false-cues none or force) zero false rotation cues and (with --false-cues force) no more\n"
                 "false specific-force cue samples than the start's on every drive, each evaluation a full\n"
                 "`otolith eval` of every drive. Progress on stderr; the\n"
                 "before/after table on stdout, the YAML fragment in --out (or on stdout). Ctrl-C stops\n"
                 "and reports the best so far. Deterministic: the same command gives the same result.\n";
    return 0;
  }
  if (!o.has("--algorithm")) throw UsageError("otolith tune: --algorithm NAME is required");
  if (!o.has("--parameters"))
    throw UsageError("otolith tune: --parameters P[,P...] is required (see otolith tune --help)");
  const std::vector<std::string> algorithm_items = split_names("tune", "--algorithm", o.get("--algorithm"));
  if (algorithm_items.size() != 1) throw UsageError("otolith tune: --algorithm takes one algorithm");
  const AlgorithmChoice choice = parse_choice("tune", algorithm_items.front());

  TuningSettings settings;
  settings.max_evaluations = static_cast<int>(number_option("tune", o, "--max-evaluations", 100, 1, 1e6));
  if (number_option("tune", o, "--max-evaluations", 100, 1, 1e6) != settings.max_evaluations)
    throw UsageError("otolith tune: --max-evaluations must be a whole number (got '" + o.get("--max-evaluations") +
                     "')");
  const double threads = number_option("tune", o, "--threads", 2, 1, 64);
  if (threads != static_cast<int>(threads))
    throw UsageError("otolith tune: --threads must be a whole number (got '" + o.get("--threads") + "')");
  FeasibilityRules rules;
  const std::string false_cues = o.get("--false-cues", "rotation");
  bool cap_force_false_cues = false;
  if (false_cues != "none") {
    for (const auto& item : split_names("tune", "--false-cues", false_cues)) {
      if (item == "rotation")
        rules.forbid_rotation_false_cues = true;
      else if (item == "force")
        cap_force_false_cues = true;
      else
        throw UsageError("otolith tune: --false-cues must be rotation, force, rotation,force or none (got '" +
                         false_cues + "')");
    }
  }
  settings.method = o.get("--method", "sbplx");
  if (nlopt_algorithm_name(settings.method).empty()) {
    std::string list;
    for (const auto& m : method_names()) list += (list.empty() ? "" : ", ") + m;
    throw UsageError("otolith tune: unknown --method '" + settings.method + "' (known: " + list + ")");
  }

  std::vector<std::string> scenarios, csvs;
  if (o.has("--scenario")) scenarios = split_names("tune", "--scenario", o.get("--scenario"));
  if (o.has("--csv")) csvs = split_names("tune", "--csv", o.get("--csv"));
  if (scenarios.empty() && csvs.empty())
    for (const auto& s : vehicle::builtin_scenarios())
      if (s.name != "mixed-drive") scenarios.push_back(s.name);
  for (const auto& s : scenarios) check_scenario("tune", s);
  if (o.has("--out"))
    if (const std::string why = unwritable_reason(o.get("--out")); !why.empty())
      throw UsageError("otolith tune: --out " + o.get("--out") + ": " + why);

  const std::string config_file = o.get("--config", default_config);
  ServerConfig config = load_config(config_file);
  if (o.has("--route"))
    config.context.route = load_route_laps("tune", split_names("tune", "--route", o.get("--route")), config);
  (void)configured_choice("tune", config, choice);  // the start must configure: a usage error otherwise
  const std::map<std::string, ParameterValue> base = choice_parameters(config, choice);
  const auto algorithm_specs = cueing::make_algorithm(choice.name)->parameter_specs();
  const std::vector<FreeParameter> free = parse_free_parameters(o.get("--parameters"), algorithm_specs, base);
  check_effective(choice, base, free);

  std::vector<Drive> drives;
  for (const auto& s : scenarios) drives.push_back({s, load_drive(s, "", config.loop.rate_hz)});
  for (const auto& c : csvs) drives.push_back({c, load_drive("", c, config.loop.rate_hz)});

  evaluation::EvaluationSettings evaluation = evaluation_settings(config);
  if (o.has("--preview")) {
    evaluation.preview_s = number_option("tune", o, "--preview", 0.0, 0.0, 60.0);
    evaluation.preview_spacing_s = preview_spacing_s(evaluation.preview_s);
  }
  if (cap_force_false_cues) {
    // The caps are the start's own counts: one evaluation of the start before the search.
    const TuningObjective start(config.context, evaluation, choice.name, base, free, drives, static_cast<int>(threads),
                                rules);
    const Evaluation e = start.evaluate_values(base);
    if (!e.configured) throw UsageError("otolith tune: the start does not run: " + e.error);
    for (const auto& d : e.drives) rules.force_false_cue_caps.push_back(d.force_false_cues);
  }
  const TuningObjective objective(config.context, evaluation, choice.name, base, free, std::move(drives),
                                  static_cast<int>(threads), rules);
  std::fprintf(stderr, "otolith tune: %s, %zu free parameter(s), %zu drive(s), %s, at most %d evaluations\n",
               choice.label.c_str(), free.size(), objective.drives().size(),
               nlopt_algorithm_name(settings.method).c_str(), settings.max_evaluations);
  TuningResult run;
  {
    InterruptScope interrupt;
    run = run_tuning(
        objective, settings, [](const Progress& p) { std::fprintf(stderr, "%s\n", progress_line(p).c_str()); },
        g_interrupted);
  }

  Report report;
  report.algorithm = choice.name;
  report.method = nlopt_algorithm_name(settings.method);
  report.config_file = config.source_file.empty() ? config_file : config.source_file;
  report.date = today();
  report.free = free;
  report.run = run;
  report.before = run.start;
  report.rotation_false_cues_forbidden = rules.forbid_rotation_false_cues;
  report.force_false_cues_capped = cap_force_false_cues;
  for (const auto& [name, value] : choice.overrides) report.fixed_overrides.push_back(name);
  if (!run.found_feasible) {
    for (const auto& p : free) report.tuned.push_back(p.start);
    report.after = run.start;
    write_tables(std::cout, report);
    std::fprintf(stderr, "otolith tune: no feasible parameter set found (%d evaluations): nothing written\n",
                 run.evaluations);
    return 1;
  }
  // The reported values are rounded to a few digits and evaluated again: the table and the YAML
  // say exactly what these values give (the unrounded best if rounding lost feasibility).
  std::vector<double> exact(free.size()), rounded(free.size());
  for (std::size_t i = 0; i < free.size(); ++i) {
    exact[i] = from_unit(free[i], run.best_unit[i]);
    rounded[i] = std::clamp(round_significant(exact[i], kReportedDigits), free[i].lower, free[i].upper);
  }
  report.tuned = rounded;
  report.values = apply_values(free, rounded, base);
  report.after = objective.evaluate_values(report.values);
  if (!report.after.feasible()) {
    report.tuned = exact;
    report.values = apply_values(free, exact, base);
    report.after = run.best;
  }
  write_tables(std::cout, report);
  const std::string yaml = yaml_fragment(report, algorithm_specs);
  if (o.has("--out")) {
    std::ofstream out(o.get("--out"));
    out << yaml;
    if (!out.flush()) throw std::runtime_error(o.get("--out") + ": cannot be written");
    std::cout << "\nwritten: " << o.get("--out") << '\n';
  } else {
    std::cout << '\n' << yaml;
  }
  return 0;
}

}  // namespace otolith::server

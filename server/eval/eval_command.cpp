#include "server/eval/eval_command.hpp"

#include <iostream>
#include <sstream>

#include "controllers/vehicle/motion_csv.hpp"
#include "controllers/vehicle/scenarios.hpp"
#include "server/app/command_line.hpp"
#include "server/app/vehicle_feed.hpp"
#include "server/config/server_config.hpp"
#include "server/eval/eval_output.hpp"

namespace otolith::server {
namespace {
std::vector<std::string> split_names(const std::string& list) {
  std::vector<std::string> names;
  std::stringstream s(list);
  std::string name;
  while (std::getline(s, name, ',')) names.push_back(name);
  return names;
}
}  // namespace

int run_eval(const std::vector<std::string>& args, const std::string& default_config) {
  const std::vector<OptionSpec> specs = {
      {"--scenario", true, "built-in scenario (see otolith scenarios)"},
      {"--csv", true, "recorded vehicle motion (interfaces.md §3), resampled to the loop rate"},
      {"--algorithm", true, "algorithm(s) to compare, comma-separated (see otolith algorithms)"},
      {"--config", true, "configuration file (default: " + default_config + ")"},
      {"--json", false, "print the results as JSON (interfaces.md §4) instead of the table"},
      {"--samples-out", true, "write every sample of every algorithm to this CSV"},
      {"--report", true, "write a self-contained HTML report with the plots"},
      {"--help", false, "this text"}};
  const ParsedOptions o = parse_options("eval", args, specs);
  if (o.has("--help")) {
    std::cout << usage_text("otolith eval (--scenario NAME | --csv FILE) --algorithm NAME[,NAME...] "
                            "[--config FILE] [--json] [--samples-out FILE.csv] [--report FILE.html]",
                            specs)
              << "\nRuns each algorithm offline on the same vehicle motion through the server's own\n"
                 "cueing engine, at the configured loop rate, and scores what the driver feels.\n"
                 "Deterministic: the same input gives the same results (step times aside).\n";
    return 0;
  }
  if (o.has("--scenario") == o.has("--csv"))
    throw UsageError("otolith eval: give exactly one of --scenario NAME or --csv FILE");
  if (!o.has("--algorithm")) throw UsageError("otolith eval: --algorithm NAME[,NAME...] is required");
  const auto names = split_names(o.get("--algorithm"));
  for (const auto& n : names) {
    bool known = false;
    for (const auto& k : cueing::algorithm_names()) known = known || k == n;
    if (!known) {
      std::string list;
      for (const auto& k : cueing::algorithm_names()) list += (list.empty() ? "" : ", ") + k;
      throw UsageError("otolith eval: unknown algorithm '" + n + "' (known: " + list + ")");
    }
  }
  if (o.has("--scenario")) {
    bool known = false;
    for (const auto& s : vehicle::builtin_scenarios()) known = known || s.name == o.get("--scenario");
    if (!known) throw UsageError("otolith eval: unknown scenario '" + o.get("--scenario") + "' (see otolith scenarios)");
  }
  const ServerConfig config = load_config(o.get("--config", default_config));

  EvalRun run;
  run.rate_hz = config.loop.rate_hz;
  run.scenario = o.has("--scenario") ? o.get("--scenario") : o.get("--csv");
  run.limits = config.context.limits;
  run.motion = load_vehicle_motion(o.get("--scenario"), o.get("--csv"), run.rate_hz);
  // Time from zero whatever the recording's first stamp.
  const double t0 = run.motion.empty() ? 0.0 : run.motion.front().t;
  for (auto& s : run.motion) s.t -= t0;
  run.duration_s = run.motion.empty() ? 0.0 : run.motion.back().t;

  evaluation::EvaluationSettings settings;
  settings.context = config.context;
  settings.engine = config.engine;
  settings.simulator_head_offset_m = config.simulator_head_offset_m;
  for (const auto& name : names)
    run.results.push_back(evaluation::evaluate(run.motion, make_configured_algorithm(config, name), settings));

  if (o.has("--samples-out")) write_samples_csv(o.get("--samples-out"), run);
  if (o.has("--report")) write_html_report(o.get("--report"), run);
  if (o.has("--json"))
    std::cout << eval_json(run).dump(2) << '\n';
  else
    write_table(std::cout, run);
  return 0;
}

}  // namespace otolith::server

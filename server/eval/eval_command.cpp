#include "server/eval/eval_command.hpp"

#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <optional>

#include "controllers/mpc/mpc_cueing.hpp"
#include "controllers/oracle/oracle_cueing.hpp"
#include "server/cli/command_line.hpp"
#include "server/config/server_config.hpp"
#include "server/eval/eval_inputs.hpp"
#include "server/eval/eval_output.hpp"
#include "server/inputs/route_laps.hpp"

namespace otolith::server {
namespace {
void write_vector(std::FILE* out, const char* key, const Eigen::VectorXd& v) {
  std::fprintf(out, "\"%s\":[", key);
  for (Eigen::Index i = 0; i < v.size(); ++i) std::fprintf(out, i ? ",%.17g" : "%.17g", v(i));
  std::fprintf(out, "],");
}
void write_matrix(std::FILE* out, const char* key, const Eigen::MatrixXd& m) {
  std::fprintf(out, "\"%s\":[", key);
  bool first = true;
  for (Eigen::Index r = 0; r < m.rows(); ++r)
    for (Eigen::Index c = 0; c < m.cols(); ++c) {
      std::fprintf(out, first ? "%.17g" : ",%.17g", m(r, c));
      first = false;
    }
  std::fprintf(out, "],");
}
}  // namespace

int run_eval(const std::vector<std::string>& args, const std::string& default_config) {
  const std::vector<OptionSpec> specs = {
      {"--scenario", true, "built-in scenario (see otolith scenarios)"},
      {"--csv", true, "recorded vehicle motion (docs/reference/motion-csv.md), resampled to the loop rate"},
      {"--algorithm", true,
       "algorithm(s) to compare, comma-separated; NAME:param=value[:...] overrides parameters (vectors as a/b/c)"},
      {"--config", true, "configuration file (default: " + default_config + ")"},
      {"--json", false, "print the results as JSON (docs/reference/eval-json.md) instead of the table"},
      {"--samples-out", true, "write every sample of every algorithm to this CSV"},
      {"--window", true,
       "samples the signal metrics, felt score and false cues cover: active (default: the ACTIVE part, without the "
       "engage fade) or all"},
      {"--report", true, "write a self-contained HTML report with the plots"},
      {"--mcap-out", true,
       "write the run as MCAP (Foxglove): the vehicle input, and per algorithm the command, felt signals, legs and "
       "events"},
      {"--dump-qp", true, "write every MPC QP solved to this file, one JSON object per line"},
      {"--preview", true,
       "hand the engine, with every sample, the drive's own future S seconds ahead as a simulator publishes it "
       "(VehiclePreview; docs/guide/preview.md)"},
      {"--route", true,
       "earlier laps of the same route for route memory, comma-separated motion CSVs or session MCAPs "
       "(docs/guide/route-memory.md)"},
      {"--help", false, "this text"}};
  const ParsedOptions o = parse_options("eval", args, specs);
  if (o.has("--help")) {
    std::cout << usage_text(
                     "otolith eval (--scenario NAME | --csv FILE) --algorithm NAME[,NAME...] "
                     "[--config FILE] [--window active|all] [--json] [--samples-out FILE.csv] [--report FILE.html] "
                     "[--mcap-out FILE.mcap] [--preview S] [--route FILE[,FILE...]]",
                     specs)
              << "\nRuns each algorithm offline on the same vehicle motion through the server's own\n"
                 "cueing engine, at the configured loop rate, and scores what the driver feels.\n"
                 "Deterministic: the same input gives the same results (step times aside).\n";
    return 0;
  }
  if (o.has("--scenario") == o.has("--csv"))
    throw UsageError("otolith eval: give exactly one of --scenario NAME or --csv FILE");
  if (!o.has("--algorithm")) throw UsageError("otolith eval: --algorithm NAME[,NAME...] is required");
  evaluation::MetricsWindow window = evaluation::MetricsWindow::kActive;
  if (o.has("--window")) {
    const std::string w = o.get("--window");
    if (w == "all")
      window = evaluation::MetricsWindow::kAll;
    else if (w != "active")
      throw UsageError("otolith eval: --window '" + w + "': expected active or all");
  }
  std::vector<AlgorithmChoice> choices;
  for (const auto& text : split_names("eval", "--algorithm", o.get("--algorithm")))
    choices.push_back(parse_choice("eval", text));
  if (o.has("--scenario")) check_scenario("eval", o.get("--scenario"));
  {
    std::map<std::string, std::string> outputs;  // path → option
    for (const char* option : {"--samples-out", "--report", "--dump-qp", "--mcap-out"}) {
      if (!o.has(option)) continue;
      const std::string path = o.get(option);
      if (const std::string why = unwritable_reason(path); !why.empty())
        throw UsageError("otolith eval: " + std::string(option) + " " + path + ": " + why);
      std::error_code ec;
      const auto st = std::filesystem::status(path, ec);
      if (std::filesystem::exists(st) && !std::filesystem::is_regular_file(st)) continue;  // /dev/null
      const std::string key = std::filesystem::weakly_canonical(path, ec).string();
      if (const auto it = outputs.find(ec ? path : key); it != outputs.end())
        throw UsageError("otolith eval: " + std::string(option) + " " + path + ": the same file as " + it->second);
      outputs[ec ? path : key] = option;
    }
  }
  ServerConfig config = load_config(o.get("--config", default_config));
  if (o.has("--route"))
    config.context.route = load_route_laps("eval", split_names("eval", "--route", o.get("--route")), config);

  EvalRun run;
  run.rate_hz = config.loop.rate_hz;
  run.scenario = o.has("--scenario") ? o.get("--scenario") : o.get("--csv");
  run.limits = config.context.limits;
  run.hexapod = config.context.hexapod;
  run.motion = load_drive(o.get("--scenario"), o.get("--csv"), run.rate_hz);
  run.duration_s = run.motion.empty() ? 0.0 : run.motion.back().t;

  evaluation::EvaluationSettings settings = evaluation_settings(config);
  settings.window = window;
  if (o.has("--preview")) {
    settings.preview_s = number_option("eval", o, "--preview", 0.0, 0.0, 60.0);
    settings.preview_spacing_s = preview_spacing_s(settings.preview_s);
  }
  run.window = window;
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> dump(nullptr, &std::fclose);
  if (o.has("--dump-qp")) {
    dump.reset(std::fopen(o.get("--dump-qp").c_str(), "w"));
    if (!dump) throw UsageError("otolith eval: " + o.get("--dump-qp") + ": cannot be written");
  }
  // The oracle's solve is reported here (evaluate() hands it the same drive: not solved again).
  auto report_solve = [&](const std::string& label, cueing::MotionCueingAlgorithm& algorithm, const char* role) {
    auto* planner = dynamic_cast<oracle::OracleCueing*>(&algorithm);
    if (planner == nullptr) return;
    planner->set_known_drive(evaluation::drive_at_head(run.motion, settings.engine.vehicle_head_offset_m));
    const oracle::OracleSolveReport& r = planner->report();
    std::fprintf(stderr,
                 "otolith eval: %s%s: IPOPT %s in %d iterations over %d solve%s, %.2f s (CPU %.2f s; +%.2f s to "
                 "build): %d variables, "
                 "%d constraints, %ld Jacobian and %ld Hessian nonzeros; felt score in its own model %.4f\n",
                 label.c_str(), role, r.status.c_str(), r.iterations, r.passes, r.passes == 1 ? "" : "s",
                 r.solve_time_s, r.solve_cpu_time_s, r.build_time_s, r.variables, r.constraints, r.jacobian_nonzeros,
                 r.hessian_nonzeros, r.model_felt_score);
  };
  for (const auto& choice : choices) {
    auto algorithm = configured_choice("eval", config, choice);
    report_solve(choice.label, *algorithm, "");
    if (auto* mpc = dynamic_cast<mpc::MpcCueing*>(algorithm.get()); mpc != nullptr && dump) {
      std::FILE* out = dump.get();
      mpc->set_qp_observer([out, label = choice.label](const mpc::QpRecord& q) {
        std::fprintf(out, "{\"algorithm\":\"%s\",\"n\":%d,\"m\":%d,", label.c_str(),
                     static_cast<int>(q.hessian->rows()), static_cast<int>(q.constraint_matrix->rows()));
        write_matrix(out, "H", *q.hessian);
        write_vector(out, "f", *q.linear_term);
        write_matrix(out, "A", *q.constraint_matrix);
        write_vector(out, "lbA", *q.constraint_lower);
        write_vector(out, "ubA", *q.constraint_upper);
        write_vector(out, "lb", *q.lower_bounds);
        write_vector(out, "ub", *q.upper_bounds);
        write_vector(out, "x", *q.solution);
        std::fprintf(out, "\"status\":\"%s\",\"iterations\":%d,\"solve_time_us\":%.3f}\n", qp::to_string(q.info.status),
                     q.info.iterations, q.info.solve_time_s * 1e6);
      });
    }
    run.results.push_back(evaluation::evaluate(run.motion, std::move(algorithm), settings));
    run.results.back().algorithm = choice.label;
    run.actuators.push_back(evaluation::actuator_usage(run.results.back().samples, run.hexapod));
  }
  // gap_closed (against the rules oracle) and gap_closed_free (the unconstrained one), whenever an
  // oracle was asked for: each reference is the result configured as it is when there is one, else
  // evaluated on the same drive for the reference only (not printed as a result; JSON gap_reference).
  bool has_oracle = false;
  for (const auto& choice : choices) has_oracle = has_oracle || choice.name == oracle::OracleCueing::kName;
  if (has_oracle) {
    const AlgorithmChoice classical = parse_choice("eval", "classical"), rules = rules_oracle_choice(),
                          free = free_oracle_choice();
    evaluation::GapReferences refs;
    for (std::size_t i = 0; i < choices.size(); ++i) {
      if (!refs.classical && same_configuration(config, choices[i], classical)) refs.classical = i;
      if (!refs.oracle && same_configuration(config, choices[i], rules)) refs.oracle = i;
      if (!refs.oracle_free && same_configuration(config, choices[i], free)) refs.oracle_free = i;
    }
    auto reference_score = [&](const AlgorithmChoice& choice) {
      auto algorithm = configured_choice("eval", config, choice);
      report_solve(choice.label, *algorithm, " (for gap_closed's reference only)");
      return evaluation::evaluate(run.motion, std::move(algorithm), settings).felt_score;
    };
    if (!refs.classical) refs.classical_score = reference_score(classical);
    if (!refs.oracle) refs.oracle_score = reference_score(rules);
    if (!refs.oracle_free) refs.oracle_free_score = reference_score(free);
    run.gap_reference = evaluation::assign_gap_closed(run.results, refs);
  }

  if (o.has("--samples-out")) write_samples_csv(o.get("--samples-out"), run);
  if (o.has("--report")) write_html_report(o.get("--report"), run);
  if (o.has("--mcap-out")) write_mcap(o.get("--mcap-out"), run);
  if (o.has("--json"))
    std::cout << eval_json(run).dump(2) << '\n';
  else
    write_table(std::cout, run);
  return 0;
}

}  // namespace otolith::server

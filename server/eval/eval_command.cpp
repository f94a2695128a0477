#include "server/eval/eval_command.hpp"

#include <iostream>
#include <map>
#include <sstream>

#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>

#include "controllers/mpc/mpc_cueing.hpp"
#include "controllers/vehicle/motion_csv.hpp"
#include "controllers/vehicle/scenarios.hpp"
#include "server/app/command_line.hpp"
#include "server/app/vehicle_feed.hpp"
#include "server/config/server_config.hpp"
#include "server/eval/eval_output.hpp"

namespace otolith::server {
namespace {
// "A,B,..." with no empty name anywhere ('', ',', 'mpc,' are usage errors, not "nothing to do").
std::vector<std::string> split_names(const std::string& list) {
  std::vector<std::string> names;
  std::size_t begin = 0;
  while (true) {
    const std::size_t end = list.find(',', begin);
    names.push_back(list.substr(begin, end == std::string::npos ? std::string::npos : end - begin));
    if (names.back().empty())
      throw UsageError(list.empty() ? std::string("otolith eval: --algorithm needs at least one name")
                                    : "otolith eval: --algorithm '" + list + "' has an empty name");
    if (end == std::string::npos) return names;
    begin = end + 1;
  }
}

// Why `path` cannot be written (checked before the run, so a long evaluation does not end in a
// write error), or "".
std::string unwritable_reason(const std::string& path) {
  namespace fs = std::filesystem;
  if (path.empty()) return "an empty file name";
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (fs::is_directory(st)) return "is a directory";
  if (fs::exists(st)) return access(path.c_str(), W_OK) == 0 ? "" : "cannot be written (permission denied)";
  fs::path parent = fs::path(path).parent_path();
  if (parent.empty()) parent = ".";
  if (!fs::is_directory(parent, ec)) return "cannot be written: no directory " + parent.string();
  if (access(parent.c_str(), W_OK | X_OK) != 0) return "cannot be written: directory " + parent.string() + " is not writable";
  return "";
}

// "NAME" or "NAME:param=value[:param=value...]": an algorithm with parameters overriding the
// configuration's, e.g. mpc:reference_method=2 (so variants can be compared side by side).
struct AlgorithmChoice {
  std::string label, name;
  std::map<std::string, ParameterValue> overrides;
};

AlgorithmChoice parse_choice(const std::string& text) {
  AlgorithmChoice c;
  c.label = text;
  std::stringstream s(text);
  std::getline(s, c.name, ':');
  for (std::string item; std::getline(s, item, ':');) {
    const auto eq = item.find('=');
    if (eq == std::string::npos || eq == 0)
      throw UsageError("otolith eval: '" + item + "' in '" + text + "' is not param=value");
    const std::string key = item.substr(0, eq), value = item.substr(eq + 1);
    ParameterValue v;
    std::stringstream vs(value);
    bool numeric = true;
    for (std::string e; std::getline(vs, e, '/');) {  // vector elements: 1/1/2 (',' separates algorithms)
      char* end = nullptr;
      const double d = std::strtod(e.c_str(), &end);
      if (e.empty() || end != e.c_str() + e.size()) numeric = false;
      v.numbers.push_back(d);
    }
    if (!numeric) {
      v.numbers.clear();
      if (value == "true" || value == "false") v.numbers.push_back(value == "true" ? 1.0 : 0.0);
      else v.choice = value;
    }
    c.overrides[key] = v;
  }
  return c;
}

std::unique_ptr<cueing::MotionCueingAlgorithm> configured_choice(const ServerConfig& config, const AlgorithmChoice& c) {
  if (c.overrides.empty()) return make_configured_algorithm(config, c.name);
  auto algorithm = cueing::make_algorithm(c.name);
  std::map<std::string, ParameterValue> values = config.algorithm_parameters.at(c.name).all();
  for (const auto& [k, v] : c.overrides) values[k] = v;
  try {
    algorithm->configure(config.context, ParameterValues::resolve(algorithm->parameter_specs(), values));
  } catch (const std::invalid_argument& e) {
    throw UsageError("otolith eval: " + c.label + ": " + e.what());
  }
  return algorithm;
}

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
      {"--csv", true, "recorded vehicle motion (interfaces.md §3), resampled to the loop rate"},
      {"--algorithm", true, "algorithm(s) to compare, comma-separated; NAME:param=value[:...] overrides parameters (vectors as a/b/c)"},
      {"--config", true, "configuration file (default: " + default_config + ")"},
      {"--json", false, "print the results as JSON (interfaces.md §4) instead of the table"},
      {"--samples-out", true, "write every sample of every algorithm to this CSV"},
      {"--report", true, "write a self-contained HTML report with the plots"},
      {"--dump-qp", true, "write every MPC QP solved to this file, one JSON object per line"},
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
  std::vector<AlgorithmChoice> choices;
  for (const auto& text : split_names(o.get("--algorithm"))) choices.push_back(parse_choice(text));
  for (const auto& choice : choices) {
    const std::string& n = choice.name;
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
  {
    std::map<std::string, std::string> outputs;  // path → option
    for (const char* option : {"--samples-out", "--report", "--dump-qp"}) {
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
  const ServerConfig config = load_config(o.get("--config", default_config));

  EvalRun run;
  run.rate_hz = config.loop.rate_hz;
  run.scenario = o.has("--scenario") ? o.get("--scenario") : o.get("--csv");
  run.limits = config.context.limits;
  run.hexapod = config.context.hexapod;
  run.motion = load_vehicle_motion(o.get("--scenario"), o.get("--csv"), run.rate_hz);
  // Time from zero whatever the recording's first stamp.
  const double t0 = run.motion.empty() ? 0.0 : run.motion.front().t;
  for (auto& s : run.motion) s.t -= t0;
  run.duration_s = run.motion.empty() ? 0.0 : run.motion.back().t;

  evaluation::EvaluationSettings settings;
  settings.context = config.context;
  settings.engine = config.engine;
  settings.simulator_head_offset_m = config.simulator_head_offset_m;
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> dump(nullptr, &std::fclose);
  if (o.has("--dump-qp")) {
    dump.reset(std::fopen(o.get("--dump-qp").c_str(), "w"));
    if (!dump) throw UsageError("otolith eval: " + o.get("--dump-qp") + ": cannot be written");
  }
  for (const auto& choice : choices) {
    auto algorithm = configured_choice(config, choice);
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
        std::fprintf(out, "\"status\":\"%s\",\"iterations\":%d,\"solve_time_us\":%.3f}\n",
                     qp::to_string(q.info.status), q.info.iterations, q.info.solve_time_s * 1e6);
      });
    }
    run.results.push_back(evaluation::evaluate(run.motion, std::move(algorithm), settings));
    run.results.back().algorithm = choice.label;
    run.actuators.push_back(evaluation::actuator_usage(run.results.back().samples, run.hexapod));
  }

  if (o.has("--samples-out")) write_samples_csv(o.get("--samples-out"), run);
  if (o.has("--report")) write_html_report(o.get("--report"), run);
  if (o.has("--json"))
    std::cout << eval_json(run).dump(2) << '\n';
  else
    write_table(std::cout, run);
  return 0;
}

}  // namespace otolith::server

#include "server/tune/tune_report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "server/config/config_file.hpp"

namespace otolith::server::tune {
namespace {
std::string format(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

int total(const Evaluation& e, int DriveScore::*field) {
  int n = 0;
  for (const auto& d : e.drives) n += d.*field;
  return n;
}

std::string pad(std::string s, std::size_t width) {
  if (s.size() < width) s.resize(width, ' ');
  return s + ' ';
}

// `text` as YAML comment lines of at most ~100 columns, indented as the algorithm's key.
void write_comment(std::ostream& y, const std::string& text) {
  std::istringstream words(text);
  std::string line;
  for (std::string w; words >> w;) {
    if (!line.empty() && line.size() + 1 + w.size() > 96) {
      y << "  # " << line << '\n';
      line.clear();
    }
    line += (line.empty() ? "" : " ") + w;
  }
  if (!line.empty()) y << "  # " << line << '\n';
}

std::string describe(const Evaluation& e) {
  if (!e.configured) return "refused: " + e.error;
  if (e.feasible()) return "feasible";
  return "infeasible (" + std::to_string(total(e, &DriveScore::limiter_active_samples)) + " limiter samples, " +
         std::to_string(total(e, &DriveScore::violations)) + " violations, " +
         std::to_string(total(e, &DriveScore::rotation_false_cues)) + " rotation false cues, " +
         std::to_string(total(e, &DriveScore::force_false_cues)) + " force false cues)";
}
}  // namespace

std::string progress_line(const Progress& p) {
  std::ostringstream s;
  char head[32];
  std::snprintf(head, sizeof head, "%5d%c", p.evaluation, p.improved ? '*' : ' ');
  s << head << " felt " << (p.result.configured ? format("%.5f", p.result.felt) : std::string("-")) << "  best "
    << (std::isfinite(p.best_feasible_felt) ? format("%.5f", p.best_feasible_felt) : std::string("none")) << "  "
    << describe(p.result) << "  " << format("%.1f s", p.elapsed_s);
  if (p.feasibility_phase) s << "  (feasibility first)";
  return s.str();
}

void write_tables(std::ostream& out, const Report& r) {
  std::size_t w = 16;  // the first column: the longest parameter label or drive name
  for (const auto& p : r.free) w = std::max(w, p.label().size());
  for (const auto& d : r.after.drives) w = std::max(w, d.drive.size());
  out << "otolith tune: " << r.algorithm << " on " << r.after.drives.size() << " drive(s), " << r.method << ", "
      << r.run.evaluations << " evaluations in " << format("%.0f s", r.run.elapsed_s) << " (" << r.run.stop_reason
      << ")";
  if (r.run.first_feasible_evaluation > 1)
    out << ", the first feasible set at evaluation " << r.run.first_feasible_evaluation;
  out << "\n\n";
  out << pad("parameter", w) << pad("start", 12) << pad("tuned", 12) << "search bounds\n";
  for (std::size_t i = 0; i < r.free.size(); ++i) {
    const FreeParameter& p = r.free[i];
    out << pad(p.label(), w) << pad(shortest_decimal(p.start), 12) << pad(shortest_decimal(r.tuned[i]), 12)
        << shortest_decimal(p.lower) << " .. " << shortest_decimal(p.upper) << (p.log_space ? " (log)" : " (linear)")
        << '\n';
  }
  out << '\n'
      << pad("drive", w) << pad("felt before", 12) << pad("felt after", 12) << pad("violations", 12)
      << pad("limiter samples", 17) << pad("rotation false cues", 21) << "force false cues\n";
  for (std::size_t i = 0; i < r.after.drives.size(); ++i) {
    const DriveScore& a = r.after.drives[i];
    const DriveScore* b = i < r.before.drives.size() ? &r.before.drives[i] : nullptr;
    out << pad(a.drive, w) << pad(b ? format("%.5f", b->felt_score) : "-", 12) << pad(format("%.5f", a.felt_score), 12)
        << pad((b ? std::to_string(b->violations) : "-") + " -> " + std::to_string(a.violations), 12)
        << pad((b ? std::to_string(b->limiter_active_samples) : "-") + " -> " +
                   std::to_string(a.limiter_active_samples),
               17)
        << pad((b ? std::to_string(b->rotation_false_cues) : "-") + " -> " + std::to_string(a.rotation_false_cues), 21)
        << (b ? std::to_string(b->force_false_cues) : "-") << " -> " << a.force_false_cues << '\n';
  }
  out << pad("geometric mean", w) << pad(format("%.5f", r.before.felt), 12) << format("%.5f", r.after.felt)
      << (r.after.felt < r.before.felt ? format("  (%.1f %% lower)", 100.0 * (1.0 - r.after.felt / r.before.felt))
                                       : std::string())
      << '\n';
}

std::string yaml_fragment(const Report& r, const std::vector<ParameterSpec>& specs) {
  std::ostringstream y;
  std::string drives;
  for (const auto& d : r.after.drives) drives += (drives.empty() ? "" : ", ") + d.drive;
  std::string tuned;
  for (std::size_t i = 0; i < r.free.size(); ++i)
    tuned += (tuned.empty() ? "" : ", ") + r.free[i].label() + " " + shortest_decimal(r.free[i].start) + " -> " +
             shortest_decimal(r.tuned[i]);
  std::vector<std::string> conditions = {"zero violations", "zero safety-limiter samples"};
  if (r.rotation_false_cues_forbidden) conditions.push_back("zero false rotation cues");
  if (r.force_false_cues_capped) conditions.push_back("no more false specific-force cue samples than the start's");
  std::string rules;
  for (std::size_t i = 0; i < conditions.size(); ++i)
    rules += (i == 0 ? "" : i + 1 == conditions.size() ? " and " : ", ") + conditions[i];
  std::string text = "Chosen by `otolith tune` on " + r.date + " (config " + r.config_file + "): " + r.method + ", " +
                     std::to_string(r.run.evaluations) + " evaluations (" + r.run.stop_reason + "). Drives: " + drives +
                     ". Objective: geometric mean of felt_score over the drives, subject to " + rules +
                     " on every drive: " + format("%.6f", r.before.felt) + " -> " + format("%.6f", r.after.felt) +
                     ". Tuned: " + tuned + "; every other parameter as in that config. felt_score after, per drive:";
  for (const auto& d : r.after.drives) text += " " + d.drive + " " + format("%.9g", d.felt_score);
  write_comment(y, text);
  y << "  " << r.algorithm << ":\n";
  for (const auto& spec : specs) {
    bool written = false;
    for (const auto& p : r.free) written = written || p.name == spec.name;
    for (const auto& o : r.fixed_overrides) written = written || o == spec.name;
    const auto it = r.values.find(spec.name);
    if (written && it != r.values.end()) y << "    " << spec.name << ": " << yaml_value_text(spec, it->second) << '\n';
  }
  return y.str();
}

}  // namespace otolith::server::tune

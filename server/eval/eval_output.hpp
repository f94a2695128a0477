// What `otolith eval` writes: the comparison table, the JSON of docs/reference/eval-json.md, the
// per-sample CSV and the self-contained HTML report.
#pragma once

#include <nlohmann/json.hpp>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "controllers/evaluation/evaluation.hpp"
#include "controllers/evaluation/leg_metrics.hpp"

namespace otolith::server {

struct EvalRun {
  std::string scenario;  ///< scenario name, or the CSV path
  double duration_s = 0.0;
  double rate_hz = 100.0;
  platform::WorkspaceLimits limits;
  std::vector<VehicleSample> motion;  ///< at the loop rate
  std::vector<evaluation::AlgorithmEvaluation> results;
  evaluation::MetricsWindow window = evaluation::MetricsWindow::kActive;
  /// Set when an oracle was evaluated: what gap_closed is measured against.
  std::optional<evaluation::GapReference> gap_reference;
  kinematics::HexapodGeometry hexapod = kinematics::default_hexapod();
  std::vector<evaluation::ActuatorUsage> actuators;  ///< per result (docs/reference/eval-json.md); may be empty
};

/// docs/reference/eval-json.md (keys in the documented order), with the additions of CHANGELOG.md:
/// "window" and "gap_reference" at the top, per channel "delay_at_window_edge" (delay_s null when
/// true), per result "window_samples", "gap_closed" (against the rules oracle) and "gap_closed_free"
/// (against the unconstrained one; both with an oracle), "false_cues_specific_force" and
/// "false_cues_rotation" (channel-samples), "limiter_active_samples" and "false_cues_by_channel".
nlohmann::ordered_json eval_json(const EvalRun& run);
void write_table(std::ostream& out, const EvalRun& run);
/// One row per sample and algorithm: algorithm,t, fv_*, wv_*, fp_*, wp_*, the command's pose,
/// velocities and accelerations, mode, limiter_active.
void write_samples_csv(const std::string& path, const EvalRun& run);
void write_html_report(const std::string& path, const EvalRun& run);
/// The run as MCAP (session_mcap.hpp): /vehicle_input and /felt/vehicle once, the other channels
/// per algorithm under "/<algorithm>"; log time = the drive's t.
void write_mcap(const std::string& path, const EvalRun& run);

}  // namespace otolith::server

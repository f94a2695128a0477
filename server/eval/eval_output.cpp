#include "server/eval/eval_output.hpp"

#include "server/sessions/session_mcap.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <stdexcept>

namespace otolith::server {
namespace assets {
extern const char kReportTemplate[];
extern const char kUplotJs[];
extern const char kUplotCss[];
}  // namespace assets

namespace {
constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;
const char* kCommandNames[6] = {"x", "y", "z", "roll", "pitch", "yaw"};

double felt(const vestibular::Sensation& s, std::size_t c) {
  return c < 3 ? s.specific_force(static_cast<Eigen::Index>(c)) : s.angular_velocity(static_cast<Eigen::Index>(c - 3));
}

std::ofstream open_or_throw(const std::string& path) {
  std::ofstream out(path);
  if (!out) throw std::runtime_error(path + ": cannot be written");
  return out;
}
}  // namespace

// Leg usage (docs/reference/kinematics.md#usage-figures): peak usages, and the samples beyond each
// leg limit (an addition).
static void add_actuators(nlohmann::ordered_json& a, const EvalRun& run, std::size_t index) {
  if (index >= run.actuators.size()) return;
  const evaluation::ActuatorUsage& u = run.actuators[index];
  a["actuators"] = {
      {"length", u.length},
      {"velocity", u.velocity},
      {"acceleration", u.acceleration},
      {"samples_beyond",
       {{"stroke", u.outside_stroke}, {"velocity", u.over_velocity}, {"acceleration", u.over_acceleration}}}};
}

// An algorithm that predicts the car (docs/reference/eval-json.md#prediction): the source it followed,
// the share of planning steps per source, the previews by verdict, the prediction error τ ahead.
static void add_prediction(nlohmann::ordered_json& a, const evaluation::AlgorithmEvaluation& r) {
  if (!r.predictor) return;
  a["predictor"] = prediction::predictor_name(*r.predictor);
  for (std::size_t i = 0; i < prediction::kPredictorCount; ++i)
    a["predictor_share"][prediction::predictor_name(static_cast<prediction::Predictor>(i))] = r.predictor_share[i];
  for (std::size_t i = 1; i < prediction::kPreviewVerdictCount; ++i)
    a["previews"][prediction::preview_verdict_name(static_cast<prediction::PreviewVerdict>(i))] = r.preview_verdicts[i];
  nlohmann::ordered_json e = nlohmann::ordered_json::object();
  for (const evaluation::PredictionError& p : r.prediction_error) {
    char key[16];
    std::snprintf(key, sizeof key, "%g", p.ahead_s);
    if (p.samples == 0) {
      e[key] = nullptr;  // beyond the horizon
      continue;
    }
    nlohmann::ordered_json c;
    for (std::size_t k = 0; k < 6; ++k) c[evaluation::kChannelNames[k]] = p.channel_rmse[k];
    e[key] = {{"felt_rmse", p.felt_rmse}, {"samples", p.samples}, {"channels", c}};
  }
  a["prediction_error"] = e;
}

nlohmann::ordered_json eval_json(const EvalRun& run) {
  nlohmann::ordered_json j;
  j["scenario"] = run.scenario;
  j["duration_s"] = run.duration_s;
  j["rate_hz"] = run.rate_hz;
  // The samples the signal metrics, felt score and false cues cover (safety figures: every tick).
  j["window"] = evaluation::window_name(run.window);
  auto optional = [](const std::optional<double>& v) {
    return v ? nlohmann::ordered_json(*v) : nlohmann::ordered_json(nullptr);
  };
  if (run.gap_reference) {
    // oracle_*: the rules oracle (gap_closed); oracle_free_*: the unconstrained one (gap_closed_free).
    const evaluation::GapReference& g = *run.gap_reference;
    j["gap_reference"] = {{"classical_felt_score", g.classical_felt_score},
                          {"oracle_felt_score", optional(g.oracle_felt_score)},
                          {"oracle_free_felt_score", optional(g.oracle_free_felt_score)},
                          {"classical_is_a_result", g.classical_is_a_result},
                          {"oracle_is_a_result", g.oracle_is_a_result},
                          {"oracle_free_is_a_result", g.oracle_free_is_a_result}};
  }
  j["results"] = nlohmann::ordered_json::array();
  for (const auto& r : run.results) {
    nlohmann::ordered_json a;
    a["algorithm"] = r.algorithm;
    for (std::size_t c = 0; c < 6; ++c) {
      const auto& m = r.channels[c];
      a["channels"][evaluation::kChannelNames[c]] = {
          {"rmse", m.rmse},
          {"correlation", m.correlation},
          {"delay_s", m.delay_measured() ? nlohmann::ordered_json(m.delay_s) : nlohmann::ordered_json(nullptr)},
          {"scale", m.scale},
          {"delay_at_window_edge", m.delay_at_window_edge}};
    }
    for (std::size_t i = 0; i < kDofCount; ++i) {
      a["workspace"][kDofNames[i]] = {{"position", r.workspace.position[i]},
                                      {"velocity", r.workspace.velocity[i]},
                                      {"acceleration", r.workspace.acceleration[i]}};
    }
    a["violations"] = r.violations;
    a["felt_score"] = r.felt_score;
    if (run.gap_reference) {
      a["gap_closed"] = optional(r.gap_closed);
      a["gap_closed_free"] = optional(r.gap_closed_free);
    }
    a["window_samples"] = r.window_samples;
    a["false_cues"] = r.false_cues;
    // Channel-samples of false cues on the three specific-force and the three rotation channels.
    a["false_cues_specific_force"] = r.channel_false_cues[0] + r.channel_false_cues[1] + r.channel_false_cues[2];
    a["false_cues_rotation"] = r.channel_false_cues[3] + r.channel_false_cues[4] + r.channel_false_cues[5];
    // The same while ENGAGING, in any window (the engage fade is not in the default one).
    a["false_cues_engaging"] = r.engaging_false_cues;
    for (std::size_t c = 0; c < 6; ++c)
      a["false_cues_engaging_by_channel"][evaluation::kChannelNames[c]] = r.engaging_channel_false_cues[c];
    a["step_time_us"] = {{"median", r.step_time_median_us}, {"p99", r.step_time_p99_us}, {"max", r.step_time_max_us}};
    a["limiter_active_samples"] = r.limiter_active_samples;
    for (std::size_t c = 0; c < 6; ++c)
      a["false_cues_by_channel"][evaluation::kChannelNames[c]] = r.channel_false_cues[c];
    add_prediction(a, r);
    add_actuators(a, run, j["results"].size());
    j["results"].push_back(a);
  }
  return j;
}

void write_table(std::ostream& out, const EvalRun& run) {
  char line[512];
  std::snprintf(
      line, sizeof line, "%s: %.1f s at %.0f Hz; metrics over the %s window (%s)\n\n", run.scenario.c_str(),
      run.duration_s, run.rate_hz, evaluation::window_name(run.window),
      run.window == evaluation::MetricsWindow::kActive ? "ACTIVE samples; safety figures: every tick" : "every sample");
  out << line;
  auto row = [&](const std::string& label, auto value_of) {
    std::snprintf(line, sizeof line, "  %-28s", label.c_str());
    out << line;
    for (const auto& r : run.results) {
      std::snprintf(line, sizeof line, " %16s", value_of(r).c_str());
      out << line;
    }
    out << '\n';
  };
  auto fixed = [](double v, int digits) {
    std::ostringstream s;
    s << std::fixed << std::setprecision(digits) << v;
    return s.str();
  };
  // A delay whose peak sits at the edge of the ±1 s search is not a measurement.
  auto delay = [&](const evaluation::ChannelMetrics& m) {
    if (m.delay_measured()) return fixed(m.delay_s, 2);
    return std::string(m.delay_s > 0 ? ">" : "<-") + fixed(std::abs(m.delay_s), 0) + " s";
  };
  row("", [](const evaluation::AlgorithmEvaluation& r) { return r.algorithm; });
  row("felt score (lower: better)", [&](const auto& r) { return fixed(r.felt_score, 3); });
  row("false cues: force / rotation", [](const auto& r) {
    return std::to_string(r.channel_false_cues[0] + r.channel_false_cues[1] + r.channel_false_cues[2]) + " / " +
           std::to_string(r.channel_false_cues[3] + r.channel_false_cues[4] + r.channel_false_cues[5]);
  });
  row("  while engaging", [](const auto& r) {
    const auto& f = r.engaging_channel_false_cues;
    return std::to_string(f[0] + f[1] + f[2]) + " / " + std::to_string(f[3] + f[4] + f[5]);
  });
  if (run.gap_reference) {
    const evaluation::GapReference& g = *run.gap_reference;
    auto share = [&](const std::optional<double>& v) { return v ? fixed(*v, 2) : std::string("-"); };
    row("gap closed (rules oracle)", [&](const auto& r) { return share(r.gap_closed); });
    row("gap closed (free oracle)", [&](const auto& r) { return share(r.gap_closed_free); });
    auto score = [&](const std::optional<double>& v, bool is_a_result) {
      if (!v) return std::string("-");
      return fixed(*v, 3) + (is_a_result ? "" : " (evaluated for the reference only)");
    };
    std::snprintf(
        line, sizeof line,
        "  (gap closed: classical 0, oracle 1; classical felt score %.3f%s; rules oracle "
        "(oracle:rotation_felt_fraction=0.9:vertical_tilt_fraction=0.9) %s; free oracle (oracle) %s)\n",
        g.classical_felt_score,
        g.classical_is_a_result ? "" : " (the configured classical washout, evaluated for the reference only)",
        score(g.oracle_felt_score, g.oracle_is_a_result).c_str(),
        score(g.oracle_free_felt_score, g.oracle_free_is_a_result).c_str());
    out << line;
  }
  row("window samples", [](const auto& r) { return std::to_string(r.window_samples); });
  bool predicts = false;
  for (const auto& r : run.results) predicts = predicts || r.predictor.has_value();
  if (predicts) {
    row("predictor", [](const auto& r) {
      return r.predictor ? std::string(prediction::predictor_name(*r.predictor)) : std::string("-");
    });
    for (std::size_t j = 0; j < prediction::PredictionStatus::kAheadS.size(); ++j) {
      char label[64];
      std::snprintf(label, sizeof label, "prediction error %g s ahead", prediction::PredictionStatus::kAheadS[j]);
      row(label, [&](const auto& r) {
        if (j >= r.prediction_error.size() || r.prediction_error[j].samples == 0) return std::string("-");
        return fixed(r.prediction_error[j].felt_rmse, 3);
      });
    }
  }
  out << "  felt signal: RMSE / correlation / delay [s] / scale\n";
  for (std::size_t c = 0; c < 6; ++c) {
    const std::string unit = c < 3 ? " [m/s^2]" : " [rad/s]";
    row(std::string(evaluation::kChannelNames[c]) + " RMSE" + unit,
        [&](const auto& r) { return fixed(r.channels[c].rmse, 4); });
    row(std::string(evaluation::kChannelNames[c]) + " correlation",
        [&](const auto& r) { return fixed(r.channels[c].correlation, 3); });
    row(std::string(evaluation::kChannelNames[c]) + " delay / scale",
        [&](const auto& r) { return delay(r.channels[c]) + " / " + fixed(r.channels[c].scale, 2); });
  }
  out << "  workspace used (peak |q| / limit): position / velocity / acceleration\n";
  for (std::size_t i = 0; i < kDofCount; ++i)
    row(kDofNames[i], [&](const auto& r) {
      return fixed(r.workspace.position[i], 2) + "/" + fixed(r.workspace.velocity[i], 2) + "/" +
             fixed(r.workspace.acceleration[i], 2);
    });
  row("violations", [](const auto& r) { return std::to_string(r.violations); });
  if (run.actuators.size() == run.results.size()) {
    auto leg_row = [&](const std::string& label, auto value_of) {
      std::snprintf(line, sizeof line, "  %-28s", label.c_str());
      out << line;
      for (const auto& u : run.actuators) {
        std::snprintf(line, sizeof line, " %16s", value_of(u).c_str());
        out << line;
      }
      out << '\n';
    };
    leg_row("legs used: len/vel/acc", [&](const evaluation::ActuatorUsage& u) {
      return fixed(u.length, 2) + "/" + fixed(u.velocity, 2) + "/" + fixed(u.acceleration, 2);
    });
    leg_row("legs beyond: len/vel/acc", [](const evaluation::ActuatorUsage& u) {
      return std::to_string(u.outside_stroke) + "/" + std::to_string(u.over_velocity) + "/" +
             std::to_string(u.over_acceleration);
    });
  }
  row("false cues [window samples]", [](const auto& r) { return std::to_string(r.false_cues); });
  row("  by channel f_x/f_y/f_z", [](const auto& r) {
    return std::to_string(r.channel_false_cues[0]) + "/" + std::to_string(r.channel_false_cues[1]) + "/" +
           std::to_string(r.channel_false_cues[2]);
  });
  row("  by channel w_x/w_y/w_z", [](const auto& r) {
    return std::to_string(r.channel_false_cues[3]) + "/" + std::to_string(r.channel_false_cues[4]) + "/" +
           std::to_string(r.channel_false_cues[5]);
  });
  row("limiter active [ticks]", [](const auto& r) { return std::to_string(r.limiter_active_samples); });
  row("step median / p99 [us]",
      [&](const auto& r) { return fixed(r.step_time_median_us, 1) + " / " + fixed(r.step_time_p99_us, 1); });
  row("step max [us]", [&](const auto& r) { return fixed(r.step_time_max_us, 1); });
}

void write_samples_csv(const std::string& path, const EvalRun& run) {
  std::ofstream out = open_or_throw(path);
  out << "algorithm,t,fv_x,fv_y,fv_z,wv_x,wv_y,wv_z,fp_x,fp_y,fp_z,wp_x,wp_y,wp_z,"
         "x,y,z,roll,pitch,yaw,vx,vy,vz,droll,dpitch,dyaw,ax,ay,az,ddroll,ddpitch,ddyaw,mode,limiter_active,"
         "leg1,leg2,leg3,leg4,leg5,leg6\n";
  out << std::setprecision(17);
  for (const auto& r : run.results) {
    for (const auto& s : r.samples) {
      out << r.algorithm << ',' << s.t;
      for (std::size_t c = 0; c < 6; ++c) out << ',' << felt(s.felt_vehicle, c);
      for (std::size_t c = 0; c < 6; ++c) out << ',' << felt(s.felt_platform, c);
      for (int i = 0; i < 6; ++i) out << ',' << s.command.pose(i);
      for (int i = 0; i < 6; ++i) out << ',' << s.command.velocity(i);
      for (int i = 0; i < 6; ++i) out << ',' << s.command.acceleration(i);
      out << ',' << cueing::mode_name(s.mode) << ',' << (s.limiter_active ? 1 : 0);
      const kinematics::Vec6 legs = kinematics::leg_lengths(run.hexapod, s.command.pose);
      for (int i = 0; i < 6; ++i) out << ',' << legs(i);
      out << '\n';
    }
  }
  if (!out) throw std::runtime_error(path + ": write failed");
}

void write_mcap(const std::string& path, const EvalRun& run) {
  std::ofstream out(path, std::ios::binary);
  if (!out) throw std::runtime_error(path + ": cannot be written");
  mcap::Writer writer(kMcapProfile, kMcapLibrary);
  const McapSchemaIds schemas = add_otolith_schemas(writer);
  const VehicleChannels vehicle = add_vehicle_channels(writer, schemas);
  std::vector<CommandChannels> algorithms;
  for (const auto& r : run.results) algorithms.push_back(add_command_channels(writer, schemas, "/" + r.algorithm));
  const std::size_t n = run.results.empty() ? 0 : run.results.front().samples.size();
  const auto per_chunk = static_cast<std::size_t>(std::max(1.0, std::round(run.rate_hz)));  // one second
  for (std::size_t k = 0; k < n; ++k) {
    const auto& first = run.results.front().samples[k];
    const auto time = static_cast<std::uint64_t>(std::llround(std::max(0.0, first.t) * 1e9));
    const VehicleSample input = k < run.motion.size() ? run.motion[k] : VehicleSample{};
    write_vehicle_row(writer, vehicle, time, first.t, input, true, 0.0, first.felt_vehicle.specific_force,
                      first.felt_vehicle.angular_velocity);
    for (std::size_t a = 0; a < run.results.size(); ++a) {
      const auto& s = run.results[a].samples[k];
      write_command_row(writer, algorithms[a], time, s.t, s.mode, run.results[a].algorithm, s.command,
                        kinematics::legs(run.hexapod, s.command), s.limiter_active, s.felt_platform.specific_force,
                        s.felt_platform.angular_velocity, "");
    }
    if ((k + 1) % per_chunk == 0) {
      writer.end_chunk();
      out.write(writer.out().data(), static_cast<std::streamsize>(writer.out().size()));
      writer.out().clear();
    }
  }
  writer.finish();
  out.write(writer.out().data(), static_cast<std::streamsize>(writer.out().size()));
  out.close();
  if (!out) throw std::runtime_error(path + ": write failed");
}

void write_html_report(const std::string& path, const EvalRun& run) {
  // The report's data: metrics, limits, and the signals (decimated to at most ~5000 points).
  nlohmann::ordered_json data = eval_json(run);
  const std::size_t n = run.results.empty() ? 0 : run.results.front().samples.size();
  const std::size_t stride = std::max<std::size_t>(1, (n + 4999) / 5000);
  auto round4 = [](double v) { return std::round(v * 1e4) / 1e4; };
  nlohmann::ordered_json samples;
  samples["t"] = nlohmann::ordered_json::array();
  for (std::size_t k = 0; k < n; k += stride) samples["t"].push_back(round4(run.results.front().samples[k].t));
  for (std::size_t c = 0; c < 6; ++c) {
    auto& v = samples["vehicle"][evaluation::kChannelNames[c]] = nlohmann::ordered_json::array();
    for (std::size_t k = 0; k < n; k += stride)
      v.push_back(round4(felt(run.results.front().samples[k].felt_vehicle, c)));
  }
  for (const auto& r : run.results) {
    for (std::size_t c = 0; c < 6; ++c) {
      auto& v = samples["platform"][r.algorithm][evaluation::kChannelNames[c]] = nlohmann::ordered_json::array();
      for (std::size_t k = 0; k < n; k += stride) v.push_back(round4(felt(r.samples[k].felt_platform, c)));
    }
    for (int i = 0; i < 6; ++i) {
      auto& v = samples["command"][r.algorithm][kCommandNames[i]] = nlohmann::ordered_json::array();
      const double unit = i < 3 ? 1.0 : kRadToDeg;
      for (std::size_t k = 0; k < n; k += stride) v.push_back(round4(unit * r.samples[k].command.pose(i)));
    }
  }
  data["samples"] = samples;
  for (std::size_t i = 0; i < kDofCount; ++i) {
    const double unit = i < 3 ? 1.0 : kRadToDeg;
    data["limits"][kDofNames[i]] = {{"min", unit * run.limits.dof[i].position_min},
                                    {"max", unit * run.limits.dof[i].position_max}};
  }
  std::string html = assets::kReportTemplate;
  auto substitute = [&html](const std::string& marker, const std::string& value) {
    const auto at = html.find(marker);
    if (at == std::string::npos) throw std::logic_error("report template lacks " + marker);
    html.replace(at, marker.size(), value);
  };
  std::string json = data.dump();
  // Inside a <script> element "</" would end it early; JSON allows "<\/".
  for (std::size_t at = json.find("</"); at != std::string::npos; at = json.find("</", at + 2))
    json.insert(at + 1, "\\");
  substitute("/*OTOLITH_UPLOT_CSS*/", assets::kUplotCss);
  substitute("/*OTOLITH_DATA*/", json);
  substitute("/*OTOLITH_UPLOT_JS*/", assets::kUplotJs);  // last: the library may contain markers' text
  std::ofstream out = open_or_throw(path);
  out << html;
  if (!out) throw std::runtime_error(path + ": write failed");
}

}  // namespace otolith::server

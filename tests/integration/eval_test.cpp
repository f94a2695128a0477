// `otolith eval` as users run it: the binary, its files, its numbers.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "controllers/vehicle/scenarios.hpp"
#include "controllers/vestibular/vestibular_model.hpp"
#include "process.hpp"

using namespace otolith;
using namespace otolith::testing;

namespace {
std::string run_eval(const std::vector<std::string>& args, const std::string& tag, int expected_exit = 0) {
  std::vector<std::string> full = {"eval"};
  full.insert(full.end(), args.begin(), args.end());
  ChildProcess p(OTOLITH_BINARY, full, temp_path(tag + ".log"));
  const auto rc = p.wait(120.0);
  EXPECT_EQ(rc, expected_exit) << p.log();
  std::ifstream out(temp_path(tag + ".log") + ".out");
  std::stringstream s;
  s << out.rdbuf();
  return expected_exit == 0 ? s.str() : p.log();
}

// Reads the per-sample CSV into columns by name.
std::map<std::string, std::vector<double>> read_samples(const std::string& path, const std::string& algorithm) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  std::vector<std::string> names;
  std::stringstream h(line);
  for (std::string c; std::getline(h, c, ',');) names.push_back(c);
  std::map<std::string, std::vector<double>> columns;
  while (std::getline(in, line)) {
    std::stringstream s(line);
    std::string cell;
    std::getline(s, cell, ',');
    if (cell != algorithm) continue;
    for (std::size_t i = 1; i < names.size() && std::getline(s, cell, ','); ++i) {
      if (names[i] == "mode") continue;
      columns[names[i]].push_back(std::stod(cell));
    }
  }
  return columns;
}

void strip_timing(nlohmann::json& j) {
  for (auto& r : j["results"]) r.erase("step_time_us");
}
}  // namespace

TEST(Eval, TwoRunsGiveIdenticalJsonApartFromStepTimes) {
  const std::vector<std::string> args = {"--scenario", "thesis-lane-change-brake", "--algorithm", "classical",
                                         "--json"};
  auto a = nlohmann::json::parse(run_eval(args, "det-a"));
  auto b = nlohmann::json::parse(run_eval(args, "det-b"));
  ASSERT_TRUE(a["results"][0].contains("step_time_us"));
  strip_timing(a);
  strip_timing(b);
  EXPECT_EQ(a.dump(), b.dump());
  // The documented shape (docs/reference/eval-json.md).
  EXPECT_EQ(a["scenario"], "thesis-lane-change-brake");
  EXPECT_EQ(a["rate_hz"], 100);
  EXPECT_NEAR(a["duration_s"].get<double>(), 10.0, 0.5);
  const auto& r = a["results"][0];
  EXPECT_EQ(r["algorithm"], "classical");
  for (const char* ch : {"f_x", "f_y", "f_z", "w_x", "w_y", "w_z"}) {
    for (const char* k : {"rmse", "correlation", "scale"}) EXPECT_TRUE(r["channels"][ch][k].is_number()) << ch << k;
    // A delay at the ±1 s edge of its search is not a measurement: null, and said so.
    const bool edge = r["channels"][ch]["delay_at_window_edge"].get<bool>();
    EXPECT_EQ(r["channels"][ch]["delay_s"].is_null(), edge) << ch;
    if (!edge) EXPECT_LT(std::abs(r["channels"][ch]["delay_s"].get<double>()), 1.0) << ch;
  }
  EXPECT_EQ(a["window"], "active");
  EXPECT_TRUE(r["felt_score"].is_number());
  EXPECT_GT(r["window_samples"].get<int>(), 0);
  EXPECT_FALSE(r.contains("gap_closed"));  // no oracle evaluated
  for (const char* dof : {"x", "y", "z", "roll", "pitch", "yaw"})
    for (const char* k : {"position", "velocity", "acceleration"}) EXPECT_TRUE(r["workspace"][dof][k].is_number());
  EXPECT_TRUE(r["violations"].is_number_integer());
  EXPECT_TRUE(r["false_cues"].is_number_integer());
  // The false cues' totals next to the felt score: channel-samples of the force and rotation channels.
  const auto& by = r["false_cues_by_channel"];
  EXPECT_EQ(r["false_cues_specific_force"].get<int>(),
            by["f_x"].get<int>() + by["f_y"].get<int>() + by["f_z"].get<int>());
  EXPECT_EQ(r["false_cues_rotation"].get<int>(), by["w_x"].get<int>() + by["w_y"].get<int>() + by["w_z"].get<int>());
  // ... and those while ENGAGING (outside the default window), per channel.
  EXPECT_TRUE(r["false_cues_engaging"].is_number_integer());
  for (const char* ch : {"f_x", "f_y", "f_z", "w_x", "w_y", "w_z"})
    EXPECT_TRUE(r["false_cues_engaging_by_channel"][ch].is_number_integer()) << ch;
}

// gap_closed is the share of the way from the classical washout to the rules oracle
// (oracle:rotation_felt_fraction=0.9:vertical_tilt_fraction=0.9), gap_closed_free to the
// unconstrained one (docs/design/evaluation.md#gap-closed). With any oracle asked for, eval obtains both: a requested
// one is recognised by its configuration (here the rules oracle with its overrides in the other order), the other is
// evaluated for the reference only, as the classical washout is when not asked for. Cross-checked by a second run that
// asks for the other two.
TEST(Eval, GapClosedAgainstTheRulesOracleAndGapClosedFreeAgainstTheUnconstrainedOne) {
  const auto a =
      nlohmann::json::parse(run_eval({"--scenario", "step-brake", "--algorithm",
                                      "mpc,oracle:vertical_tilt_fraction=0.9:rotation_felt_fraction=0.9", "--json"},
                                     "gap-a"));
  const auto& g = a["gap_reference"];
  EXPECT_FALSE(g["classical_is_a_result"].get<bool>());
  EXPECT_TRUE(g["oracle_is_a_result"].get<bool>());
  EXPECT_FALSE(g["oracle_free_is_a_result"].get<bool>());
  const double c = g["classical_felt_score"], rules = g["oracle_felt_score"], free = g["oracle_free_felt_score"];
  EXPECT_EQ(rules, a["results"][1]["felt_score"].get<double>());
  ASSERT_LT(free, rules);  // the rules cost the oracle something on a step brake
  ASSERT_LT(rules, c);
  const auto& mpc = a["results"][0];
  const double s = mpc["felt_score"];
  EXPECT_NEAR(mpc["gap_closed"].get<double>(), (c - s) / (c - rules), 1e-12);
  EXPECT_NEAR(mpc["gap_closed_free"].get<double>(), (c - s) / (c - free), 1e-12);
  EXPECT_TRUE(a["results"][1]["gap_closed"].is_null());  // the reference itself
  EXPECT_NEAR(a["results"][1]["gap_closed_free"].get<double>(), (c - rules) / (c - free), 1e-12);

  const auto b = nlohmann::json::parse(
      run_eval({"--scenario", "step-brake", "--algorithm", "classical,oracle", "--json"}, "gap-b"));
  const auto& h = b["gap_reference"];
  EXPECT_TRUE(h["classical_is_a_result"].get<bool>());
  EXPECT_FALSE(h["oracle_is_a_result"].get<bool>());
  EXPECT_TRUE(h["oracle_free_is_a_result"].get<bool>());
  EXPECT_EQ(b["results"][0]["felt_score"].get<double>(), c);     // the same classical reference
  EXPECT_EQ(b["results"][1]["felt_score"].get<double>(), free);  // the same unconstrained oracle
  EXPECT_EQ(h["oracle_felt_score"].get<double>(), rules);        // the same rules oracle
  EXPECT_NEAR(b["results"][1]["gap_closed"].get<double>(), (c - free) / (c - rules), 1e-12);
  EXPECT_TRUE(b["results"][1]["gap_closed_free"].is_null());
}

TEST(Eval, ClassicalHasNoViolationOnAnyBuiltInScenario) {
  for (const auto& s : vehicle::builtin_scenarios()) {
    const auto j =
        nlohmann::json::parse(run_eval({"--scenario", s.name, "--algorithm", "classical", "--json"}, "all-" + s.name));
    const auto& r = j["results"][0];
    EXPECT_EQ(r["violations"], 0) << s.name;
    EXPECT_EQ(r["limiter_active_samples"], 0) << s.name;
    for (const char* dof : {"x", "y", "z", "roll", "pitch", "yaw"})
      EXPECT_LT(r["workspace"][dof]["position"].get<double>(), 1.0) << s.name << " " << dof;
  }
}

TEST(Eval, FeltPlatformSignalsAgreeWithTheCommandedPoseByFiniteDifferences) {
  // GIVEN the per-sample CSV of a run
  const std::string csv = temp_path("fd.csv");
  run_eval({"--scenario", "thesis-lane-change-brake", "--algorithm", "classical", "--samples-out", csv}, "fd");
  auto c = read_samples(csv, "classical");
  const std::size_t n = c["t"].size();
  ASSERT_GT(n, 900u);
  const double dt = c["t"][1] - c["t"][0];
  ASSERT_NEAR(dt, 0.01, 1e-9);

  // WHEN the head's motion is rebuilt here from the pose alone, by central differences, with the
  // specific force written out by hand: f = L(β)(a − g), ω = R(β)β̇, head 1 m above the origin
  // (the default simulator_head_offset_m), f_head = f + ω̇×r + ω×(ω×r)
  const char* pose_names[6] = {"x", "y", "z", "roll", "pitch", "yaw"};
  auto d1 = [&](const std::vector<double>& p, std::size_t k) { return (p[k + 1] - p[k - 1]) / (2 * dt); };
  auto d2 = [&](const std::vector<double>& p, std::size_t k) { return (p[k + 1] - 2 * p[k] + p[k - 1]) / (dt * dt); };
  vestibular::VestibularSystem felt(vestibular::reid_nahon_parameters(), dt, false);
  std::vector<double> fx, fy, fz, wx, wy;
  for (std::size_t k = 1; k + 1 < n; ++k) {
    double p[6], v[6], a[6];
    for (int i = 0; i < 6; ++i) {
      const auto& col = c[pose_names[i]];
      p[i] = col[k];
      v[i] = d1(col, k);
      a[i] = d2(col, k);
    }
    const double cf = std::cos(p[3]), sf = std::sin(p[3]), ct = std::cos(p[4]), st = std::sin(p[4]);
    const double cp = std::cos(p[5]), sp = std::sin(p[5]);
    // L = Rx(φ) Ry(θ) Rz(ψ), rows written out.
    const double L[3][3] = {{ct * cp, ct * sp, -st},
                            {sf * st * cp - cf * sp, sf * st * sp + cf * cp, sf * ct},
                            {cf * st * cp + sf * sp, cf * st * sp - sf * cp, cf * ct}};
    const double ag[3] = {a[0], a[1], a[2] - kGravity};
    double f[3];
    for (int r = 0; r < 3; ++r) f[r] = L[r][0] * ag[0] + L[r][1] * ag[1] + L[r][2] * ag[2];
    // Body rates and their derivative, by differences of ω itself.
    auto omega = [&](std::size_t j) {
      const double phi = c["roll"][j], th = c["pitch"][j];
      const double dphi = d1(c["roll"], j), dth = d1(c["pitch"], j), dpsi = d1(c["yaw"], j);
      return Vec3(dphi - std::sin(th) * dpsi, std::cos(phi) * dth + std::sin(phi) * std::cos(th) * dpsi,
                  -std::sin(phi) * dth + std::cos(phi) * std::cos(th) * dpsi);
    };
    const Vec3 w = omega(k);
    const Vec3 w_dot = (k >= 2 && k + 2 < n) ? Vec3((omega(k + 1) - omega(k - 1)) / (2 * dt)) : Vec3::Zero();
    const Vec3 r(0.0, 0.0, -1.0);
    const Vec3 head = Vec3(f[0], f[1], f[2]) + w_dot.cross(r) + w.cross(w.cross(r));
    const auto s = felt.step(head, w);
    fx.push_back(s.specific_force.x());
    fy.push_back(s.specific_force.y());
    fz.push_back(s.specific_force.z());
    wx.push_back(s.angular_velocity.x());
    wy.push_back(s.angular_velocity.y());
  }
  // THEN eval's felt platform signals are the same, within the finite-difference error.
  auto compare = [&](const std::vector<double>& mine, const std::string& column) {
    const auto& theirs = c[column];
    double err = 0.0, energy = 0.0;
    for (std::size_t k = 0; k < mine.size(); ++k) {
      err += std::pow(mine[k] - theirs[k + 1], 2);
      energy += std::pow(theirs[k + 1], 2);
    }
    const double rms_err = std::sqrt(err / mine.size()), rms = std::sqrt(energy / mine.size());
    EXPECT_LT(rms_err, 0.05 * rms + 1e-4) << column << ": rms error " << rms_err << " of rms " << rms;
    EXPECT_GT(rms, 1e-3) << column << " carries no signal";
  };
  compare(fx, "fp_x");
  compare(fy, "fp_y");
  compare(fz, "fp_z");
  compare(wx, "wp_x");
  compare(wy, "wp_y");
}

TEST(Eval, TheReportIsSelfContainedAndRendersInABrowser) {
  const std::string report = temp_path("report.html");
  run_eval({"--scenario", "thesis-lane-change-brake", "--algorithm", "classical", "--report", report}, "report");
  std::ifstream in(report);
  std::stringstream s;
  s << in.rdbuf();
  const std::string html = s.str();
  EXPECT_EQ(html.find("/*OTOLITH_"), std::string::npos);   // every marker filled
  EXPECT_EQ(html.find("<script src"), std::string::npos);  // nothing loaded from elsewhere
  EXPECT_NE(html.find("uPlot"), std::string::npos);
  if (access("/usr/bin/chromium", X_OK) != 0) GTEST_SKIP() << "no chromium to render the report";
  ChildProcess browser("/usr/bin/chromium",
                       {"--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                        "--disable-background-networking", "--disable-component-update", "--disable-sync",
                        "--user-data-dir=" + temp_path("chromium-profile"), "--virtual-time-budget=5000", "--dump-dom",
                        "file://" + report},
                       temp_path("chromium.log"));
  ASSERT_EQ(browser.wait(90.0), 0) << browser.log();
  std::ifstream dom_in(temp_path("chromium.log") + ".out");
  std::stringstream dom;
  dom << dom_in.rdbuf();
  std::size_t canvases = 0;
  for (auto at = dom.str().find("<canvas"); at != std::string::npos; at = dom.str().find("<canvas", at + 1)) ++canvases;
  EXPECT_EQ(canvases, 12u) << "3 felt forces + 3 felt rotations + 6 commands";
  EXPECT_NE(dom.str().find("thesis-lane-change-brake"), std::string::npos);
}

TEST(Eval, BadInputIsRejectedWithTheReason) {
  const std::string implausible =
      write_temp_file("implausible.csv", "t,f_x,f_y,f_z,w_x,w_y,w_z\n0,0,0,-9.8,0,0,0\n0.01,0,70,-9.8,0,0,0\n");
  EXPECT_NE(run_eval({"--csv", implausible, "--algorithm", "classical"}, "bad1", 2)
                .find("implausible.csv:3: physically implausible"),
            std::string::npos);
  EXPECT_NE(
      run_eval({"--scenario", "slalom", "--algorithm", "classical,magic"}, "bad2", 2).find("unknown algorithm 'magic'"),
      std::string::npos);
  EXPECT_NE(run_eval({"--scenario", "slalom"}, "bad3", 2).find("--algorithm"), std::string::npos);
}

TEST(Eval, RecordedCsvIsEvaluatedLikeAScenario) {
  std::string text = "t,f_x,f_y,f_z,w_x,w_y,w_z\n";
  for (int k = 0; k <= 500; ++k) {  // 5 s, non-uniform steps, a braking pulse
    const double t = k * 0.01 + (k % 2 ? 0.003 : 0.0);
    text += std::to_string(t) + "," + (t > 1.0 && t < 3.0 ? "-4" : "0") + ",0,-9.80665,0,0,0\n";
  }
  const auto j = nlohmann::json::parse(
      run_eval({"--csv", write_temp_file("drive.csv", text), "--algorithm", "classical", "--json"}, "csv"));
  EXPECT_NEAR(j["duration_s"].get<double>(), 5.0, 0.02);
  EXPECT_EQ(j["results"][0]["violations"], 0);
  // The braking pulse was rendered: surge onset and a nose-down tilt.
  EXPECT_GT(j["results"][0]["workspace"]["x"]["position"].get<double>(), 0.05);
  EXPECT_GT(j["results"][0]["workspace"]["pitch"]["position"].get<double>(), 0.1);
}

TEST(Eval, MpcFeelsCloserToTheCarThanTheClassicalWashoutOnTheThesisScenarios) {
  // The thesis' result [T §4.7]: lower felt-force error on f_x and f_y, more of the surge and
  // sway workspace, no violation; and (issue 10) a lower felt score. Roll is not compared: the
  // MPC's tilt is bounded jointly (the combined-tilt octagon) and its rate is felt by its canals.
  for (const std::string scenario : {"thesis-lane-change-brake", "thesis-accelerate-lane-change-brake"}) {
    const auto j = nlohmann::json::parse(
        run_eval({"--scenario", scenario, "--algorithm", "classical,mpc", "--json"}, "fidelity-" + scenario));
    const auto& classical = j["results"][0];
    const auto& mpc = j["results"][1];
    ASSERT_EQ(mpc["algorithm"], "mpc");
    for (const char* ch : {"f_x", "f_y"})
      EXPECT_LT(mpc["channels"][ch]["rmse"].get<double>(), classical["channels"][ch]["rmse"].get<double>())
          << scenario << " " << ch;
    EXPECT_LT(mpc["felt_score"].get<double>(), classical["felt_score"].get<double>()) << scenario;
    for (const char* dof : {"x", "y"})
      EXPECT_GT(mpc["workspace"][dof]["position"].get<double>(), classical["workspace"][dof]["position"].get<double>())
          << scenario << " " << dof;
    EXPECT_EQ(mpc["violations"], 0);
    EXPECT_EQ(mpc["limiter_active_samples"], 0);
  }
}

TEST(Eval, DumpQpWritesEverySolvedQpAsJsonLines) {
  const std::string dump = temp_path("qp.jsonl");
  run_eval({"--scenario", "thesis-lane-change-brake", "--algorithm", "mpc", "--dump-qp", dump}, "dump");
  std::ifstream in(dump);
  std::string line;
  int lines = 0;
  while (std::getline(in, line)) {
    const auto q = nlohmann::json::parse(line);
    const int n = q["n"], m = q["m"];
    ASSERT_EQ(q["H"].size(), static_cast<std::size_t>(n * n));
    ASSERT_EQ(q["A"].size(), static_cast<std::size_t>(m * n));
    ASSERT_EQ(q["f"].size(), static_cast<std::size_t>(n));
    ASSERT_EQ(q["lbA"].size(), static_cast<std::size_t>(m));
    ASSERT_EQ(q["x"].size(), static_cast<std::size_t>(n));
    ASSERT_EQ(q["status"], "solved");
    // The solution satisfies its own constraints.
    for (int r = 0; r < m; ++r) {
      double ax = 0.0;
      for (int c = 0; c < n; ++c) ax += q["A"][r * n + c].get<double>() * q["x"][c].get<double>();
      ASSERT_GE(ax, q["lbA"][r].get<double>() - 1e-6);
      ASSERT_LE(ax, q["ubA"][r].get<double>() + 1e-6);
    }
    for (int c = 0; c < n; ++c) {
      ASSERT_GE(q["x"][c].get<double>(), q["lb"][c].get<double>() - 1e-9);
      ASSERT_LE(q["x"][c].get<double>(), q["ub"][c].get<double>() + 1e-9);
    }
    ++lines;
  }
  EXPECT_EQ(lines, 501);  // samples t = 0 … 10 s at 100 Hz: an MPC step every 2nd (Ts 0.02 s), the first at t = 0
}

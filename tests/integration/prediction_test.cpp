// The simulator's preview through the real binaries (docs/design/prediction.md): `otolith sim
// --preview` publishes VehiclePreview next to VehicleState, `otolith serve` runs the MPC on it. A
// preview that lies (a future that passes the consistency check and is wrong, or one that stops
// coming mid-brake) never takes a command out of the platform's limits or makes it jump; the session
// rows say which predictor the reference followed.
#include <gtest/gtest.h>

#include <signal.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "controllers/platform/workspace.hpp"
#include "dds_harness.hpp"

using namespace otolith;
using namespace otolith::testing;
using cueing::CueingMode;

namespace {

struct DriveRun {
  std::vector<ReceivedCommand> commands;
  std::map<std::string, int> rows_by_predictor;  // session rows in ACTIVE, by the predictor column
  std::vector<std::string> predictor_sequence;   // the predictor of each ACTIVE row, in order
  double session_felt_score = -1.0;              // the closed session's metrics (its .json sidecar)
  std::string config;
  std::string log;
};

// serve (the MPC) and `sim --scenario step-brake --preview 2 [--preview-fault F]` on `domain`.
DriveRun drive_with_preview(int domain, const std::string& fault) {
  DriveRun run;
  const std::string sessions = temp_path("sessions-" + std::to_string(domain));
  std::filesystem::remove_all(sessions);
  const std::string config = test_config(domain,
                                         "algorithm: mpc\nengage:\n  engage_time_s: 0.3\nhttp:\n  listen: \"\"\n"
                                         "  sessions_dir: " +
                                             sessions + "\n");
  Observer observer(domain);
  ChildProcess server(OTOLITH_BINARY, serve_args(config), temp_path("serve" + std::to_string(domain) + ".log"));
  EXPECT_TRUE(wait_until([&] { return !observer.commands().empty(); }, 20.0)) << server.log();
  std::vector<std::string> args = {"sim", "--scenario", "step-brake", "--preview", "2", "--config", config};
  if (!fault.empty()) args.insert(args.end(), {"--preview-fault", fault});
  ChildProcess sim(OTOLITH_BINARY, args, temp_path("sim" + std::to_string(domain) + ".log"));
  EXPECT_EQ(sim.wait(60.0), 0) << sim.log();
  // The input goes stale: the server parks; then it is stopped.
  EXPECT_TRUE(wait_until(
      [&] {
        const auto c = observer.commands();
        return !c.empty() && c.back().message.mode == CueingMode::kParked;
      },
      15.0))
      << server.log();
  server.signal(SIGTERM);
  EXPECT_EQ(server.wait(30.0), 0) << server.log();
  run.commands = observer.commands();
  run.log = server.log();
  run.config = config;

  // The session's CSV: the mode and predictor columns.
  for (const auto& entry : std::filesystem::directory_iterator(sessions)) {
    if (entry.path().extension() == ".json") {
      std::ifstream in(entry.path());
      const nlohmann::json sidecar = nlohmann::json::parse(in, nullptr, false);
      if (sidecar.is_object() && sidecar.contains("metrics") && sidecar["metrics"]["felt_score"].is_number())
        run.session_felt_score = sidecar["metrics"]["felt_score"].get<double>();
    }
    if (entry.path().extension() != ".csv") continue;
    std::ifstream in(entry.path());
    std::string header;
    std::getline(in, header);
    std::vector<std::string> names;
    {
      std::stringstream h(header);
      for (std::string n; std::getline(h, n, ',');) names.push_back(n);
    }
    const auto column = [&](const std::string& name) {
      return static_cast<std::size_t>(std::find(names.begin(), names.end(), name) - names.begin());
    };
    const std::size_t mode = column("mode"), predictor = column("predictor");
    EXPECT_LT(predictor, names.size()) << header;
    for (std::string line; std::getline(in, line);) {
      std::vector<std::string> f;
      std::stringstream l(line);
      for (std::string v; std::getline(l, v, ',');) f.push_back(v);
      if (f.size() != names.size() || f[mode] != "ACTIVE") continue;
      ++run.rows_by_predictor[f[predictor]];
      if (run.predictor_sequence.empty() || run.predictor_sequence.back() != f[predictor])
        run.predictor_sequence.push_back(f[predictor]);
    }
  }
  return run;
}

// Every command within the limits, its velocity changing by no more than the limits' acceleration
// allows over the ticks between two received commands, and, while ACTIVE, its acceleration by no
// more than the MPC's move bound allows (Δu ≤ 40 m/s³·Ts per move, ramped over 3 ticks at 100 Hz):
// nothing jumps.
void expect_within_limits_and_smooth(const DriveRun& run) {
  const auto limits = platform::chalmers_workspace();
  ASSERT_GT(run.commands.size(), 500u) << run.log;
  bool active = false;
  double largest_jerk = 0.0;
  for (std::size_t i = 1; i < run.commands.size(); ++i) {
    const auto& a = run.commands[i - 1].message;
    const auto& b = run.commands[i].message;
    ASSERT_FALSE(platform::check(b.state, limits).has_value()) << i;
    ASSERT_NE(b.mode, CueingMode::kFault) << run.log;
    active = active || b.mode == CueingMode::kActive;
    const double gap = static_cast<double>(b.sequence_number - a.sequence_number);
    for (int d = 0; d < 6; ++d)
      ASSERT_LE(std::abs(b.state.velocity(d) - a.state.velocity(d)),
                limits.dof[static_cast<std::size_t>(d)].acceleration * 0.01 * gap * (1 + 1e-9))
          << "dof " << d << " at command " << i;
    if (a.mode == CueingMode::kActive && b.mode == CueingMode::kActive)
      largest_jerk = std::max(
          largest_jerk,
          (b.state.acceleration.head<3>() - a.state.acceleration.head<3>()).cwiseAbs().maxCoeff() / (0.01 * gap));
  }
  EXPECT_TRUE(active) << run.log;
  EXPECT_LE(largest_jerk, 40.0 * 0.05 / (3 * 0.01) + 1e-6);
  // Back at neutral when the drive ended.
  EXPECT_EQ(run.commands.back().message.state.pose.norm(), 0.0);
}

}  // namespace

TEST(PreviewTopic, AFutureThatPassesTheChecksAndIsWrongNeverTakesTheCommandOutOfItsLimits) {
  // GIVEN a simulator whose preview is, from the start, the future 0.4 s later than the true one: its
  // first point agrees with the present while cruising (it is used), and it brakes 0.4 s early
  DriveRun run = drive_with_preview(191, "0:shift=0.4");
  // THEN the MPC follows it, and every command is within the limits and smooth
  EXPECT_GT(run.rows_by_predictor["preview"], 100) << run.log;
  expect_within_limits_and_smooth(run);
}

TEST(PreviewTopic, APreviewThatStopsComingMidBrakeBlendsToTheModelWithoutAJump) {
  // GIVEN the drive's true 2 s preview, which stops coming 1.5 s in (mid-brake: 1.0 s to ~4.5 s)
  DriveRun run = drive_with_preview(192, "1.5:stop");
  // THEN the reference follows the preview, then the model (with the pedals: DriverInput comes on),
  // and never the preview again; no command leaves its limits or jumps
  ASSERT_GE(run.predictor_sequence.size(), 2u) << run.log;
  EXPECT_EQ(run.predictor_sequence.front(), "preview");
  EXPECT_EQ(std::count(run.predictor_sequence.begin(), run.predictor_sequence.end(), "preview"), 1);
  EXPECT_EQ(run.predictor_sequence[1], "pedals");
  EXPECT_GT(run.rows_by_predictor["preview"], 50);
  expect_within_limits_and_smooth(run);
}

TEST(PreviewTopic, ALiveSessionScoresWithinFivePercentOfEvalOnTheSameDrive) {
  // GIVEN the drive's true 2 s preview over DDS (sim at its default 1 kHz, the server at 100 Hz),
  // the session recorded from engage to park and closed with its metrics
  DriveRun run = drive_with_preview(189, "");
  ASSERT_GT(run.session_felt_score, 0.0) << run.log;
  EXPECT_GT(run.rows_by_predictor["preview"], 300) << run.log;
  EXPECT_EQ(run.predictor_sequence, std::vector<std::string>{"preview"}) << run.log;
  // WHEN eval runs the same drive with the same configuration and the same preview through its own
  // path (no DDS, no clock: the engine ticked by the drive's samples)
  const std::string out = temp_path("eval189.log");
  ChildProcess eval(
      OTOLITH_BINARY,
      {"eval", "--config", run.config, "--scenario", "step-brake", "--preview", "2", "--algorithm", "mpc", "--json"},
      out);
  ASSERT_EQ(eval.wait(120.0), 0) << eval.log();
  std::ifstream in(out + ".out");
  const nlohmann::json result = nlohmann::json::parse(in, nullptr, false);
  ASSERT_TRUE(result.is_object()) << eval.log();
  const double offline = result["results"][0]["felt_score"].get<double>();
  EXPECT_EQ(result["results"][0]["predictor"], "preview");
  // THEN the live session feels within 5 % of eval's score (issue 29; measured 0.99 on this drive)
  EXPECT_NEAR(run.session_felt_score / offline, 1.0, 0.05)
      << run.session_felt_score << " live, " << offline << " in eval";
}

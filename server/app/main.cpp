// otolith: the motion-cueing server and its tools (interfaces.md §2).
#include <algorithm>
#include <atomic>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <string>
#include <thread>
#include <sys/mman.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <vector>

#include "controllers/algorithm/motion_cueing_algorithm.hpp"
#include "controllers/core/text_input.hpp"
#include "controllers/vehicle/motion_csv.hpp"
#include "controllers/kinematics/reach.hpp"
#include "controllers/vehicle/scenarios.hpp"
#include "server/app/command_line.hpp"
#include "server/app/config_reload.hpp"
#include "server/app/cueing_server.hpp"
#include "server/app/session_mcap.hpp"
#include "server/app/vehicle_feed.hpp"
#include "server/bridge/bridge_command.hpp"
#include "server/drive/drive_command.hpp"
#include "server/config/server_config.hpp"
#include "server/eval/eval_command.hpp"
#include "server/eval/eval_inputs.hpp"
#include "server/tune/tune_command.hpp"
#include "server/http/http_server.hpp"

#include <systemd/sd-daemon.h>

#ifndef OTOLITH_SOURCE_CONFIG
#define OTOLITH_SOURCE_CONFIG "config/otolith.yaml"
#endif

namespace otolith::server {
namespace {

constexpr int kUsageExit = 2;

std::string default_config_path() {
  // Installed layout first (<prefix>/bin/otolith → <prefix>/etc/otolith/otolith.yaml), then the
  // source tree the binary was built from.
  std::error_code ec;
  const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const auto installed = exe.parent_path().parent_path() / "etc" / "otolith" / "otolith.yaml";
    if (std::filesystem::exists(installed)) return installed.string();
  }
  if (std::filesystem::exists("/etc/otolith/otolith.yaml")) return "/etc/otolith/otolith.yaml";
  return OTOLITH_SOURCE_CONFIG;
}

ServerConfig load_config_or_exit(const ParsedOptions& options) {
  return load_config(options.get("--config", default_config_path()));
}

sigset_t block_termination_signals() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  sigaddset(&set, SIGHUP);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);  // every thread started later inherits the mask
  return set;
}

DdsEndpointSettings dds_settings(const ServerConfig& c, const std::string& name) {
  DdsEndpointSettings s;
  s.domain = c.dds.domain;
  s.profile_file = c.dds.profile_file;
  s.profile = c.dds.profile;
  s.participant_name = name;
  return s;
}

int serve(const std::vector<std::string>& args) {
  const std::vector<OptionSpec> specs = {
      {"--config", true, "configuration file (default: " + default_config_path() + ")"},
      {"--demo", true, "also run the built-in vehicle simulator on SCENARIO, looping"},
      {"--http", true, "HOST:PORT of the dashboard and HTTP API (default from the config)"},
      {"--domain", true, "DDS domain id (overrides dds.domain)"},
      {"--help", false, "this text"}};
  const ParsedOptions o = parse_options("serve", args, specs);
  if (o.has("--help")) {
    std::cout << usage_text("otolith serve [--config FILE] [--demo SCENARIO] [--http HOST:PORT] [--domain N]", specs)
              << "\nRuns the cueing server: subscribes to VehicleState, runs the configured algorithm at\n"
                 "the loop rate and publishes PlatformCommand. SIGINT/SIGTERM park and exit 0.\n";
    return 0;
  }
  ServerConfig config = load_config_or_exit(o);
  if (o.has("--domain")) config.dds.domain = static_cast<int>(number_option("serve", o, "--domain", 0, 0, 232));
  if (o.has("--http")) {
    ListenAddress address;
    if (const std::string why = parse_listen_address(o.get("--http"), address); !why.empty())
      throw UsageError("otolith serve: --http " + o.get("--http") + ": " + why);
    config.http.listen = o.get("--http");
  }
  std::vector<VehicleSample> demo_motion;
  if (o.has("--demo")) {
    // The demo vehicle publishes VehicleState, which a ROS-fed server does not read.
    if (config.dds.input != InputSource::kOtolith)
      throw UsageError("otolith serve: --demo needs dds.input: otolith (the configuration says " +
                       std::string(input_source_name(config.dds.input)) + ")");
    check_scenario("serve", o.get("--demo"));
    demo_motion = load_vehicle_motion(o.get("--demo"), "", 1000.0);
  }

  const sigset_t signals = block_termination_signals();
  if (config.loop.lock_memory && mlockall(MCL_CURRENT | MCL_FUTURE) != 0)
    std::fprintf(stderr, "otolith: warning: loop.lock_memory: mlockall failed (%s); running unlocked\n",
                 std::strerror(errno));
  std::signal(SIGXFSZ, SIG_IGN);  // a file-size limit fails a session's write (EFBIG), never the server
  CueingServer server(config);  // checks http.sessions_dir (ConfigError: exit 2) before DDS starts
  // Declared before the HTTP server, which may still run a posted reload while it stops.
  ConfigReloader reloader(server, read_text_file(config.source_file));
  std::atomic<bool> reload_wanted{false}, reload_running{false};
  // Everything that can fail at start-up (the HTTP port busy, a bad address) is found before DDS
  // starts and before the platform can move: one line, exit 2.
  std::unique_ptr<HttpServer> http;
  if (!config.http.listen.empty()) {
    try {
      http = std::make_unique<HttpServer>(server, config.http.listen);
    } catch (const std::exception& e) {
      throw UsageError(std::string("otolith serve: ") + e.what());
    }
  }
  server.start();
  const std::string input_topic =
      config.dds.input == InputSource::kRos2Imu
          ? ros2_dds_topic(config.dds.ros2.imu_topic) + " (sensor_msgs/msg/Imu" +
                (config.dds.ros2.odometry_topic.empty()
                     ? std::string(")")
                     : " + " + ros2_dds_topic(config.dds.ros2.odometry_topic) + " nav_msgs/msg/Odometry)")
          : config.dds.vehicle_state_topic;
  std::fprintf(stderr, "otolith: serving on DDS domain %d (%s -> %s), config %s\n", config.dds.domain,
               input_topic.c_str(), config.dds.platform_command_topic.c_str(), config.source_file.c_str());
  if (config.dds.ros2.publish)
    std::fprintf(stderr, "otolith: ROS 2 outputs %s, %s, %s (frame %s)\n",
                 ros2_dds_topic(config.dds.ros2.pose_topic).c_str(), ros2_dds_topic(config.dds.ros2.twist_topic).c_str(),
                 ros2_dds_topic(config.dds.ros2.joint_state_topic).c_str(), config.dds.ros2.frame_id.c_str());

  std::atomic<bool> stop_demo{false};
  std::unique_ptr<DdsParticipant> demo_participant;
  std::thread demo;
  // Whatever ends this scope, the demo vehicle's thread is stopped and joined (a joinable thread
  // destroyed during unwinding would terminate the process with the platform off neutral).
  struct JoinOnExit {
    std::atomic<bool>& stop;
    std::thread& thread;
    ~JoinOnExit() {
      stop = true;
      if (thread.joinable()) thread.join();
    }
  } join_demo{stop_demo, demo};
  if (!demo_motion.empty()) {
    demo_participant = std::make_unique<DdsParticipant>(dds_settings(config, "otolith-demo-vehicle"));
    demo_participant->advertise_vehicle_state(config.dds.vehicle_state_topic);
    std::fprintf(stderr, "otolith: demo vehicle '%s' publishing at 1000 Hz, looping\n", o.get("--demo").c_str());
    demo = std::thread([&] {
      VehicleFeedOptions feed;
      feed.loop = true;
      run_vehicle_feed(*demo_participant, demo_motion, feed, stop_demo);
    });
  }

  if (http) {
    http->start();
    std::fprintf(stderr, "otolith: dashboard and API on http://%s/\n", config.http.listen.c_str());
  }
  sd_notify(0, "READY=1");

  // SIGHUPs coalesce into one pending reload, run on the HTTP thread; a reload deferred because a
  // switch is blending is retried at the next wake-up.
  auto post_reload = [&] {
    if (!http || !reload_wanted.load() || reload_running.exchange(true)) return;
    reload_wanted = false;
    http->post([&] {
      const ConfigReloader::Result r = reloader.reload();
      if (r.outcome == ConfigReloader::Result::Outcome::kBusy) reload_wanted = true;
      std::fprintf(stderr, "otolith: SIGHUP: %s\n", r.describe().c_str());
      if (r.outcome != ConfigReloader::Result::Outcome::kBusy) sd_notify(0, "READY=1");
      reload_running = false;
    });
  };

  // Signals, and the systemd watchdog: pinged only while the control loop keeps ticking.
  std::uint64_t watchdog_usec = 0;
  const bool watchdog = sd_watchdog_enabled(0, &watchdog_usec) > 0;
  const long wait_ns = std::min(watchdog ? static_cast<long>(watchdog_usec * 1000 / 3) : 500'000'000L, 500'000'000L);
  std::uint64_t last_ticks = 0;
  int exit_status = 0;
  while (true) {
    timespec timeout{wait_ns / 1'000'000'000L, wait_ns % 1'000'000'000L};
    const int sig = sigtimedwait(&signals, nullptr, &timeout);
    if (sig < 0) {
      const std::uint64_t ticks = server.counters().ticks.load();
      if (watchdog && ticks != last_ticks) sd_notify(0, "WATCHDOG=1");
      last_ticks = ticks;
      if (http && http->failed()) server.report_failure("the HTTP thread");
      if (const char* failed = server.failure()) {
        std::fprintf(stderr, "otolith: %s failed: parking, then exiting with status 1\n", failed);
        exit_status = 1;
        break;
      }
      post_reload();
      continue;
    }
    if (sig == SIGHUP) {
      if (!http) {
        std::fprintf(stderr, "otolith: SIGHUP: reload needs the HTTP thread (http.listen is empty); ignored\n");
        continue;
      }
      if (!reload_wanted.exchange(true)) sd_notify(0, "RELOADING=1");
      post_reload();
      continue;
    }
    std::fprintf(stderr, "otolith: %s received: parking\n", sig == SIGINT ? "SIGINT" : "SIGTERM");
    break;
  }
  sd_notify(0, "STOPPING=1");
  stop_demo = true;  // the vehicle stops; the server parks on the operator's request, not on staleness
  server.request_shutdown();
  server.wait();
  if (http) {
    const auto st = http->stream_statistics();
    std::fprintf(stderr, "otolith: stream: %llu frames sent, %llu dropped for slow clients, frame build median %.1f us\n",
                 st.frames, st.dropped, st.frame_build_us_median);
    http->stop();
  }
  const auto& p = server.period_histogram();
  const auto& st = server.step_histogram();
  std::fprintf(stderr,
               "otolith: parked and stopped after %llu ticks; period p50 %.0f us p99 %.0f us max %.0f us; "
               "step p50 %.0f us p99 %.0f us; rejected %llu samples, %llu stale sequence numbers\n",
               static_cast<unsigned long long>(server.counters().ticks.load()), p.quantile(0.5),
               p.quantile(0.99), p.max(), st.quantile(0.5), st.quantile(0.99),
               static_cast<unsigned long long>(server.counters().rejected_samples.load()),
               static_cast<unsigned long long>(server.counters().stale_sequence.load()));
  return exit_status;
}

int sim(const std::vector<std::string>& args) {
  const std::vector<OptionSpec> specs = {
      {"--scenario", true, "built-in scenario (see otolith scenarios)"},
      {"--csv", true, "recorded vehicle motion (interfaces.md §3)"},
      {"--mcap", true, "a recorded session's MCAP (GET /api/sessions/ID/session.mcap, eval --mcap-out): its /vehicle_input channel"},
      {"--rate", true, "publication rate [Hz] (default 1000)"},
      {"--loop", false, "start again at the end, forever"},
      {"--domain", true, "DDS domain id (overrides the config's)"},
      {"--config", true, "configuration file for the DDS profile and topics"},
      {"--help", false, "this text"}};
  const ParsedOptions o = parse_options("sim", args, specs);
  if (o.has("--help")) {
    std::cout << usage_text("otolith sim (--scenario NAME | --csv FILE | --mcap FILE) [--rate HZ] [--loop] [--domain N]", specs)
              << "\nPublishes VehicleState over DDS; stamp_ns is this host's CLOCK_MONOTONIC.\n";
    return 0;
  }
  if (int{o.has("--scenario")} + int{o.has("--csv")} + int{o.has("--mcap")} != 1)
    throw UsageError("otolith sim: give exactly one of --scenario NAME, --csv FILE or --mcap FILE");
  if (o.has("--scenario")) check_scenario("sim", o.get("--scenario"));
  const double rate = number_option("sim", o, "--rate", 1000.0, 1.0, 10000.0);
  ServerConfig config = load_config_or_exit(o);
  if (o.has("--domain")) config.dds.domain = static_cast<int>(number_option("sim", o, "--domain", 0, 0, 232));
  std::vector<otolith::VehicleSample> motion;
  if (o.has("--mcap")) {
    try {
      motion = load_vehicle_input_mcap(o.get("--mcap"), rate);
    } catch (const std::runtime_error& e) {
      throw UsageError(std::string("otolith sim: ") + e.what());
    }
  } else {
    motion = load_vehicle_motion(o.get("--scenario"), o.get("--csv"), rate);
  }

  const sigset_t signals = block_termination_signals();
  DdsParticipant participant(dds_settings(config, "otolith-sim"));
  participant.advertise_vehicle_state(config.dds.vehicle_state_topic);
  std::atomic<bool> stop{false};
  std::atomic<bool> finished{false};
  std::thread feed([&] {
    VehicleFeedOptions f;
    f.rate_hz = rate;
    f.loop = o.has("--loop");
    run_vehicle_feed(participant, motion, f, stop);
    finished = true;
    kill(getpid(), SIGTERM);  // wake the signal wait below
  });
  int sig = 0;
  while (sigwait(&signals, &sig) == 0 && sig == SIGHUP) {
  }
  stop = true;
  feed.join();
  std::fprintf(stderr, "otolith sim: %s after %zu samples per pass\n", finished ? "done" : "stopped",
               motion.size());
  return 0;
}

int scenarios(const std::vector<std::string>& args) {
  const ParsedOptions o = parse_options("scenarios", args, {{"--help", false, "this text"}});
  if (o.has("--help")) {
    std::cout << "usage: otolith scenarios\n\nLists the built-in scenarios.\n";
    return 0;
  }
  for (const auto& s : vehicle::builtin_scenarios())
    std::printf("%-38s %5.0f s  %s\n", s.name.c_str(), s.duration_s, s.description.c_str());
  return 0;
}

int algorithms(const std::vector<std::string>& args) {
  const ParsedOptions o = parse_options("algorithms", args, {{"--help", false, "this text"}});
  if (o.has("--help")) {
    std::cout << "usage: otolith algorithms\n\nLists the motion-cueing algorithms.\n";
    return 0;
  }
  for (const auto& n : cueing::algorithm_names())
    std::printf("%-12s %s\n", n.c_str(), std::string(cueing::algorithm_description(n)).c_str());
  return 0;
}

int kinematics_report(const std::vector<std::string>& args) {
  const std::vector<OptionSpec> specs = {
      {"--config", true, "configuration file (default: " + default_config_path() + ")"},
      {"--help", false, "this text"}};
  const ParsedOptions o = parse_options("kinematics", args, specs);
  if (o.has("--help")) {
    std::cout << usage_text("otolith kinematics [--config FILE]", specs)
              << "\nPrints the hexapod of platform.kinematics, its single-DOF reach next to the box of\n"
                 "platform.limits, and the box's tightest corner.\n";
    return 0;
  }
  const ServerConfig c = load_config_or_exit(o);
  const kinematics::HexapodGeometry& g = c.context.hexapod;
  const platform::WorkspaceLimits& box = c.context.limits;
  constexpr double kDeg = 180.0 / 3.14159265358979323846;
  std::printf("configuration: %s\nworkspace: %s\n\n", c.source_file.c_str(),
              platform::workspace_mode_name(c.context.workspace));
  std::printf("leg  base joint [m]              platform joint [m]          neutral length [m]\n");
  const kinematics::Vec6 neutral = kinematics::leg_lengths(g, kinematics::Vec6::Zero());
  for (std::size_t i = 0; i < kinematics::kLegCount; ++i) {
    const Vec3& b = g.base_joints_m[i];
    const Vec3& p = g.platform_joints_m[i];
    std::printf("%-4zu (%6.3f, %6.3f, %6.3f)    (%6.3f, %6.3f, %6.3f)    %.4f\n", i + 1, b.x(), b.y(), b.z(),
                p.x(), p.y(), p.z(), neutral(static_cast<Eigen::Index>(i)));
  }
  const kinematics::ActuatorLimits& a = g.actuator;
  std::printf("base to platform [m]: (%.3f, %.3f, %.3f)\n", g.base_to_platform_m.x(), g.base_to_platform_m.y(),
              g.base_to_platform_m.z());
  std::printf("actuator: length %.4f .. %.4f m (stroke %.4f m), speed %.3f m/s, acceleration %.3f m/s^2\n",
              a.min_length_m, a.max_length_m, a.max_length_m - a.min_length_m, a.velocity_m_s, a.acceleration_m_s2);
  std::printf("Jacobian condition at neutral: %.2f\n\n", kinematics::jacobian_condition(g, kinematics::Vec6::Zero()));
  std::printf("single-DOF reach (others at neutral; until a leg meets its stroke) vs the box:\n");
  std::printf("dof    reach -        reach +        box -          box +\n");
  for (std::size_t d = 0; d < kDofCount; ++d) {
    const bool rot = d >= 3;
    const double scale = rot ? kDeg : 1.0;
    const char* unit = rot ? "deg" : "m";
    const double cap = rot ? 1.5 : 3.0;
    const double lo = kinematics::single_dof_reach(g, static_cast<Dof>(d), -1, cap);
    const double hi = kinematics::single_dof_reach(g, static_cast<Dof>(d), +1, cap);
    std::printf("%-6s %8.3f %-4s  %8.3f %-4s  %8.3f %-4s  %8.3f %-4s%s\n", kDofNames[d], -lo * scale, unit,
                hi * scale, unit, box.dof[d].position_min * scale, unit, box.dof[d].position_max * scale, unit,
                (lo >= cap || hi >= cap) ? "  (reach capped at the search limit)" : "");
  }
  const kinematics::CornerReport corner = kinematics::tightest_corner(g, box);
  std::printf("\nbox's tightest corner (of 64): x %.3f y %.3f z %.3f m, roll %.1f pitch %.1f yaw %.1f deg\n",
              corner.pose(0), corner.pose(1), corner.pose(2), corner.pose(3) * kDeg, corner.pose(4) * kDeg,
              corner.pose(5) * kDeg);
  std::printf("  leg %zu, %.2f %% of the stroke from its %s end%s\n", corner.margin.leg + 1,
              100.0 * corner.margin.fraction, corner.margin.at_max ? "extended" : "retracted",
              corner.margin.fraction < 0 ? " (OUTSIDE: the box is not inside the legs' reach)" : "");
  const kinematics::RateNeed need = kinematics::box_rate_need(g, box);
  std::printf("box rates mapped to the legs (worst corner): speed %.3f m/s, acceleration %.3f m/s^2 (limits %.3f, %.3f)\n",
              need.velocity_m_s, need.acceleration_m_s2, a.velocity_m_s, a.acceleration_m_s2);
  return 0;
}

void print_usage(std::FILE* to) {
  std::fprintf(to,
               "usage: otolith COMMAND [OPTIONS]\n\n"
               "commands:\n"
               "  serve        the motion-cueing server (DDS in, DDS out)\n"
               "  sim          publish VehicleState from a scenario, a recorded CSV or a session's MCAP\n"
               "  bridge       a game's UDP motion telemetry (BeamNG.drive, Forza) in, VehicleState out\n"
               "  drive        the platform command out to a motion controller (Motion4Sim, SimTools/Mover\n"
               "               output strings, ODrive) over a serial port or UDP, with its own safety\n"
               "  eval         offline: run algorithms on a scenario or CSV and score what is felt\n"
               "  tune         offline: optimise an algorithm's parameters for the lowest felt score\n"
               "  scenarios    list the built-in scenarios\n"
               "  algorithms   list the motion-cueing algorithms\n"
               "  kinematics   the hexapod's geometry, its single-DOF reach and the box's tightest corner\n\n"
               "otolith COMMAND --help describes each.\n");
}

}  // namespace
}  // namespace otolith::server

int main(int argc, char** argv) {
  using namespace otolith::server;
  if (argc < 2) {
    print_usage(stderr);
    return kUsageExit;
  }
  const std::string command = argv[1];
  const std::vector<std::string> args(argv + 2, argv + argc);
  try {
    if (command == "serve") return serve(args);
    if (command == "sim") return sim(args);
    if (command == "eval") return run_eval(args, default_config_path());
    if (command == "tune") return run_tune(args, default_config_path());
    if (command == "bridge") return run_bridge(args, default_config_path());
    if (command == "drive") return run_drive(args, default_config_path());
    if (command == "scenarios") return scenarios(args);
    if (command == "algorithms") return algorithms(args);
    if (command == "kinematics") return kinematics_report(args);
    if (command == "--help" || command == "-h" || command == "help") {
      print_usage(stdout);
      return 0;
    }
    std::fprintf(stderr, "otolith: unknown command '%s' (see otolith --help)\n", otolith::printable(command).c_str());
    return kUsageExit;
  } catch (const UsageError& e) {  // every line that can echo user input is printed escaped
    std::fprintf(stderr, "%s\n", otolith::printable(e.what()).c_str());
  } catch (const ConfigError& e) {
    std::fprintf(stderr, "otolith %s: configuration error: %s\n", otolith::printable(command).c_str(), e.what());
  } catch (const otolith::vehicle::MotionCsvError& e) {
    std::fprintf(stderr, "otolith %s: %s\n", otolith::printable(command).c_str(), e.what());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "otolith %s: %s\n", otolith::printable(command).c_str(), otolith::printable(e.what()).c_str());
    return 1;
  }
  return kUsageExit;
}

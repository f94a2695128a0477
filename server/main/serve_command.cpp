#include "server/main/serve_command.hpp"

#include <sys/mman.h>
#include <systemd/sd-daemon.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <memory>
#include <thread>

#include "server/cli/command_line.hpp"
#include "server/cli/signals.hpp"
#include "server/config/server_config.hpp"
#include "server/eval/eval_inputs.hpp"
#include "server/http/http_server.hpp"
#include "server/inputs/motion_source.hpp"
#include "server/inputs/route_laps.hpp"
#include "server/inputs/vehicle_feed.hpp"
#include "server/serve/config_reload.hpp"
#include "server/serve/cueing_server.hpp"

namespace otolith::server {

int run_serve(const std::vector<std::string>& args, const std::string& default_config) {
  const std::vector<OptionSpec> specs = {
      {"--config", true, "configuration file (default: " + default_config + ")"},
      {"--demo", true, "also run the built-in vehicle simulator on SCENARIO, looping"},
      {"--http", true, "HOST:PORT of the dashboard and HTTP API (default from the config)"},
      {"--domain", true, "DDS domain id (overrides dds.domain)"},
      {"--route", true,
       "earlier laps of the route being driven, for route memory: motion CSVs or session MCAPs, comma-separated "
       "(docs/guide/route-memory.md)"},
      {"--help", false, "this text"}};
  const ParsedOptions o = parse_options("serve", args, specs);
  if (o.has("--help")) {
    std::cout << usage_text(
                     "otolith serve [--config FILE] [--demo SCENARIO] [--http HOST:PORT] [--domain N] "
                     "[--route FILE[,FILE...]]",
                     specs)
              << "\nRuns the cueing server: subscribes to VehicleState, runs the configured algorithm at\n"
                 "the loop rate and publishes PlatformCommand. SIGINT/SIGTERM park and exit 0.\n";
    return 0;
  }
  ServerConfig config = load_config(o.get("--config", default_config));
  if (o.has("--domain")) config.dds.domain = static_cast<int>(number_option("serve", o, "--domain", 0, 0, 232));
  if (o.has("--http")) {
    ListenAddress address;
    if (const std::string why = parse_listen_address(o.get("--http"), address); !why.empty())
      throw UsageError("otolith serve: --http " + o.get("--http") + ": " + why);
    config.http.listen = o.get("--http");
  }
  if (o.has("--route")) {
    config.context.route = load_route_laps("serve", split_names("serve", "--route", o.get("--route")), config);
    std::fprintf(stderr, "otolith: route memory: %zu lap(s)\n", config.context.route->laps.size());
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
  CueingServer server(config);    // checks http.sessions_dir (ConfigError: exit 2) before DDS starts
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
                 ros2_dds_topic(config.dds.ros2.pose_topic).c_str(),
                 ros2_dds_topic(config.dds.ros2.twist_topic).c_str(),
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
    demo_participant = std::make_unique<DdsParticipant>(endpoint_settings(config.dds, "otolith-demo-vehicle"));
    demo_participant->advertise_vehicle_state(config.dds.vehicle_state_topic);
    demo_participant->advertise_driver_input(config.dds.driver_input_topic);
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
    std::fprintf(stderr,
                 "otolith: stream: %llu frames sent, %llu dropped for slow clients, frame build median %.1f us\n",
                 st.frames, st.dropped, st.frame_build_us_median);
    http->stop();
  }
  const auto& p = server.period_histogram();
  const auto& st = server.step_histogram();
  std::fprintf(stderr,
               "otolith: parked and stopped after %llu ticks; period p50 %.0f us p99 %.0f us max %.0f us; "
               "step p50 %.0f us p99 %.0f us; rejected %llu samples, %llu stale sequence numbers\n",
               static_cast<unsigned long long>(server.counters().ticks.load()), p.quantile(0.5), p.quantile(0.99),
               p.max(), st.quantile(0.5), st.quantile(0.99),
               static_cast<unsigned long long>(server.counters().rejected_samples.load()),
               static_cast<unsigned long long>(server.counters().stale_sequence.load()));
  return exit_status;
}

}  // namespace otolith::server

#include "server/inputs/sim_command.hpp"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <stdexcept>
#include <thread>

#include "server/cli/command_line.hpp"
#include "server/cli/signals.hpp"
#include "server/config/server_config.hpp"
#include "server/dds/dds_bridge.hpp"
#include "server/inputs/motion_source.hpp"
#include "server/inputs/route_laps.hpp"
#include "server/inputs/vehicle_feed.hpp"
#include "server/sessions/session_mcap.hpp"

namespace otolith::server {

int run_sim(const std::vector<std::string>& args, const std::string& default_config) {
  const std::vector<OptionSpec> specs = {
      {"--scenario", true, "built-in scenario (see otolith scenarios)"},
      {"--csv", true, "recorded vehicle motion (docs/reference/motion-csv.md)"},
      {"--mcap", true,
       "a recorded session's MCAP (GET /api/sessions/ID/session.mcap, eval --mcap-out): its /vehicle_input channel"},
      {"--rate", true, "publication rate [Hz] (default 1000)"},
      {"--loop", false, "start again at the end, forever"},
      {"--domain", true, "DDS domain id (overrides the config's)"},
      {"--preview", true,
       "also publish VehiclePreview: the drive's own future S seconds ahead (docs/guide/preview.md)"},
      {"--preview-rate", true, "VehiclePreview rate [Hz] (default: the publication rate, at most 100)"},
      {"--preview-fault", true,
       "for tests of a preview that lies: T:shift=S (from T s on, the future S s later) or T:stop (from T s on, none)"},
      {"--no-driver-input", false, "do not publish DriverInput (the pedals and steering wheel of a scenario)"},
      {"--config", true, "configuration file for the DDS profile and topics"},
      {"--help", false, "this text"}};
  const ParsedOptions o = parse_options("sim", args, specs);
  if (o.has("--help")) {
    std::cout << usage_text(
                     "otolith sim (--scenario NAME | --csv FILE | --mcap FILE) [--rate HZ] [--loop] [--domain N] "
                     "[--config FILE]\n"
                     "            [--preview S [--preview-rate HZ] [--preview-fault F]] [--no-driver-input]",
                     specs)
              << "\nPublishes VehicleState over DDS; stamp_ns is this host's CLOCK_MONOTONIC. With the driver's\n"
                 "inputs in the motion (the built-in scenarios; a CSV's throttle,brake,steering_wheel,\n"
                 "steering_wheel_rate columns) also DriverInput, and with --preview VehiclePreview.\n";
    return 0;
  }
  if (int{o.has("--scenario")} + int{o.has("--csv")} + int{o.has("--mcap")} != 1)
    throw UsageError("otolith sim: give exactly one of --scenario NAME, --csv FILE or --mcap FILE");
  if (o.has("--scenario")) check_scenario("sim", o.get("--scenario"));
  const double rate = number_option("sim", o, "--rate", 1000.0, 1.0, 10000.0);
  ServerConfig config = load_config(o.get("--config", default_config));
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
  DdsParticipant participant(endpoint_settings(config.dds, "otolith-sim"));
  participant.advertise_vehicle_state(config.dds.vehicle_state_topic);
  if (!o.has("--no-driver-input")) participant.advertise_driver_input(config.dds.driver_input_topic);
  VehicleFeedOptions f;
  f.rate_hz = rate;
  f.loop = o.has("--loop");
  if (o.has("--preview")) {
    f.preview_s = number_option("sim", o, "--preview", 0.0, 0.0, 60.0);
    f.preview_spacing_s = preview_spacing_s(f.preview_s);
    const double preview_rate = number_option("sim", o, "--preview-rate", std::min(rate, 100.0), 1.0, rate);
    f.preview_every = std::max(1, static_cast<int>(std::lround(rate / preview_rate)));
    participant.advertise_vehicle_preview(config.dds.vehicle_preview_topic);
  }
  if (o.has("--preview-fault")) {
    const std::string text = o.get("--preview-fault");
    const auto colon = text.find(':');
    char* end = nullptr;
    const double from = std::strtod(text.c_str(), &end);
    const std::string what = colon == std::string::npos ? "" : text.substr(colon + 1);
    if (colon == std::string::npos || end != text.c_str() + colon || !(from >= 0.0) ||
        (what != "stop" && what.rfind("shift=", 0) != 0))
      throw UsageError("otolith sim: --preview-fault '" + text + "': expected T:shift=S or T:stop");
    f.preview_fault_from_s = from;
    f.preview_fault_stop = what == "stop";
    if (!f.preview_fault_stop) f.preview_fault_shift_s = std::strtod(what.c_str() + 6, nullptr);
  }
  std::atomic<bool> stop{false};
  std::atomic<bool> finished{false};
  std::thread feed([&] {
    run_vehicle_feed(participant, motion, f, stop);
    finished = true;
    kill(getpid(), SIGTERM);  // wake the signal wait below
  });
  int sig = 0;
  while (sigwait(&signals, &sig) == 0 && sig == SIGHUP) {
  }
  stop = true;
  feed.join();
  std::fprintf(stderr, "otolith sim: %s after %zu samples per pass\n", finished ? "done" : "stopped", motion.size());
  return 0;
}

}  // namespace otolith::server

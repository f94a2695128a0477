// otolith: the motion-cueing server and its tools (docs/reference/cli.md). The top of the server: each
// subcommand is one run_*() of the room that owns it; nothing below includes this file.
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "controllers/core/text_input.hpp"
#include "controllers/vehicle/motion_csv.hpp"
#include "server/cli/command_line.hpp"
#include "server/config/server_config.hpp"
#include "server/drive/drive_command.hpp"
#include "server/eval/eval_command.hpp"
#include "server/inputs/bridge/bridge_command.hpp"
#include "server/inputs/sim_command.hpp"
#include "server/main/info_commands.hpp"
#include "server/main/serve_command.hpp"
#include "server/tune/tune_command.hpp"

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
    if (command == "serve") return run_serve(args, default_config_path());
    if (command == "sim") return run_sim(args, default_config_path());
    if (command == "eval") return run_eval(args, default_config_path());
    if (command == "tune") return run_tune(args, default_config_path());
    if (command == "bridge") return run_bridge(args, default_config_path());
    if (command == "drive") return run_drive(args, default_config_path());
    if (command == "scenarios") return run_scenarios(args);
    if (command == "algorithms") return run_algorithms(args);
    if (command == "kinematics") return run_kinematics(args, default_config_path());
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

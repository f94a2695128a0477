// `otolith drive`'s configuration: the `drive:` section of the server's YAML (the same file, so the
// rig's kinematics, limits and DDS settings are the server's own), checked as a whole at start.
// Every error names the file, the line and the field (ConfigError) and nothing moves.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "server/config/server_config.hpp"
#include "server/drive/channels.hpp"
#include "server/drive/protocols.hpp"
#include "server/drive/safety.hpp"

namespace otolith::server::drive {

/// What the command line adds (it wins over the file).
struct DriveOverrides {
  Protocol protocol = Protocol::kMotion4SimDirect;
  std::vector<std::string> serial_devices;  ///< --serial DEV[,DEV…]
  std::vector<std::string> udp_targets;     ///< --udp HOST:PORT[,…]
  std::optional<int> baud;                  ///< --baud
  std::optional<double> rate_hz;            ///< --rate
};

struct OutputTarget {
  bool udp = false;
  std::string device;     ///< serial: the device path; udp: "HOST:PORT" as given
  ListenAddress address;  ///< udp
};

struct DriveConfig {
  std::string source_file;
  Protocol protocol = Protocol::kMotion4SimDirect;
  ChannelSpace space = ChannelSpace::kLegs;
  SafetySettings safety;  ///< limits from platform.kinematics (legs) or platform.limits (pose)
  Scaling scaling;
  double rate_hz = 100.0;
  /// At the server's rate: slew the frames' phase to `phase_offset_s` after the commands' arrival,
  /// so that each frame carries the command computed just before it (one frame per command).
  bool phase_lock = true;
  double phase_offset_s = 0.003;
  int baud = 115200;
  /// SCHED_FIFO priority of the output loop (the writers one below); 0 = normal scheduling.
  int realtime_priority = 0;
  std::vector<OutputTarget> outputs;
  /// For each output, the channels it carries (Motion4Sim and template: one output, every channel).
  std::vector<std::array<bool, kChannels>> output_channels;
  // template
  std::optional<TemplateFrame> frame;
  // odrive
  OdriveCommand odrive_command = OdriveCommand::kP;
  bool odrive_counts = false;  ///< counts (firmware 0.4) instead of turns
  bool odrive_checksum = true;
  std::array<std::array<int, 2>, kChannels> odrive_axes{};  ///< per leg: [output index, motor]
  bool home_from_controller = false;                        ///< odrive: ask each axis where it is ("f motor")
  /// odrive: per output, the board's serial number as its USB serial string and odrivetool print it
  /// (hex, upper case), checked against "r serial_number" before anything moves; empty: no check.
  std::vector<std::string> odrive_serial_numbers;
  /// Bytes of the largest frame per output (the serial line must carry rate × bytes × 10 bits).
  std::size_t max_frame_bytes = 0;
  /// What is allowed but unsafe on a rig, one line each, printed at start (e.g. a serial device
  /// by its kernel name, which another board may get after a replug or a reboot).
  std::vector<std::string> warnings;
};

/// Reads the `drive:` section of the file `server` was loaded from and checks it against the rig
/// (throws ConfigError).
DriveConfig load_drive_config(const ServerConfig& server, const DriveOverrides& overrides);
/// The same from the file's text (tests).
DriveConfig drive_config_from_string(const std::string& text, const std::string& source_name,
                                     const ServerConfig& server, const DriveOverrides& overrides);

/// The neutral leg lengths (exact inverse kinematics of the neutral pose), or zeros for the pose.
Values neutral_values(const ServerConfig& server, ChannelSpace space);

}  // namespace otolith::server::drive

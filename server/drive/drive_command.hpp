// `otolith drive`: the platform command in over DDS (ActuatorCommand, or PlatformCommand for a
// controller that takes a pose), a real motion controller's frames out over a serial port or UDP,
// at the controller's rate, through the safety state machine (server/drive/safety.hpp). A process
// of its own, like `otolith bridge`, so the server and its safety are unchanged. Its state goes out
// as DriveStatus (dds.topics.drive_status), which the server shows in /api/status.
//
// Threads: the DDS listener (command → triple buffer), the output loop (output_loop.hpp), one
// writer per port (output_writer.hpp), and the main thread, which waits for signals, prints the
// lines the others queue and publishes DriveStatus five times a second.
#pragma once

#include <string>
#include <vector>

namespace otolith::server {

/// Runs until SIGINT/SIGTERM (which park the legs first: the exit pose of drive.exit_to); returns
/// the exit status. Throws UsageError / ConfigError for bad arguments and files (exit 2 in main),
/// before anything is opened or sent.
int run_drive(const std::vector<std::string>& args, const std::string& default_config);

}  // namespace otolith::server

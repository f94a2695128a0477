#include "server/drive/drive_command.hpp"

#include <pthread.h>

#include <algorithm>
#include <charconv>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <memory>
#include <thread>

#include "controllers/core/text_input.hpp"
#include "controllers/kinematics/hexapod.hpp"
#include "server/cli/command_line.hpp"
#include "server/config/server_config.hpp"
#include "server/config/yaml_reader.hpp"
#include "server/dds/dds_bridge.hpp"
#include "server/drive/drive_config.hpp"
#include "server/drive/output_loop.hpp"
#include "server/drive/output_writer.hpp"
#include "server/drive/transport.hpp"
#include "server/realtime/clock.hpp"

namespace otolith::server {
namespace {

using namespace drive;

std::vector<std::string> split_list(const std::string& text) {
  std::vector<std::string> out;
  std::size_t at = 0;
  while (at <= text.size()) {
    const std::size_t comma = std::min(text.find(',', at), text.size());
    out.push_back(text.substr(at, comma - at));
    at = comma + 1;
  }
  return out;
}

template <std::size_t N>
void copy_text(std::array<char, N>& out, const std::string& text) {
  out.fill('\0');
  std::memcpy(out.data(), text.data(), std::min(text.size(), N - 1));
}

/// Sends `request` to an ODrive and hands each line it answers to `accept` (true: taken), up to
/// three times, waiting 300 ms for each answer; false when none was taken. A failed write throws
/// UsageError("otolith drive: CONTEXT: PORT: reason").
template <typename Accept>
bool ask_odrive(Transport& t, const std::string& request, const std::string& context, Accept&& accept) {
  for (int attempt = 0; attempt < 3; ++attempt) {
    t.discard_input();
    std::string error;
    if (t.write_all(reinterpret_cast<const std::uint8_t*>(request.data()), request.size(), 200, error) !=
        WriteResult::kOk)
      throw UsageError("otolith drive: " + context + ": " + t.name() + ": " + error);
    char line[128];
    const std::size_t n = t.read_line(line, sizeof line, 300);
    if (n > 0 && accept(line, n)) return true;
  }
  return false;
}

/// `drive.odrive.serial_numbers`: each output's board says which it is ("r serial_number", the
/// property read of the ASCII protocol; a decimal uint64) before anything is sent to move it, so
/// that boards swapped between outputs (and so legs) stop the drive at start.
void check_odrive_serial_numbers(const DriveConfig& c, std::vector<std::unique_ptr<OutputWriter>>& writers) {
  for (std::size_t k = 0; k < c.odrive_serial_numbers.size() && k < writers.size(); ++k) {
    Transport& t = writers[k]->transport();
    const std::string field = "drive.odrive.serial_numbers[" + std::to_string(k) + "]";
    std::string error;
    if (!t.is_open() && !t.open(error)) throw UsageError("otolith drive: " + field + ": " + error);
    std::string answer;
    const bool answered = ask_odrive(t, "r serial_number\n", field, [&](const char* line, std::size_t n) {
      while (n > 0 && (line[n - 1] == '\r' || line[n - 1] == '\n' || line[n - 1] == ' ')) --n;
      std::uint64_t value = 0;
      const auto parsed = std::from_chars(line, line + n, value);
      if (n == 0 || parsed.ec != std::errc() || parsed.ptr != line + n) return false;
      char hex[17];
      std::snprintf(hex, sizeof hex, "%llX", static_cast<unsigned long long>(value));
      answer = hex;
      return true;
    });
    if (!answered)
      throw UsageError("otolith drive: " + field + ": " + t.name() +
                       " did not answer \"r serial_number\" with a number: is it an ODrive?");
    if (answer != c.odrive_serial_numbers[k])
      throw UsageError("otolith drive: " + field + ": " + t.name() + " is the ODrive " + answer + ", not " +
                       c.odrive_serial_numbers[k] + ": the boards are swapped, or the wrong device is given");
    std::fprintf(stderr, "otolith drive: %s is the ODrive %s\n", t.name().c_str(), answer.c_str());
  }
}

/// `home: controller` (ODrive): each axis' position from its feedback ("f motor" → "pos vel").
void read_home_from_controllers(DriveConfig& c, std::vector<std::unique_ptr<OutputWriter>>& writers) {
  for (std::size_t k = 0; k < writers.size(); ++k) {
    Transport& t = writers[k]->transport();
    std::string error;
    if (!t.is_open() && !t.open(error)) throw UsageError("otolith drive: drive.home: controller: " + error);
  }
  for (std::size_t i = 0; i < kChannels; ++i) {
    Transport& t = writers[static_cast<std::size_t>(c.odrive_axes[i][0])]->transport();
    const int motor = c.odrive_axes[i][1];
    double position = 0.0, velocity = 0.0;
    const bool ok =
        ask_odrive(t, "f " + std::to_string(motor) + "\n", "drive.home: controller",
                   [&](const char* line, std::size_t n) { return parse_odrive_feedback(line, n, position, velocity); });
    if (!ok)
      throw UsageError("otolith drive: drive.home: controller: leg " + std::to_string(i + 1) + " (" + t.name() +
                       ", motor " + std::to_string(motor) + ") did not answer \"f " + std::to_string(motor) +
                       "\" with its position");
    const ChannelScaling& s = c.scaling[i];
    ChannelLimits& l = c.safety.limits[i];
    const double length = s.from_controller(position);
    if (!(position >= s.range_min && position <= s.range_max) || length < l.min - 1e-6 || length > l.max + 1e-6)
      throw UsageError("otolith drive: drive.home: controller: leg " + std::to_string(i + 1) + " reports " +
                       format_number(position) + " (" + format_number(length) +
                       " m), outside its range or the stroke: check drive.legs and the ODrive's homing");
    l.home = std::clamp(length, l.min, l.max);
    std::fprintf(stderr, "otolith drive: leg %zu is at %.6g (%.4f m) by its ODrive\n", i + 1, position, l.home);
  }
}

void print_lines(realtime::SpscQueue<DriveLogLine, 64>& queue) {
  DriveLogLine line;
  while (queue.pop(line)) std::fprintf(stderr, "%s\n", line.text.data());
}

}  // namespace

int run_drive(const std::vector<std::string>& args, const std::string& default_config) {
  const std::vector<OptionSpec> specs = {
      {"--protocol", true, "motion4sim-position, motion4sim-direct, template or odrive"},
      {"--serial", true, "serial device(s) to write to (odrive: DEV1,DEV2,… in drive.odrive.axes' output order)"},
      {"--udp", true, "HOST:PORT to send the frames to (odrive: several, comma-separated)"},
      {"--baud", true,
       "serial baud rate, 8N1 without flow control (default drive.baud: 250000 for motion4sim, else 115200)"},
      {"--config", true, "configuration file with the rig and the drive: section (default: " + default_config + ")"},
      {"--domain", true, "DDS domain id (overrides dds.domain)"},
      {"--rate", true, "frames per second (default drive.rate_hz, else loop.rate_hz)"},
      {"--help", false, "this text"}};
  const ParsedOptions o = parse_options("drive", args, specs);
  if (o.has("--help")) {
    std::cout << usage_text(
                     "otolith drive --protocol motion4sim-position|motion4sim-direct|template|odrive "
                     "(--udp HOST:PORT | --serial DEVICE [--baud N]) [--config FILE] [--domain N] [--rate HZ]",
                     specs)
              << "\nWrites the server's platform command to a motion controller at the controller's rate. It moves\n"
                 "only after the server engages, from home to neutral along a ramp within the legs' limits; a\n"
                 "stale, non-finite, out-of-range or jumping command makes it hold, then park at neutral; no\n"
                 "value outside the configured range is ever sent. SIGINT/SIGTERM bring the legs home first.\n"
                 "Reference: docs/guide/drive.md.\n";
    return 0;
  }
  if (!o.has("--protocol"))
    throw UsageError("otolith drive: --protocol motion4sim-position|motion4sim-direct|template|odrive is required");
  DriveOverrides overrides;
  const auto protocol = parse_protocol(o.get("--protocol"));
  if (!protocol)
    throw UsageError("otolith drive: --protocol: '" + printable(o.get("--protocol")) +
                     "' is not motion4sim-position, motion4sim-direct, template or odrive");
  overrides.protocol = *protocol;
  if (o.has("--serial") == o.has("--udp"))
    throw UsageError("otolith drive: give one of --serial DEVICE or --udp HOST:PORT");
  if (o.has("--serial")) overrides.serial_devices = split_list(o.get("--serial"));
  if (o.has("--udp")) overrides.udp_targets = split_list(o.get("--udp"));
  for (const auto& d : overrides.serial_devices)
    if (d.empty()) throw UsageError("otolith drive: --serial: an empty device name");
  if (o.has("--baud")) {
    if (o.has("--udp")) throw UsageError("otolith drive: --baud is for --serial");
    overrides.baud = static_cast<int>(number_option("drive", o, "--baud", 115200, 50, 4000000));
  }
  if (o.has("--rate")) overrides.rate_hz = number_option("drive", o, "--rate", 100, 10, 2000);
  ServerConfig config = load_config(o.get("--config", default_config));
  if (o.has("--domain")) config.dds.domain = static_cast<int>(number_option("drive", o, "--domain", 0, 0, 232));
  DriveConfig dc = load_drive_config(config, overrides);
  for (const auto& w : dc.warnings) std::fprintf(stderr, "otolith drive: warning: %s\n", w.c_str());

  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGHUP);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);  // every thread started later inherits the mask
  std::signal(SIGPIPE, SIG_IGN);

  std::vector<std::unique_ptr<OutputWriter>> writers;
  std::string ports;
  for (const auto& out : dc.outputs) {
    writers.push_back(std::make_unique<OutputWriter>(
        out.udp ? make_udp_port(out.device, out.address) : make_serial_port(out.device, dc.baud), dc.rate_hz,
        std::max(dc.realtime_priority - 1, 0)));
    ports += (ports.empty() ? "" : ", ") + writers.back()->name();
  }
  check_odrive_serial_numbers(dc, writers);
  if (dc.home_from_controller) read_home_from_controllers(dc, writers);

  realtime::TripleBuffer<CommandSample> input;
  DdsEndpointSettings dds;
  dds.domain = config.dds.domain;
  dds.profile_file = config.dds.profile_file;
  dds.profile = config.dds.profile;
  dds.participant_name = "otolith-drive";
  DdsParticipant participant(dds);
  participant.advertise_drive_status(config.dds.drive_status_topic);
  const kinematics::HexapodGeometry hexapod = config.context.hexapod;
  std::string topic;
  if (dc.space == ChannelSpace::kLegs) {
    topic = config.dds.actuator_command_topic;
    participant.subscribe_actuator_command(topic, [&input](const ActuatorMessage& m) {
      CommandSample s;
      s.sequence = m.sequence_number;
      s.stamp_ns = m.stamp_ns;
      s.receive_ns = monotonic_ns();
      s.mode = static_cast<std::uint32_t>(m.mode);
      for (std::size_t i = 0; i < kChannels; ++i) s.position[i] = m.legs.length(static_cast<Eigen::Index>(i));
      input.write(s);
    });
  } else {
    topic = config.dds.platform_command_topic;
    participant.subscribe_platform_command(topic, [&input, &hexapod](const CommandMessage& m) {
      CommandSample s;
      s.sequence = m.sequence_number;
      s.stamp_ns = m.stamp_ns;
      s.receive_ns = monotonic_ns();
      s.mode = static_cast<std::uint32_t>(m.mode);
      bool finite = true;
      for (std::size_t i = 0; i < kChannels; ++i) {
        s.position[i] = m.state.pose(static_cast<Eigen::Index>(i));
        finite = finite && std::isfinite(s.position[i]);
      }
      // The controller does its own inverse kinematics: the pose's legs must be inside the stroke.
      if (finite) {
        const kinematics::Vec6 legs = kinematics::leg_lengths(hexapod, m.state.pose);
        for (Eigen::Index i = 0; i < 6; ++i)
          s.legs_inside = s.legs_inside && legs(i) >= hexapod.actuator.min_length_m - 1e-6 &&
                          legs(i) <= hexapod.actuator.max_length_m + 1e-6;
      }
      input.write(s);
    });
  }
  std::fprintf(stderr, "otolith drive: %s at %g Hz on %s, from '%s' (domain %d); waiting for the server to engage\n",
               protocol_name(dc.protocol), dc.rate_hz, printable(ports).c_str(), printable(topic).c_str(),
               config.dds.domain);

  OutputLoop loop(dc, writers, input);
  for (auto& w : writers) w->start();
  std::thread loop_thread([&loop] { loop.run(); });

  DriveStatusMessage status;
  copy_text(status.protocol, protocol_name(dc.protocol));
  copy_text(status.port, ports);
  status.rate_hz = dc.rate_hz;
  std::uint64_t rate_frames = 0;
  std::int64_t rate_since = monotonic_ns(), started = rate_since, exit_at = 0;
  const auto publish = [&](std::int64_t now) {
    ++status.sequence_number;
    status.stamp_ns = now;
    const auto& c = loop.counters();
    copy_text(status.state, drive_state_name(static_cast<DriveState>(c.state.load())));
    status.frames_sent = status.frames_dropped = status.write_errors = 0;
    status.link_up = true;
    std::string error;
    for (const auto& w : writers) {
      status.frames_sent += w->frames_written();
      status.frames_dropped += w->frames_dropped();
      status.write_errors += w->write_errors();
      status.link_up = status.link_up && w->up();
      if (error.empty()) error = w->last_error();
    }
    copy_text(status.last_error, error);
    status.holds = c.holds.load();
    status.parks = c.parks.load();
    copy_text(status.last_hold_reason,
              status.holds > 0 ? hold_reason_name(static_cast<HoldReason>(c.last_hold.load())) : "");
    for (std::size_t i = 0; i < kChannels; ++i) status.values[i] = c.values[i].load();
    if (now - rate_since >= 1'000'000'000) {
      const std::uint64_t frames = writers[0]->frames_written();
      status.measured_rate_hz =
          static_cast<double>(frames - rate_frames) / (static_cast<double>(now - rate_since) * 1e-9);
      rate_frames = frames;
      rate_since = now;
    }
    status.latency_p50_us = writers[0]->command_to_write_us().quantile(0.5);
    status.latency_p99_us = writers[0]->command_to_write_us().quantile(0.99);
    participant.write(status);
  };

  bool exiting = false;
  std::int64_t next_status = monotonic_ns();
  while (!loop.counters().done.load()) {
    timespec timeout{0, 50'000'000};
    const int sig = sigtimedwait(&signals, nullptr, &timeout);
    const std::int64_t now = monotonic_ns();
    if ((sig == SIGINT || sig == SIGTERM) && !exiting) {
      exiting = true;
      exit_at = now;
      std::fprintf(stderr, "otolith drive: %s: bringing the legs to %s, then exiting\n", strsignal(sig),
                   dc.safety.exit_to_home ? "home" : "neutral");
      loop.request_exit();
    } else if ((sig == SIGINT || sig == SIGTERM) && exiting) {
      std::fprintf(stderr, "otolith drive: still on the way to %s (%.1f s); SIGKILL stops sending at once\n",
                   dc.safety.exit_to_home ? "home" : "neutral", static_cast<double>(now - exit_at) * 1e-9);
    }
    print_lines(loop.log_lines());
    for (auto& w : writers) print_lines(w->log_lines());
    if (now >= next_status) {
      publish(now);
      next_status = now + 200'000'000;
    }
  }
  loop_thread.join();
  // The last frame (home) to every port that is open, within a second.
  const std::uint64_t last = loop.counters().frames.load();
  const std::int64_t flush_until = monotonic_ns() + 1'000'000'000;
  for (auto& w : writers)
    while (w->up() && w->last_written_id() < last && monotonic_ns() < flush_until)
      sleep_until_ns(monotonic_ns() + 2'000'000);
  for (auto& w : writers) w->stop();
  for (auto& w : writers)
    if (loop.safety().sending() && w->last_written_id() < last)
      std::fprintf(stderr,
                   "otolith drive: WARNING: %s did not get the way %s (its port was down): its controller holds the "
                   "last position it was sent; bring it %s before the next start, which assumes it is there\n",
                   printable(w->name()).c_str(), dc.safety.exit_to_home ? "home" : "to neutral",
                   dc.safety.exit_to_home ? "home" : "to neutral");
  print_lines(loop.log_lines());
  for (auto& w : writers) print_lines(w->log_lines());
  publish(monotonic_ns());

  const auto& c = loop.counters();
  const double elapsed_s = static_cast<double>(monotonic_ns() - started) * 1e-9;
  for (const auto& w : writers)
    std::fprintf(stderr,
                 "otolith drive: %s: %llu frames written, %llu dropped, %llu write errors; command -> frame written "
                 "p50 %.0f us p99 %.0f us (received -> written p50 %.0f us p99 %.0f us)\n",
                 printable(w->name()).c_str(), static_cast<unsigned long long>(w->frames_written()),
                 static_cast<unsigned long long>(w->frames_dropped()),
                 static_cast<unsigned long long>(w->write_errors()), w->command_to_write_us().quantile(0.5),
                 w->command_to_write_us().quantile(0.99), w->receive_to_write_us().quantile(0.5),
                 w->receive_to_write_us().quantile(0.99));
  std::fprintf(stderr,
               "otolith drive: %llu ticks in %.1f s, %llu frames, %llu overruns, %llu holds, %llu parks, %llu late "
               "commands caught again\n",
               static_cast<unsigned long long>(c.ticks.load()), elapsed_s,
               static_cast<unsigned long long>(c.frames.load()), static_cast<unsigned long long>(c.overruns.load()),
               static_cast<unsigned long long>(c.holds.load()), static_cast<unsigned long long>(c.parks.load()),
               static_cast<unsigned long long>(c.rejoins.load()));
  return 0;
}

}  // namespace otolith::server

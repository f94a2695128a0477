#include "server/inputs/bridge/bridge_command.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <thread>

#include "controllers/core/text_input.hpp"
#include "server/cli/command_line.hpp"
#include "server/cli/signals.hpp"
#include "server/config/server_config.hpp"
#include "server/dds/dds_bridge.hpp"
#include "server/inputs/bridge/game_telemetry.hpp"
#include "server/realtime/clock.hpp"

namespace otolith::server {
namespace {

using bridge::GameProtocol;
using bridge::PacketVerdict;

/// A bound UDP socket; closes itself.
class UdpSocket {
 public:
  UdpSocket(const ListenAddress& at) {
    sockaddr_storage addr{};
    socklen_t len = 0;
    const std::string host = at.host == "localhost" ? "127.0.0.1" : at.host;
    auto* v4 = reinterpret_cast<sockaddr_in*>(&addr);
    auto* v6 = reinterpret_cast<sockaddr_in6*>(&addr);
    int family = AF_INET;
    if (inet_pton(AF_INET, host.c_str(), &v4->sin_addr) == 1) {
      v4->sin_family = AF_INET;
      v4->sin_port = htons(at.port);
      len = sizeof(sockaddr_in);
    } else if (inet_pton(AF_INET6, host.c_str(), &v6->sin6_addr) == 1) {
      family = AF_INET6;
      v6->sin6_family = AF_INET6;
      v6->sin6_port = htons(at.port);
      len = sizeof(sockaddr_in6);
    } else {
      throw UsageError("otolith bridge: --listen: '" + host + "' is not an IP address");
    }
    fd_ = ::socket(family, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    if (fd_ < 0) throw std::runtime_error(std::string("socket: ") + std::strerror(errno));
    if (::bind(fd_, reinterpret_cast<sockaddr*>(&addr), len) != 0) {
      const int e = errno;
      ::close(fd_);
      throw UsageError("otolith bridge: cannot listen on UDP " + host + ":" + std::to_string(at.port) + ": " +
                       std::strerror(e));
    }
    timeval tv{0, 100'000};  // wake every 100 ms to notice a stop or a silent game
    setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  }
  ~UdpSocket() { ::close(fd_); }
  UdpSocket(const UdpSocket&) = delete;
  UdpSocket& operator=(const UdpSocket&) = delete;
  int fd() const { return fd_; }

 private:
  int fd_ = -1;
};

bridge::SourceKey source_key(const sockaddr_storage& from, std::string& text) {
  char buf[INET6_ADDRSTRLEN] = "?";
  std::uint64_t key = 0;
  unsigned port = 0;
  if (from.ss_family == AF_INET) {
    const auto* a = reinterpret_cast<const sockaddr_in*>(&from);
    inet_ntop(AF_INET, &a->sin_addr, buf, sizeof buf);
    port = ntohs(a->sin_port);
    key = (static_cast<std::uint64_t>(ntohl(a->sin_addr.s_addr)) << 16) | port;
  } else if (from.ss_family == AF_INET6) {
    const auto* a = reinterpret_cast<const sockaddr_in6*>(&from);
    inet_ntop(AF_INET6, &a->sin6_addr, buf, sizeof buf);
    port = ntohs(a->sin6_port);
    std::uint64_t h = 1469598103934665603ULL;  // FNV-1a over the address, then the port
    for (unsigned char b : a->sin6_addr.s6_addr) h = (h ^ b) * 1099511628211ULL;
    key = (h << 16) ^ port;
  }
  text = std::string(buf) + ":" + std::to_string(port);
  return key;
}

/// --invert AXES: roll, pitch, yaw flip a rotation (its rate, acceleration and angle); roll-angle,
/// pitch-angle, yaw-angle its angle alone (BeamNG's earlier motionSim.lua: pitch-angle, see
/// game_telemetry.hpp).
void parse_invert(const std::string& text, bridge::FollowerSettings& settings) {
  if (text.empty()) return;
  const char* const names[3] = {"roll", "pitch", "yaw"};
  std::size_t at = 0;
  while (at <= text.size()) {
    const std::size_t comma = std::min(text.find(',', at), text.size());
    const std::string axis = text.substr(at, comma - at);
    bool known = false;
    for (std::size_t i = 0; i < 3; ++i) {
      if (axis == names[i]) settings.invert[i] = known = true;
      if (axis == std::string(names[i]) + "-angle") settings.invert_angles[i] = known = true;
    }
    if (!known)
      throw UsageError("otolith bridge: --invert: '" + axis +
                       "' is not roll, pitch, yaw, roll-angle, pitch-angle or yaw-angle");
    at = comma + 1;
  }
}

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  const auto k = static_cast<std::size_t>(q * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

}  // namespace

int run_bridge(const std::vector<std::string>& args, const std::string& default_config) {
  const std::vector<OptionSpec> specs = {
      {"--protocol", true, "beamng (BeamNG.drive MotionSim) or forza (Forza Data Out, Sled or Dash)"},
      {"--listen", true, "HOST:PORT of the UDP socket (default 127.0.0.1:4444 for beamng, :5300 for forza)"},
      {"--config", true, "configuration file for the DDS profile and topics (default: " + default_config + ")"},
      {"--domain", true, "DDS domain id (overrides the config's)"},
      {"--invert", true,
       "flip the sign of these rotations: roll,pitch,yaw (rate, acceleration, angle) or only of their "
       "angles: roll-angle,pitch-angle,yaw-angle (a game version that differs; BeamNG's earlier "
       "motionSim.lua: pitch-angle)"},
      {"--source-timeout", true, "seconds of silence after which another sender is followed (default 0.5)"},
      {"--print", false, "print the converted motion at 5 Hz (for checking the axes on a rig)"},
      {"--steering-lock", true,
       "Forza Dash: the steering wheel's angle at full steer [deg] (default 450), for DriverInput"},
      {"--duration", true, "stop after this many seconds (default: run until SIGINT/SIGTERM)"},
      {"--help", false, "this text"}};
  const ParsedOptions o = parse_options("bridge", args, specs);
  if (o.has("--help")) {
    std::cout << usage_text(
                     "otolith bridge --protocol beamng|forza [--listen HOST:PORT] [--config FILE] [--domain N]"
                     " [--invert AXES] [--print]",
                     specs)
              << "\nListens for a game's UDP motion telemetry and publishes VehicleState over DDS for\n"
                 "`otolith serve` (and DriverInput where the game sends the pedals: Forza's Dash formats). Datagrams "
                 "that are truncated, non-finite, implausible, late or from a\n"
                 "second sender are dropped and counted; a paused game (Forza: IsRaceOn = 0; BeamNG: no\n"
                 "datagrams) publishes nothing, so the server parks after its input timeout.\n";
    return 0;
  }
  if (!o.has("--protocol")) throw UsageError("otolith bridge: --protocol beamng|forza is required");
  const auto protocol = bridge::parse_protocol(o.get("--protocol"));
  if (!protocol) throw UsageError("otolith bridge: --protocol: '" + o.get("--protocol") + "' is not beamng or forza");
  ListenAddress listen;
  const std::string listen_text = o.get("--listen", "127.0.0.1:" + std::to_string(bridge::default_port(*protocol)));
  if (const std::string why = parse_listen_address(listen_text, listen); !why.empty())
    throw UsageError("otolith bridge: --listen: " + why);
  bridge::FollowerSettings follower_settings;
  parse_invert(o.get("--invert"), follower_settings);
  follower_settings.steering_lock_rad =
      number_option("bridge", o, "--steering-lock", 450.0, 1.0, 1080.0) * 3.14159265358979323846 / 180.0;
  follower_settings.source_timeout_ns =
      static_cast<std::int64_t>(number_option("bridge", o, "--source-timeout", 0.5, 0.01, 60.0) * 1e9);
  const double duration_s = number_option("bridge", o, "--duration", 0.0, 0.0, 1e7);
  ServerConfig config = load_config(o.get("--config", default_config));
  if (o.has("--domain")) config.dds.domain = static_cast<int>(number_option("bridge", o, "--domain", 0, 0, 232));

  // The socket before DDS: a busy port is a usage error, found before anything is published.
  UdpSocket socket(listen);

  const sigset_t signals = block_termination_signals();
  DdsParticipant participant(
      endpoint_settings(config.dds, std::string("otolith-bridge-") + bridge::protocol_name(*protocol)));
  participant.advertise_vehicle_state(config.dds.vehicle_state_topic);
  participant.advertise_driver_input(config.dds.driver_input_topic);  // Forza's Dash formats have the pedals
  std::fprintf(stderr, "otolith bridge: %s telemetry on UDP %s -> VehicleState on '%s' (domain %d)\n",
               bridge::protocol_name(*protocol), printable(listen_text).c_str(),
               printable(config.dds.vehicle_state_topic).c_str(), config.dds.domain);

  std::atomic<bool> stop{false};
  bridge::TelemetryFollower follower(*protocol, follower_settings);
  std::vector<double> decode_us, write_us;
  decode_us.reserve(1 << 20);
  write_us.reserve(1 << 20);
  std::thread receiver([&] {
    std::uint8_t buffer[2048];
    std::uint64_t sequence = 0;
    const std::int64_t started = monotonic_ns();
    std::int64_t last_print = 0, last_heard = 0;
    bool silent = true, paused = false, warned_foreign = false;
    bridge::SourceKey followed = 0;
    while (!stop) {
      if (duration_s > 0.0 && static_cast<double>(monotonic_ns() - started) * 1e-9 >= duration_s) break;
      sockaddr_storage from{};
      socklen_t from_len = sizeof from;
      const ssize_t n =
          ::recvfrom(socket.fd(), buffer, sizeof buffer, MSG_TRUNC, reinterpret_cast<sockaddr*>(&from), &from_len);
      const std::int64_t now = monotonic_ns();
      if (n < 0) {
        if (!silent && now - last_heard > follower_settings.source_timeout_ns) {
          std::fprintf(stderr, "otolith bridge: no datagrams for %.1f s (game paused or stopped): publishing nothing\n",
                       static_cast<double>(follower_settings.source_timeout_ns) * 1e-9);
          silent = true;
        }
        continue;
      }
      last_heard = now;
      std::string from_text;
      const bridge::SourceKey key = source_key(from, from_text);
      // MSG_TRUNC: n is the datagram's real length, so an oversized one is seen as such.
      const std::size_t size = static_cast<std::size_t>(n);
      VehicleSample sample;
      const PacketVerdict v = follower.accept(buffer, std::min(size, sizeof buffer), key, now, sample);
      const std::int64_t decoded = monotonic_ns();
      if (follower.followed() != followed) {
        followed = follower.followed();
        std::fprintf(stderr, "otolith bridge: following %s\n", printable(from_text).c_str());
        warned_foreign = false;
      }
      if (v == PacketVerdict::kForeignSource && !warned_foreign) {
        std::fprintf(stderr, "otolith bridge: ignoring a second sender %s (following the first until it is silent)\n",
                     printable(from_text).c_str());
        warned_foreign = true;
      }
      if (v == PacketVerdict::kPaused && !paused) {
        std::fprintf(stderr, "otolith bridge: game paused or in a menu (IsRaceOn = 0): publishing nothing\n");
        paused = true;
      }
      if (v != PacketVerdict::kPublished) continue;
      if (paused || silent) std::fprintf(stderr, "otolith bridge: motion data flowing\n");
      paused = silent = false;
      VehicleMessage m;
      m.sequence_number = ++sequence;
      m.stamp_ns = now;
      m.sample = sample;
      m.sample.t = static_cast<double>(now) * 1e-9;
      participant.write(m);
      if (sample.driver.valid) {
        DriverMessage d;
        d.sequence_number = m.sequence_number;
        d.stamp_ns = m.stamp_ns;
        d.controls = sample.driver;
        participant.write(d);
      }
      const std::int64_t written = monotonic_ns();
      if (decode_us.size() < decode_us.capacity()) {
        decode_us.push_back(static_cast<double>(decoded - now) * 1e-3);
        write_us.push_back(static_cast<double>(written - decoded) * 1e-3);
      }
      if (o.has("--print") && now - last_print >= 200'000'000) {
        last_print = now;
        const VehicleSample& s = m.sample;
        std::printf(
            "f %+7.2f %+7.2f %+7.2f m/s2  w %+6.3f %+6.3f %+6.3f rad/s  euler %+6.3f %+6.3f %+6.3f rad  v %6.2f m/s\n",
            s.specific_force.x(), s.specific_force.y(), s.specific_force.z(), s.angular_velocity.x(),
            s.angular_velocity.y(), s.angular_velocity.z(), s.euler.x(), s.euler.y(), s.euler.z(), s.velocity.x());
        std::fflush(stdout);
      }
    }
    stop = true;
    kill(getpid(), SIGTERM);  // wake the signal wait below
  });
  int sig = 0;
  while (sigwait(&signals, &sig) == 0 && sig == SIGHUP && !stop) {
  }
  stop = true;
  receiver.join();
  std::fprintf(stderr, "otolith bridge: %llu datagrams:", static_cast<unsigned long long>(follower.total()));
  for (std::size_t i = 0; i < bridge::kVerdictCount; ++i)
    std::fprintf(stderr, " %s %llu", bridge::verdict_name(static_cast<PacketVerdict>(i)),
                 static_cast<unsigned long long>(follower.count(static_cast<PacketVerdict>(i))));
  std::fprintf(stderr, "; decode p50 %.1f us p99 %.1f us; DDS write p50 %.1f us p99 %.1f us\n",
               quantile(decode_us, 0.5), quantile(decode_us, 0.99), quantile(write_us, 0.5), quantile(write_us, 0.99));
  return 0;
}

}  // namespace otolith::server

// `otolith bridge` between a game's UDP telemetry and the real server, all real processes on
// loopback: datagrams written from the published layouts with a known manoeuvre (accelerate,
// brake, turn right) must reach the platform with the signs the cueing needs; a paused game parks
// the platform; bad datagrams and a second sender are dropped and counted.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <functional>

#include "dds_harness.hpp"
#include "tests/common/game_packets.hpp"

using namespace otolith;
using namespace otolith::testing;
using cueing::CueingMode;
using game::BeamNg;
using game::Forza;

namespace {

class UdpSender {
 public:
  explicit UdpSender(int port) : fd_(::socket(AF_INET, SOCK_DGRAM, 0)) {
    to_.sin_family = AF_INET;
    to_.sin_port = htons(static_cast<std::uint16_t>(port));
    to_.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  }
  ~UdpSender() { ::close(fd_); }
  void send(const std::vector<std::uint8_t>& p) {
    (void)::sendto(fd_, p.data(), p.size(), 0, reinterpret_cast<const sockaddr*>(&to_), sizeof to_);
  }

 private:
  int fd_;
  sockaddr_in to_{};
};

std::string bridge_config(int domain) {
  return test_config(domain, "loop:\n  input_timeout_ms: 300\nengage:\n  engage_time_s: 0.3\n");
}

struct Phase {
  std::int64_t begin_ns = 0, end_ns = 0;
};

/// Sends `make(k)` every period for duration_s; returns the phase's span and records send times.
Phase run_phase(UdpSender& udp, double rate_hz, double duration_s,
                const std::function<std::vector<std::uint8_t>(int)>& make, std::vector<std::int64_t>& sent) {
  Phase ph;
  ph.begin_ns = server::monotonic_ns();
  const auto period = static_cast<std::int64_t>(1e9 / rate_hz);
  std::int64_t next = ph.begin_ns;
  for (int k = 0; k < static_cast<int>(duration_s * rate_hz); ++k) {
    server::sleep_until_ns(next);
    next += period;
    sent.push_back(server::monotonic_ns());
    udp.send(make(k));
  }
  ph.end_ns = server::monotonic_ns();
  return ph;
}

/// Mean of f over the statuses stamped in the last `tail_s` of the phase (the first `-tail_s` when
/// negative: an onset).
double mean_over(const std::vector<server::StatusMessage>& st, const Phase& ph, double tail_s,
                 const std::function<double(const server::StatusMessage&)>& f) {
  const auto span = static_cast<std::int64_t>(std::abs(tail_s) * 1e9);
  const std::int64_t from = tail_s > 0 ? ph.end_ns - span : ph.begin_ns;
  const std::int64_t to = tail_s > 0 ? ph.end_ns : ph.begin_ns + span;
  double sum = 0.0;
  int n = 0;
  for (const auto& s : st)
    if (s.stamp_ns >= from && s.stamp_ns <= to) {
      sum += f(s);
      ++n;
    }
  EXPECT_GT(n, 3) << "too few status samples in the phase";
  return n ? sum / n : 0.0;
}

/// The platform's felt signal over the whole phase has the car's sign, clear of zero (a sign error
/// anywhere from the datagram to the command would flip it). Not its size: the default (classical)
/// washout gives 5-15 % of the car's felt mean on these 2 s steps, which is the algorithm's business.
void expect_same_way(const std::vector<server::StatusMessage>& st, const Phase& ph,
                     const std::function<double(const server::StatusMessage&)>& car,
                     const std::function<double(const server::StatusMessage&)>& platform, const char* what) {
  const double span = static_cast<double>(ph.end_ns - ph.begin_ns) * 1e-9;
  const double c = mean_over(st, ph, span, car), p = mean_over(st, ph, span, platform);
  std::printf("[measure] %s: felt in the car %.3f, on the platform %.3f m/s^2\n", what, c, p);
  EXPECT_GT(p * (c > 0 ? 1.0 : -1.0), 0.03) << what << ": car " << c << ", platform " << p;
}

/// Ages from a datagram's send time to the observer's receipt of the command computed from it:
/// the datagram is the last one sent before the command's source stamp (the bridge's receipt).
void report_ages(const char* what, const std::vector<ReceivedCommand>& commands,
                 const std::vector<std::int64_t>& sent) {
  std::vector<double> age_us;
  std::int64_t last_source = 0;
  for (const auto& c : commands) {
    const std::int64_t s = c.message.source_stamp_ns;
    if (s == 0 || s == last_source) continue;  // count each datagram once, at its first command
    last_source = s;
    const auto it = std::upper_bound(sent.begin(), sent.end(), s);
    if (it == sent.begin()) continue;
    age_us.push_back(static_cast<double>(c.receive_ns - *(it - 1)) * 1e-3);
  }
  if (age_us.empty()) return;
  std::sort(age_us.begin(), age_us.end());
  std::printf("[measure] %s: datagram sent -> PlatformCommand received: n %zu, median %.0f us, p99 %.0f us\n", what,
              age_us.size(), age_us[age_us.size() / 2], age_us[static_cast<std::size_t>(0.99 * (age_us.size() - 1))]);
}

bool saw(const std::vector<ReceivedCommand>& commands, CueingMode mode, std::int64_t after_ns) {
  for (const auto& c : commands)
    if (c.receive_ns >= after_ns && c.message.mode == mode) return true;
  return false;
}

// The felt signals the tests compare: in the car (as the server computed them) and on the platform.
double fx(const server::StatusMessage& s) {
  return s.felt_vehicle_specific_force.x();
}
double fy(const server::StatusMessage& s) {
  return s.felt_vehicle_specific_force.y();
}
double wz(const server::StatusMessage& s) {
  return s.felt_vehicle_angular_velocity.z();
}
double pfx(const server::StatusMessage& s) {
  return s.felt_platform_specific_force.x();
}
double pfy(const server::StatusMessage& s) {
  return s.felt_platform_specific_force.y();
}

/// `otolith bridge` for a protocol on a loopback UDP port, with the test's configuration.
std::vector<std::string> bridge_args(const std::string& protocol, int port, const std::string& config) {
  return {"bridge", "--protocol", protocol, "--listen", "127.0.0.1:" + std::to_string(port), "--config", config};
}

/// Sends `rest` until the server is ACTIVE (the bridge and the server discover each other first),
/// then for one more second, and forgets what the observer saw so far: the manoeuvres start from
/// an engaged platform at rest. False when the server never engaged.
bool engage_at_rest(UdpSender& game, double rate_hz, const std::function<std::vector<std::uint8_t>()>& rest,
                    Observer& observer, std::vector<std::int64_t>& sent) {
  const bool active = wait_until(
      [&] {
        game.send(rest());
        return saw(observer.commands(), CueingMode::kActive, 0);
      },
      30.0);
  if (!active) return false;
  run_phase(
      game, rate_hz, 1.0, [&](int) { return rest(); }, sent);
  observer.clear();
  return true;
}

/// The car brakes and turns right, as the server felt it (signs by hand: braking pushes f
/// backwards, the right turn's centripetal acceleration points right and the yaw rate is
/// positive), and over each manoeuvre the platform moves the driver the same way.
void expect_brake_and_right_turn(const std::vector<server::StatusMessage>& statuses, const Phase& brake,
                                 const Phase& right) {
  EXPECT_LT(mean_over(statuses, brake, 1.0, fx), -1.0);
  EXPECT_GT(mean_over(statuses, right, 1.0, fy), 1.0);
  EXPECT_GT(mean_over(statuses, right, 1.0, wz), 0.05);
  expect_same_way(statuses, brake, fx, pfx, "brake f_x");
  expect_same_way(statuses, right, fy, pfy, "right turn f_y");
}

}  // namespace

// Forza at 60 Hz: rest, brake at 4 m/s^2, turn right (3 m/s^2, 0.25 rad/s), accelerate at 2.5 m/s^2.
TEST(Bridge, ForzaManoeuvresReachThePlatformWithTheirSignsAndAPausedGameParks) {
  const int domain = 220, port = 18380;
  const std::string config = bridge_config(domain);
  Observer observer(domain);
  ChildProcess server(OTOLITH_BINARY, serve_args(config), temp_path("serve220.log"));
  ChildProcess bridge(OTOLITH_BINARY, bridge_args("forza", port, config), temp_path("bridge220.log"));
  UdpSender game(port), other(port);
  std::vector<std::int64_t> sent;
  std::uint32_t ms = 100000;
  const auto packet = [&](float ax, float az, float yaw_rate) {
    Forza f;
    f.ms = (ms += 16);
    f.acc[0] = ax;
    f.acc[2] = az;
    f.vel[2] = 25.0f;
    f.w[1] = yaw_rate;
    return f.bytes(311);  // the Dash format, which begins with the Sled record
  };
  ASSERT_TRUE(engage_at_rest(
      game, 60, [&] { return packet(0, 0, 0); }, observer, sent))
      << server.log() << bridge.log();
  // Each manoeuvre starts from rest (3 s between them), so its onset is the platform's answer to it
  // alone, not to the washout of the one before.
  const auto rest = [&] {
    run_phase(
        game, 60, 3.0, [&](int) { return packet(0, 0, 0); }, sent);
  };
  const Phase brake = run_phase(
      game, 60, 2.0, [&](int) { return packet(0, -4.0f, 0); }, sent);
  rest();
  const Phase right = run_phase(
      game, 60, 2.0, [&](int) { return packet(3.0f, 0, 0.25f); }, sent);
  rest();
  // Bad datagrams and a second sender in the middle of an acceleration: dropped, counted.
  const Phase accel = run_phase(
      game, 60, 2.0,
      [&](int k) {
        if (k % 20 == 5) {
          auto truncated = packet(0, 2.5f, 0);
          truncated.resize(100);
          game.send(truncated);
          other.send(packet(0, -9.0f, -1.0f));  // another "game" braking hard, turning left
        }
        return packet(0, 2.5f, 0);
      },
      sent);
  const auto statuses = observer.statuses();
  const auto commands = observer.commands();
  for (const auto& c : commands) ASSERT_EQ(c.message.mode, CueingMode::kActive) << server.log();

  // What the car does, as the server felt it, and the platform the same way.
  expect_brake_and_right_turn(statuses, brake, right);
  EXPECT_GT(mean_over(statuses, accel, 1.0, fx), 0.5);
  expect_same_way(statuses, accel, fx, pfx, "accelerate f_x");
  report_ages("forza 60 Hz", commands, sent);

  // The game pauses (IsRaceOn = 0, packets keep coming): nothing is published, the server parks.
  const std::int64_t paused_at = server::monotonic_ns();
  const auto paused = [&] {
    Forza f;
    f.race_on = 0;
    f.ms = (ms += 16);
    return f.bytes(311);
  };
  EXPECT_TRUE(wait_until(
      [&] {
        game.send(paused());
        return saw(observer.commands(), CueingMode::kParked, paused_at);
      },
      20.0))
      << server.log();
  EXPECT_TRUE(saw(observer.commands(), CueingMode::kParking, paused_at)) << server.log();
  // Resumed: the server engages again by itself (auto_engage).
  const std::int64_t resumed_at = server::monotonic_ns();
  run_phase(
      game, 60, 2.0, [&](int) { return packet(0, 0, 0); }, sent);
  EXPECT_TRUE(saw(observer.commands(), CueingMode::kActive, resumed_at)) << server.log();

  bridge.signal(SIGTERM);
  ASSERT_EQ(bridge.wait(20.0), 0) << bridge.log();
  const std::string log = bridge.log();
  EXPECT_NE(log.find("wrong_size 6"), std::string::npos) << log;
  EXPECT_NE(log.find("foreign_source 6"), std::string::npos) << log;
  EXPECT_NE(log.find("game paused"), std::string::npos) << log;
  std::printf("[measure] %s\n", log.substr(log.rfind("otolith bridge:")).c_str());
  server.signal(SIGTERM);
  EXPECT_EQ(server.wait(40.0), 0) << server.log();
}

// BeamNG at 200 Hz (its default rate): brake and turn right; then the game stops sending (BeamNG's
// pause) and the server parks.
TEST(Bridge, BeamNgManoeuvresReachThePlatformWithTheirSignsAndSilenceParks) {
  const int domain = 221, port = 18381;
  const std::string config = bridge_config(domain);
  Observer observer(domain);
  ChildProcess server(OTOLITH_BINARY, serve_args(config), temp_path("serve221.log"));
  ChildProcess bridge(OTOLITH_BINARY, bridge_args("beamng", port, config), temp_path("bridge221.log"));
  UdpSender game(port);
  std::vector<std::int64_t> sent;
  const auto packet = [](float acc_x, float acc_y, float yaw_rate) {
    BeamNg b;
    b.vel[1] = -20.0f;
    b.acc[0] = acc_x;      // +X is left
    b.acc[1] = acc_y;      // +Y is backward
    b.rate[2] = yaw_rate;  // about +Z (up), right-handed: negative turns right
    return b.bytes();
  };
  ASSERT_TRUE(engage_at_rest(
      game, 200, [&] { return packet(0, 0, 0); }, observer, sent))
      << server.log() << bridge.log();
  const Phase brake = run_phase(
      game, 200, 2.0, [&](int) { return packet(0, 4.0f, 0); }, sent);
  run_phase(
      game, 200, 3.0, [&](int) { return packet(0, 0, 0); }, sent);
  const Phase right = run_phase(
      game, 200, 2.0, [&](int) { return packet(-3.0f, 0, -0.25f); }, sent);
  const auto statuses = observer.statuses();
  expect_brake_and_right_turn(statuses, brake, right);
  report_ages("beamng 200 Hz", observer.commands(), sent);

  const std::int64_t silent_at = server::monotonic_ns();
  EXPECT_TRUE(wait_until([&] { return saw(observer.commands(), CueingMode::kParked, silent_at); }, 20.0))
      << server.log();
  EXPECT_TRUE(saw(observer.commands(), CueingMode::kParking, silent_at));
  bridge.signal(SIGTERM);
  ASSERT_EQ(bridge.wait(20.0), 0) << bridge.log();
  EXPECT_NE(bridge.log().find("no datagrams"), std::string::npos) << bridge.log();
  server.signal(SIGTERM);
  EXPECT_EQ(server.wait(40.0), 0) << server.log();
}

TEST(Bridge, ABusyPortOrABadProtocolIsAUsageErrorBeforeDds) {
  const int domain = 222, port = 18382;
  const std::string config = bridge_config(domain);
  const int holder = ::socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in at{};
  at.sin_family = AF_INET;
  at.sin_port = htons(port);
  at.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(::bind(holder, reinterpret_cast<sockaddr*>(&at), sizeof at), 0);
  ChildProcess busy(OTOLITH_BINARY, bridge_args("forza", port, config), temp_path("bridge222.log"));
  EXPECT_EQ(busy.wait(20.0), 2) << busy.log();
  EXPECT_NE(busy.log().find("cannot listen on UDP 127.0.0.1:18382"), std::string::npos) << busy.log();
  ::close(holder);
  ChildProcess bad(OTOLITH_BINARY, {"bridge", "--protocol", "gran-turismo", "--config", config},
                   temp_path("bridge222b.log"));
  EXPECT_EQ(bad.wait(20.0), 2) << bad.log();
  EXPECT_NE(bad.log().find("is not beamng or forza"), std::string::npos) << bad.log();
}

// A pause datagram (IsRaceOn = 0) between two races must not make the bridge forget the order of
// the race it paused: a late datagram of that race (an older TimestampMS) is still late after it.
TEST(Bridge, ForzaAPausedDatagramDoesNotLetALateOneThrough) {
  const int domain = 223, port = 18383;
  const std::string config = bridge_config(domain);
  server::DdsParticipant listener(observer_settings(domain));
  std::mutex mutex;
  std::vector<server::VehicleMessage> published;
  listener.subscribe_vehicle_state("otolith/vehicle_state",
                                   [&](const server::VehicleMessage& m, server::PublicationId) {
                                     std::lock_guard<std::mutex> lock(mutex);
                                     published.push_back(m);
                                   });
  auto count = [&] {
    std::lock_guard<std::mutex> lock(mutex);
    return published.size();
  };
  ChildProcess bridge(OTOLITH_BINARY, bridge_args("forza", port, config), temp_path("bridge223.log"));
  UdpSender game(port);
  std::uint32_t ms = 50000;
  const auto packet = [&](std::uint32_t at, float roll) {
    Forza f;
    f.ms = at;
    f.vel[2] = 20.0f;
    f.roll = roll;
    return f.bytes();
  };
  // The race runs (until the bridge and the listener have found each other).
  ASSERT_TRUE(wait_until(
      [&] {
        game.send(packet(ms += 16, 0.0f));
        return count() > 10;
      },
      30.0))
      << bridge.log();
  for (int k = 0; k < 30; ++k) {
    game.send(packet(ms += 16, 0.0f));
    std::this_thread::sleep_for(std::chrono::milliseconds(16));
  }
  const std::uint32_t last = ms;
  // WHEN one pause datagram arrives, then a late datagram of the race (0.3 s old, rolled 0.515 rad)
  Forza pause;
  pause.race_on = 0;
  pause.ms = ms += 16;  // the game's clock runs through the pause: the race goes on after it
  game.send(pause.bytes());
  std::this_thread::sleep_for(std::chrono::milliseconds(16));
  game.send(packet(last - 300, 0.515f));
  std::this_thread::sleep_for(std::chrono::milliseconds(16));
  // and the race goes on
  for (int k = 0; k < 30; ++k) {
    game.send(packet(ms += 16, 0.0f));
    std::this_thread::sleep_for(std::chrono::milliseconds(16));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  // THEN the late one was never published (today: published, roll 0.515 rad)
  std::lock_guard<std::mutex> lock(mutex);
  ASSERT_GT(published.size(), 40u);
  for (const auto& m : published) ASSERT_LT(std::abs(m.sample.euler.x()), 0.01) << m.sequence_number;
  bridge.signal(SIGTERM);
  ASSERT_EQ(bridge.wait(20.0), 0) << bridge.log();
  EXPECT_NE(bridge.log().find("out_of_order 1"), std::string::npos) << bridge.log();
}

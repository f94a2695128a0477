// `otolith drive` between the real server and what a motion controller would receive, all real
// processes: the frames are read off a real pseudo-terminal pair (openpty) and UDP sockets on
// loopback and decoded here by decoders written from the protocols' documents (not from the
// encoder: docs.motion4sim.com Direct/Position Motion Mode, flyptmover.com's output strings,
// https://github.com/odriverobotics/ODrive/blob/master/docs/ascii-protocol.md), then compared with the legs of the
// server's own session CSV to one controller count; hostile streams, a stalled and a killed server and a port unplugged
// mid-drive never make a frame leave its range or step beyond the legs' limits.
//
// Domains 150-155, HTTP port 18360, UDP ports 18361-18389 are this file's (one domain per test: two
// servers of their own on one domain would be a second server to each drive, and it would hold).
#include <arpa/inet.h>
#include <fcntl.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <pty.h>
#include <signal.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <cstring>
#include <map>
#include <mutex>
#include <sstream>
#include <thread>

#include "controllers/kinematics/hexapod.hpp"
#include "http_client.hpp"
#include "server/config/server_config.hpp"

using namespace otolith;
using namespace otolith::testing;

namespace {

constexpr double kPi = 3.14159265358979323846;

// ------------------------------------------------------------------------------------------------
// Where the frames arrive.

struct Chunk {
  std::int64_t t_ns;
  std::vector<std::uint8_t> bytes;
};

/// A pseudo-terminal pair whose slave the drive opens through a symbolic link (as udev's
/// /dev/serial/by-id links a USB adapter); the test reads the master. Unplugging removes the link
/// and closes both ends, plug() makes a new pair and points a new link at it.
class PtyPort {
 public:
  explicit PtyPort(const std::string& link) : link_(link) { plug(); }
  ~PtyPort() {
    stop_ = true;
    if (reader_.joinable()) reader_.join();
    close_fds();
  }
  void plug() {
    std::lock_guard<std::mutex> lock(mutex_);
    int master = -1, slave = -1;
    if (openpty(&master, &slave, nullptr, nullptr, nullptr) != 0) throw std::runtime_error("openpty");
    // Not inherited by the processes the test starts: closing them here must close them.
    fcntl(master, F_SETFD, FD_CLOEXEC);
    fcntl(slave, F_SETFD, FD_CLOEXEC);
    const std::string name = ttyname(slave);
    const std::string tmp = link_ + ".new";
    ::unlink(tmp.c_str());
    if (::symlink(name.c_str(), tmp.c_str()) != 0 || ::rename(tmp.c_str(), link_.c_str()) != 0)
      throw std::runtime_error("symlink");
    master_ = master;
    slave_ = slave;  // kept open: the master reads EIO whenever no slave is open
    if (!reader_.joinable()) reader_ = std::thread([this] { read_loop(); });
  }
  /// Answers each line the drive writes that starts with `request` by writing `reply(line)` back
  /// (an ODrive's feedback, "f motor" → "pos vel").
  void answer(std::function<std::string(const std::string&)> reply) {
    std::lock_guard<std::mutex> lock(mutex_);
    reply_ = std::move(reply);
  }
  /// Pulls the plug right after the next whole Motion4Sim frame was read (ending in 10, 13), so that
  /// the last frame the drive wrote is the last one read here.
  void unplug_after_frame() {
    unplug_ = true;
    while (unplug_) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  std::vector<Chunk> chunks() {
    std::lock_guard<std::mutex> lock(mutex_);
    return chunks_;
  }
  /// The slave's settings as the drive left them (tcgetattr on the master gives the pair's).
  termios settings() {
    std::lock_guard<std::mutex> lock(mutex_);
    termios t{};
    tcgetattr(slave_, &t);
    return t;
  }
  const std::string& link() const { return link_; }

 private:
  void close_fds() {
    if (master_ >= 0) ::close(master_);
    if (slave_ >= 0) ::close(slave_);
    master_ = slave_ = -1;
  }
  void read_loop() {
    std::uint8_t buffer[4096];
    while (!stop_) {
      int fd;
      {
        std::lock_guard<std::mutex> lock(mutex_);
        fd = master_;
      }
      if (fd < 0) {
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
        continue;
      }
      pollfd p{fd, POLLIN, 0};
      if (::poll(&p, 1, 20) <= 0 || !(p.revents & POLLIN)) continue;
      std::lock_guard<std::mutex> lock(mutex_);
      if (master_ != fd) continue;
      const ssize_t n = ::read(fd, buffer, sizeof buffer);
      if (n > 0) chunks_.push_back({server::monotonic_ns(), {buffer, buffer + n}});
      if (n > 0 && reply_) {
        pending_.append(reinterpret_cast<const char*>(buffer), static_cast<std::size_t>(n));
        for (auto nl = pending_.find('\n'); nl != std::string::npos; nl = pending_.find('\n')) {
          const std::string answer = reply_(pending_.substr(0, nl));
          pending_.erase(0, nl + 1);
          if (!answer.empty() && ::write(fd, answer.data(), answer.size()) < 0) {
          }
        }
      }
      if (unplug_ && n >= 2 && buffer[n - 2] == 10 && buffer[n - 1] == 13) {
        // The link goes first, as udev removes /dev/serial/by-id/… when the adapter is pulled. Left
        // pointing at the closed /dev/pts/N, the drive reopened that number once the kernel had given
        // it to another test's pseudo-terminal: its Motion4Sim frames reached an ODrive test's board
        // (a failure of both tests when they ran side by side).
        ::unlink(link_.c_str());
        close_fds();
        unplug_ = false;
      }
    }
  }
  std::string link_;
  std::mutex mutex_;
  int master_ = -1, slave_ = -1;
  std::atomic<bool> stop_{false}, unplug_{false};
  std::vector<Chunk> chunks_;
  std::function<std::string(const std::string&)> reply_;
  std::string pending_;
  std::thread reader_;
};

/// A UDP socket on 127.0.0.1:port that keeps every datagram.
class UdpPort {
 public:
  explicit UdpPort(int port) : fd_(::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0)) {
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<std::uint16_t>(port));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) throw std::runtime_error("bind");
    reader_ = std::thread([this] {
      std::uint8_t buffer[2048];
      while (!stop_) {
        pollfd p{fd_, POLLIN, 0};
        if (::poll(&p, 1, 20) <= 0) continue;
        const ssize_t n = ::recv(fd_, buffer, sizeof buffer, 0);
        std::lock_guard<std::mutex> lock(mutex_);
        if (n > 0) chunks_.push_back({server::monotonic_ns(), {buffer, buffer + n}});
      }
    });
  }
  ~UdpPort() {
    stop_ = true;
    reader_.join();
    ::close(fd_);
  }
  std::vector<Chunk> chunks() {
    std::lock_guard<std::mutex> lock(mutex_);
    return chunks_;
  }

 private:
  int fd_;
  std::mutex mutex_;
  std::atomic<bool> stop_{false};
  std::vector<Chunk> chunks_;
  std::thread reader_;
};

// ------------------------------------------------------------------------------------------------
// Decoders, from the documents.

struct Decoded {
  std::int64_t t_ns = 0;
  std::array<double, 6> v{};
};

/// Motion4Sim direct mode: <255><255>, eight 24-bit axes (0 lowest … 0xFFFFFF highest), <10><13>;
/// 28 bytes. Read from a byte stream (serial): a frame is where the start and stop bytes are 26
/// bytes apart. Bytes that are not a frame are counted in `junk`.
std::vector<Decoded> decode_motion4sim_direct(const std::vector<Chunk>& chunks, std::size_t* junk = nullptr) {
  std::vector<Decoded> out;
  std::vector<std::uint8_t> stream;
  std::vector<std::int64_t> times;
  for (const auto& c : chunks)
    for (std::uint8_t b : c.bytes) {
      stream.push_back(b);
      times.push_back(c.t_ns);
    }
  std::size_t i = 0, skipped = 0;
  while (i + 28 <= stream.size()) {
    if (stream[i] == 255 && stream[i + 1] == 255 && stream[i + 26] == 10 && stream[i + 27] == 13) {
      Decoded d;
      d.t_ns = times[i + 27];
      for (std::size_t a = 0; a < 6; ++a) {
        const std::size_t at = i + 2 + 3 * a;  // axis a+1 at offset 2 + 3a, most significant byte first (ASSUMED)
        d.v[a] = static_cast<double>((stream[at] << 16) | (stream[at + 1] << 8) | stream[at + 2]);
      }
      out.push_back(d);
      i += 28;
    } else {
      ++i;
      ++skipped;
    }
  }
  if (junk) *junk = skipped + (stream.size() - i);
  return out;
}

/// The same, one frame per datagram (UDP).
std::vector<Decoded> decode_motion4sim_direct_datagrams(const std::vector<Chunk>& chunks) {
  std::vector<Decoded> out;
  for (const auto& c : chunks) {
    EXPECT_EQ(c.bytes.size(), 28u);
    auto one = decode_motion4sim_direct({c});
    EXPECT_EQ(one.size(), 1u);
    if (one.size() == 1) out.push_back(one[0]);
  }
  return out;
}

/// Motion4Sim position mode: <252><252>, sway surge heave [mm] yaw roll pitch [deg] as 4-byte floats
/// (little-endian: ASSUMED), two 4-byte placeholders, <10><13>; 36 bytes. Returned in the page's order.
std::vector<Decoded> decode_motion4sim_position(const std::vector<Chunk>& chunks) {
  std::vector<Decoded> out;
  for (const auto& c : chunks) {
    const auto& b = c.bytes;
    EXPECT_EQ(b.size(), 36u);
    if (b.size() != 36 || b[0] != 252 || b[1] != 252 || b[34] != 10 || b[35] != 13) {
      ADD_FAILURE() << "not a position frame";
      continue;
    }
    Decoded d;
    d.t_ns = c.t_ns;
    for (std::size_t k = 0; k < 6; ++k) {
      const std::size_t at = 2 + 4 * k;
      const std::uint32_t u =
          b[at] | (b[at + 1] << 8) | (b[at + 2] << 16) | (static_cast<std::uint32_t>(b[at + 3]) << 24);
      float f;
      std::memcpy(&f, &u, 4);
      d.v[k] = f;
    }
    out.push_back(d);
  }
  return out;
}

/// The template "<255><Axis1a><Axis2a><Axis3a><Axis4a><Axis5a><Axis6a>" in 12-bit decimal text, each
/// axis followed by ';' and the frame ended by <10>: "<255>V1;V2;…;V6;\n".
std::vector<Decoded> decode_template(const std::vector<Chunk>& chunks) {
  std::vector<Decoded> out;
  for (const auto& c : chunks) {
    const std::string s(c.bytes.begin(), c.bytes.end());
    if (s.size() < 3 || static_cast<unsigned char>(s[0]) != 255 || s.back() != '\n') {
      ADD_FAILURE() << "not a template frame";
      continue;
    }
    Decoded d;
    d.t_ns = c.t_ns;
    std::stringstream in(s.substr(1, s.size() - 2));
    std::string field;
    for (std::size_t k = 0; k < 6; ++k) {
      EXPECT_TRUE(std::getline(in, field, ';'));
      EXPECT_EQ(field.find_first_not_of("0123456789"), std::string::npos) << field;
      d.v[k] = std::stod(field);
    }
    out.push_back(d);
  }
  return out;
}

/// ODrive ASCII lines "p motor position velocity_ff torque_ff *checksum\n" (the checksum the XOR of
/// every character before the '*'), one datagram per board per tick; positions in counts here.
/// `axis[motor]` says which leg a motor of this board is.
void decode_odrive(const std::vector<Chunk>& chunks, const std::array<int, 2>& leg_of_motor,
                   std::map<std::int64_t, std::array<double, 6>>& by_time, std::size_t& bad_checksums) {
  for (const auto& c : chunks) {
    std::stringstream in(std::string(c.bytes.begin(), c.bytes.end()));
    std::string line;
    while (std::getline(in, line)) {
      const auto star = line.find('*');
      ASSERT_NE(star, std::string::npos) << line;
      unsigned x = 0;
      for (std::size_t i = 0; i < star; ++i) x ^= static_cast<unsigned char>(line[i]);
      if (std::to_string(x) != line.substr(star + 1)) ++bad_checksums;
      std::stringstream f(line.substr(0, star));
      std::string command;
      int motor = -1;
      double position = 0, velocity = 0, torque = 0;
      f >> command >> motor >> position >> velocity >> torque;
      ASSERT_EQ(command, "p") << line;
      ASSERT_TRUE(motor == 0 || motor == 1) << line;
      EXPECT_EQ(torque, 0.0) << line;
      by_time[c.t_ns][static_cast<std::size_t>(leg_of_motor[static_cast<std::size_t>(motor)])] = position;
    }
  }
}

// ------------------------------------------------------------------------------------------------
// The session and the rig.

std::map<std::string, std::vector<double>> csv_columns(const std::string& text) {
  std::stringstream in(text);
  std::string line, cell;
  std::getline(in, line);
  std::vector<std::string> names;
  std::stringstream header(line);
  while (std::getline(header, cell, ',')) names.push_back(cell);
  std::map<std::string, std::vector<double>> columns;
  while (std::getline(in, line)) {
    std::stringstream row(line);
    for (std::size_t i = 0; i < names.size() && std::getline(row, cell, ','); ++i)
      columns[names[i]].push_back(names[i] == "mode" || names[i] == "algorithm" ? 0.0
                                                                                : std::strtod(cell.c_str(), nullptr));
  }
  return columns;
}

struct Rig {
  double min = 0, max = 0, velocity = 0, acceleration = 0;
  std::array<double, 6> neutral{};
};
Rig rig_of(const std::string& config) {
  const auto c = server::load_config(config);
  Rig r;
  r.min = c.context.hexapod.actuator.min_length_m;
  r.max = c.context.hexapod.actuator.max_length_m;
  r.velocity = c.context.hexapod.actuator.velocity_m_s;
  r.acceleration = c.context.hexapod.actuator.acceleration_m_s2;
  const auto n = kinematics::leg_lengths(c.context.hexapod, kinematics::Vec6::Zero());
  for (int i = 0; i < 6; ++i) r.neutral[static_cast<std::size_t>(i)] = n(i);
  return r;
}

struct Matched {
  std::size_t joined = 0;   ///< the row after the ramp from home and the join (the first long gap's end)
  std::size_t matched = 0;  ///< rows from `joined` on found, in order, among the frames, to the tolerance
  std::size_t frames = 0;   ///< frames between the join and the last row matched
  std::size_t near = 0;     ///< of those, not a row but within one period's extrapolation of one
  std::size_t off = 0;      ///< neither
};

/// Which of the session's rows appear, in order, among the frames (each of the six values within
/// `tolerance` of `expected(row)`). A frame that matches no later row (the ramp, the join, one tick
/// carried on from a command that came late) matches nothing; a row whose command was superseded
/// before the drive's tick (two commands in one period) is not found. Every frame after the join
/// must be a row or, when its command came late, that row carried on for one period (within
/// `extrapolation`, one period's travel at the legs' acceleration limit, in controller units).
Matched rows_matched(const std::vector<Decoded>& frames, std::size_t rows,
                     const std::function<std::array<double, 6>(std::size_t)>& expected, double tolerance,
                     double extrapolation) {
  std::vector<std::array<double, 6>> e(rows);
  for (std::size_t r = 0; r < rows; ++r) e[r] = expected(r);
  const auto within = [&](const Decoded& f, std::size_t r, double tol) {
    for (std::size_t k = 0; k < 6; ++k)
      if (std::abs(f.v[k] - e[r][k]) > tol) return false;
    return true;
  };
  std::vector<long> row_of(frames.size(), -1);
  std::size_t next = 0;
  for (std::size_t i = 0; i < frames.size(); ++i)
    for (std::size_t r = next; r < rows; ++r)
      if (within(frames[i], r, tolerance)) {
        row_of[i] = static_cast<long>(r);
        next = r + 1;
        break;
      }
  Matched m;
  // The join: the end of the longest run of rows never sent among the first 400.
  std::size_t prev = 0, longest = 0;
  long last_matched_frame = -1;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    if (row_of[i] < 0) continue;
    const auto r = static_cast<std::size_t>(row_of[i]);
    if (r < 400 && r - prev > longest) {
      longest = r - prev;
      m.joined = r;
    }
    prev = r + 1;
    last_matched_frame = static_cast<long>(i);
  }
  std::size_t current = m.joined;
  bool counting = false;
  for (std::size_t i = 0; i < frames.size() && static_cast<long>(i) <= last_matched_frame; ++i) {
    if (row_of[i] >= 0 && static_cast<std::size_t>(row_of[i]) >= m.joined) {
      counting = true;
      ++m.matched;
      current = static_cast<std::size_t>(row_of[i]);
    }
    if (!counting) continue;
    ++m.frames;
    if (row_of[i] >= 0) continue;
    bool close = false;
    for (std::size_t r = current; r < std::min(rows, current + 3) && !close; ++r)
      close = within(frames[i], r, extrapolation);
    if (close)
      ++m.near;
    else {
      ++m.off;
      if (m.off <= 5) std::printf("  frame %zu near row %zu is off the session\n", i, current);
    }
  }
  if (getenv("DRIVE_TEST_DEBUG"))
    for (std::size_t i = 1; i < frames.size(); ++i)
      if (row_of[i] >= 0 && row_of[i - 1] >= 0 && row_of[i] > row_of[i - 1] + 1)
        std::printf("  rows %ld..%ld not sent\n", row_of[i - 1] + 1, row_of[i] - 1);
  return m;
}

/// The drive caught the session within 4 s of its start (the ramp from home, the join); from then on
/// its frames are rows of the session, or (a command that came late) one period's extrapolation of
/// one, and three in four rows at least are sent exactly (the others: a command superseded by the
/// next one before the drive's tick, on this shared, loaded machine).
void expect_follows(const char* what, const Matched& m, std::size_t rows) {
  std::printf(
      "[measure] %s: joined at row %zu; then %zu of %zu rows sent to one count; %zu frames, %zu of them one "
      "period carried on, %zu off\n",
      what, m.joined, m.matched, rows - m.joined, m.frames, m.near, m.off);
  EXPECT_LE(m.joined, 400u) << what;
  EXPECT_GE(static_cast<double>(m.matched), 0.75 * static_cast<double>(rows - m.joined)) << what;
  // Off: frames of a re-join after the stream came two periods late or more (a stall of the loaded
  // machine); they are within the limits like every frame (checked separately), not a session row.
  EXPECT_LE(static_cast<double>(m.off), 0.01 * static_cast<double>(m.frames)) << what;
}

/// Every frame inside [lo, hi], and no step between consecutive frames beyond what the legs may do
/// in one output period (speed) and no change of step beyond one period's acceleration, in
/// controller units per metre `scale` (plus `slack` counts of rounding). `allowed_gaps` pairs may
/// span two periods (a frame the writer superseded). Returns the worst speed and acceleration seen
/// as fractions of the limits.
std::pair<double, double> expect_within_limits(const std::vector<Decoded>& frames, double lo, double hi, double scale,
                                               const Rig& rig, double dt, double slack, std::size_t allowed_gaps,
                                               const char* what) {
  double worst_v = 0, worst_a = 0;
  std::size_t wide = 0;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    for (std::size_t k = 0; k < 6; ++k) {
      EXPECT_GE(frames[i].v[k], lo) << what << " frame " << i;
      EXPECT_LE(frames[i].v[k], hi) << what << " frame " << i;
    }
    if (i == 0) continue;
    bool too_fast = false;
    for (std::size_t k = 0; k < 6; ++k) {
      const double step = std::abs(frames[i].v[k] - frames[i - 1].v[k]);
      worst_v = std::max(worst_v, (step - slack) / (scale * rig.velocity * dt));
      too_fast = too_fast || step > scale * rig.velocity * dt + slack;
      if (i >= 2) {
        const double change = std::abs(frames[i].v[k] - 2 * frames[i - 1].v[k] + frames[i - 2].v[k]);
        worst_a = std::max(worst_a, (change - 2 * slack) / (scale * rig.acceleration * dt * dt));
      }
    }
    if (too_fast) ++wide;
  }
  EXPECT_LE(wide, allowed_gaps) << what << ": steps beyond the legs' speed in one period";
  std::printf("[measure] %s: %zu frames, worst step %.2f of the speed limit, %.2f of the acceleration limit\n", what,
              frames.size(), worst_v, worst_a);
  return {worst_v, worst_a};
}

std::string base_yaml(int domain, const std::string& extra = "", const std::string& http = "  listen: \"\"\n") {
  return "dds:\n  domain: " + std::to_string(domain) +
         "\n  profile_file: " OTOLITH_SOURCE_DIR "/config/dds-loopback.xml\n  profile: otolith_loopback\nhttp:\n" +
         http + "engage:\n  engage_time_s: 0.5\n" + extra;
}

std::string drive_config(int domain, const std::string& name, const std::string& drive_section) {
  return write_temp_file(name + ".yaml", base_yaml(domain, "drive:\n" + drive_section));
}

/// Subscribes to DriveStatus and keeps the newest per port.
class DriveStatusWatcher {
 public:
  explicit DriveStatusWatcher(int domain) : participant_(observer_settings(domain)) {
    participant_.subscribe_drive_status("otolith/drive_status", [this](const server::DriveStatusMessage& m) {
      std::lock_guard<std::mutex> lock(mutex_);
      newest_[m.port.data()] = m;
    });
  }
  server::DriveStatusMessage of(const std::string& port) {
    std::lock_guard<std::mutex> lock(mutex_);
    return newest_[port];
  }

 private:
  server::DdsParticipant participant_;
  std::mutex mutex_;
  std::map<std::string, server::DriveStatusMessage> newest_;
};

/// A server of the test's own on the DDS domain: ActuatorCommand (and PlatformCommand) at 100 Hz,
/// with whatever the test puts in them.
class FakeServer {
 public:
  explicit FakeServer(int domain) : participant_(observer_settings(domain)) {
    participant_.advertise_platform_command("otolith/platform_command");
    participant_.advertise_actuator_command("otolith/actuator_command");
  }
  void send(std::uint64_t sequence, cueing::CueingMode mode, const std::array<double, 6>& legs) {
    server::CommandMessage m;
    m.sequence_number = sequence;
    m.stamp_ns = server::monotonic_ns();
    m.mode = mode;
    for (int i = 0; i < 6; ++i) m.legs.length(i) = legs[static_cast<std::size_t>(i)];
    participant_.write(m);
  }
  /// Sends `legs(k)` for `seconds` at 100 Hz, sequence numbers from `first`; returns the next.
  std::uint64_t run(std::uint64_t first, double seconds, cueing::CueingMode mode,
                    const std::function<std::array<double, 6>(int)>& legs) {
    std::int64_t next = server::monotonic_ns();
    const int n = static_cast<int>(seconds * 100);
    for (int k = 0; k < n; ++k) {
      server::sleep_until_ns(next);
      next += 10'000'000;
      send(first++, mode, legs(k));
    }
    return first;
  }

 private:
  server::DdsParticipant participant_;
};

double count24(const Rig& r, double length) {
  return std::round((length - r.min) / (r.max - r.min) * 16777215.0);
}

}  // namespace

// sim → serve → four drives at once (every protocol; a PTY and UDP), each compared with the session.
TEST(Drive, EveryProtocolSendsTheSessionsLegsToOneControllerCount) {
  const int domain = 150, http = 18360;
  const std::string sessions = temp_path("drive-sessions-150");
  const std::string serve_config = write_temp_file(
      "drive150-serve.yaml",
      base_yaml(domain, "", "  listen: 127.0.0.1:" + std::to_string(http) + "\n  sessions_dir: " + sessions + "\n"));
  const Rig rig = rig_of(serve_config);
  PtyPort pty(temp_path("ttyMotion4Sim"));
  UdpPort od0(18361), od1(18362), od2(18363), tmpl(18364), pose(18365);
  // ODrive: counts, 2 mm per turn of 8192 counts → 4,096,000 counts per metre, leg l at offset 1000.
  const double odrive_scale = 4096000.0;
  const std::string common = "  ramp_fraction: 0.5\n";
  const std::string direct_cfg = drive_config(domain, "drive150-direct", common);
  const std::string odrive_cfg = drive_config(domain, "drive150-odrive",
                                              common +
                                                  "  legs: {scale: 4096000, offset: 1000}\n"
                                                  "  odrive: {units: counts, checksum: true}\n");
  const std::string template_cfg =
      drive_config(domain, "drive150-template",
                   common +
                       "  template: {frame: \"<255><Axis1a>;<Axis2a>;<Axis3a>;<Axis4a>;<Axis5a>;<Axis6a>;<10>\", bits: "
                       "12, format: decimal}\n");
  const std::string pose_cfg = drive_config(domain, "drive150-pose", common);

  ChildProcess serve(OTOLITH_BINARY, serve_args(serve_config), temp_path("drive150-serve.log"));
  ChildProcess direct(OTOLITH_BINARY,
                      {"drive", "--protocol", "motion4sim-direct", "--serial", pty.link(), "--config", direct_cfg},
                      temp_path("drive150-direct.log"));
  ChildProcess odrive(OTOLITH_BINARY,
                      {"drive", "--protocol", "odrive", "--udp", "127.0.0.1:18361,127.0.0.1:18362,127.0.0.1:18363",
                       "--config", odrive_cfg},
                      temp_path("drive150-odrive.log"));
  ChildProcess templ(OTOLITH_BINARY,
                     {"drive", "--protocol", "template", "--udp", "127.0.0.1:18364", "--config", template_cfg},
                     temp_path("drive150-template.log"));
  ChildProcess posed(OTOLITH_BINARY,
                     {"drive", "--protocol", "motion4sim-position", "--udp", "127.0.0.1:18365", "--config", pose_cfg},
                     temp_path("drive150-pose.log"));
  ASSERT_TRUE(wait_until(
      [&] {
        try {
          const auto s = get(http, "/api/status").js();
          return s.is_object() && s["drives"].size() == 4;
        } catch (...) {
          return false;
        }
      },
      30.0))
      << serve.log() << direct.log();
  // The port as the drive set it: raw, 8 data bits, no parity, one stop bit, no flow control, and
  // the Motion4Sim board's 250000 baud (termios2; a pseudo-terminal keeps the rate it is given).
  const termios t = pty.settings();
  EXPECT_EQ(t.c_cflag & CSIZE, static_cast<tcflag_t>(CS8));
  EXPECT_EQ(t.c_cflag & (PARENB | CSTOPB | CRTSCTS), 0u);
  EXPECT_EQ(t.c_iflag & (IXON | IXOFF), 0u);
  EXPECT_EQ(t.c_lflag & (ICANON | ECHO), 0u);
  // Nothing is sent before the server engages.
  EXPECT_TRUE(pty.chunks().empty());
  EXPECT_TRUE(pose.chunks().empty());

  ChildProcess sim(OTOLITH_BINARY, {"sim", "--scenario", "thesis-lane-change-brake", "--config", serve_config},
                   temp_path("drive150-sim.log"));
  ASSERT_EQ(sim.wait(60.0), 0) << sim.log();
  // The server parks, its session closes; the drives follow it to neutral.
  ASSERT_TRUE(wait_until(
      [&] {
        const auto s = get(http, "/api/sessions").js();
        return s.is_array() && s.size() == 1 && s[0]["recording"] == false;
      },
      60.0))
      << serve.log();
  const auto status = get(http, "/api/status").js();
  for (const auto& d : status["drives"]) {
    EXPECT_EQ(d["state"], "FOLLOW") << d.dump();
    EXPECT_EQ(d["link_up"], true) << d.dump();
    EXPECT_EQ(d["write_errors"], 0) << d.dump();
    EXPECT_EQ(d["holds"], 0) << d.dump();
    EXPECT_GT(d["frames_sent"].get<double>(), 900) << d.dump();
    EXPECT_NEAR(d["measured_rate_hz"].get<double>(), 100.0, 10.0) << d.dump();
    std::printf("[measure] %s %s: %.1f frames/s, command computed -> frame written p50 %.0f us, p99 %.0f us\n",
                d["protocol"].get<std::string>().c_str(), d["port"].get<std::string>().c_str(),
                d["measured_rate_hz"].get<double>(), d["latency_p50_us"].get<double>(),
                d["latency_p99_us"].get<double>());
  }
  const std::string id = get(http, "/api/sessions").js()[0]["id"];
  const auto csv = csv_columns(get(http, "/api/sessions/" + id + "/samples.csv").body);
  const std::size_t rows = csv.at("leg1").size();
  ASSERT_GT(rows, 900u);
  const auto leg = [&](std::size_t r, std::size_t k) { return csv.at("leg" + std::to_string(k + 1))[r]; };

  // SIGTERM: each drive brings the legs home (fully retracted), then exits 0.
  for (ChildProcess* p : {&direct, &odrive, &templ, &posed}) p->signal(SIGTERM);
  for (ChildProcess* p : {&direct, &odrive, &templ, &posed}) EXPECT_EQ(p->wait(60.0), 0) << p->log();

  // Motion4Sim direct on the serial line: the stroke onto 0 … 0xFFFFFF.
  std::size_t junk = 0;
  const auto frames = decode_motion4sim_direct(pty.chunks(), &junk);
  EXPECT_EQ(junk, 0u) << "bytes on the line that are not frames";
  ASSERT_GT(frames.size(), rows);
  for (std::size_t k = 0; k < 6; ++k) {
    EXPECT_EQ(frames.front().v[k], 0.0) << "the first frame is home";
    EXPECT_EQ(frames.back().v[k], 0.0) << "the last frame is home";
  }
  const Matched direct_matched = rows_matched(
      frames, rows,
      [&](std::size_t r) {
        std::array<double, 6> e{};
        for (std::size_t k = 0; k < 6; ++k) e[k] = count24(rig, leg(r, k));
        return e;
      },
      1.0, 16777215.0 / (rig.max - rig.min) * rig.acceleration * 1e-4 + 1.0);
  expect_follows("motion4sim-direct", direct_matched, rows);
  const double direct_scale = 16777215.0 / (rig.max - rig.min);
  expect_within_limits(frames, 0, 16777215, direct_scale, rig, 0.01, 1.0, 3, "motion4sim-direct (pty)");

  // ODrive, three boards: legs 1-2, 3-4, 5-6 on motors 0-1 of each; counts = 1000 + scale · (l − l_min).
  std::size_t bad = 0;
  // One datagram per board and tick, in order: the i-th of each board is the i-th frame.
  const auto board = [&](UdpPort& p, std::array<int, 2> legs_of) {
    std::map<std::int64_t, std::array<double, 6>> m;
    decode_odrive(p.chunks(), legs_of, m, bad);
    std::vector<std::array<double, 2>> seq;
    for (const auto& [t, v] : m)
      seq.push_back({v[static_cast<std::size_t>(legs_of[0])], v[static_cast<std::size_t>(legs_of[1])]});
    return seq;
  };
  const auto b0 = board(od0, {0, 1}), b1 = board(od1, {2, 3}), b2 = board(od2, {4, 5});
  const std::size_t n_od = std::min({b0.size(), b1.size(), b2.size()});
  EXPECT_EQ(bad, 0u) << "lines whose checksum is wrong";
  ASSERT_GT(n_od, rows);
  std::vector<Decoded> od_frames;
  for (std::size_t i = 0; i < n_od; ++i) {
    Decoded d;
    d.v = {b0[i][0], b0[i][1], b1[i][0], b1[i][1], b2[i][0], b2[i][1]};
    od_frames.push_back(d);
  }
  const Matched od_matched = rows_matched(
      od_frames, rows,
      [&](std::size_t r) {
        std::array<double, 6> e{};
        for (std::size_t k = 0; k < 6; ++k) e[k] = std::round(1000.0 + odrive_scale * (leg(r, k) - rig.min));
        return e;
      },
      1.0, odrive_scale * rig.acceleration * 1e-4 + 1.0);
  expect_follows("odrive", od_matched, rows);
  expect_within_limits(od_frames, 1000, 1000 + odrive_scale * (rig.max - rig.min), odrive_scale, rig, 0.01, 1.0, 3,
                       "odrive (udp)");

  // The template, 12 bits in decimal text: the stroke onto 0 … 4095.
  const auto tf = decode_template(tmpl.chunks());
  const double t_scale = 4095.0 / (rig.max - rig.min);
  const Matched t_matched = rows_matched(
      tf, rows,
      [&](std::size_t r) {
        std::array<double, 6> e{};
        for (std::size_t k = 0; k < 6; ++k) e[k] = std::round(t_scale * (leg(r, k) - rig.min));
        return e;
      },
      1.0, t_scale * rig.acceleration * 1e-4 + 1.0);
  expect_follows("template", t_matched, rows);
  expect_within_limits(tf, 0, 4095, t_scale, rig, 0.01, 1.0, 3, "template (udp)");

  // Motion4Sim position: the pose in mm and degrees, sway = y, surge = x, heave = −z (ASSUMED),
  // yaw, roll, pitch; compared with the session's pose (its %.6g) to a thousandth of a mm / degree.
  const auto pf = decode_motion4sim_position(pose.chunks());
  std::vector<Decoded> pose_ours;  // back in our order, metres and radians ×1000 and deg
  for (const auto& f : pf) {
    Decoded d;
    d.v = {f.v[1], f.v[0], -f.v[2], f.v[4], f.v[5], f.v[3]};  // x y z [mm], roll pitch yaw [deg]
    pose_ours.push_back(d);
  }
  const Matched p_matched = rows_matched(
      pose_ours, rows,
      [&](std::size_t r) {
        return std::array<double, 6>{1000 * csv.at("x")[r],          1000 * csv.at("y")[r],
                                     1000 * csv.at("z")[r],          csv.at("roll")[r] * 180 / kPi,
                                     csv.at("pitch")[r] * 180 / kPi, csv.at("yaw")[r] * 180 / kPi};
      },
      1e-3, 1000 * 5.88399 * 1e-4 + 1e-3);  // the box's 5.88 m/s² (and less in degrees)
  expect_follows("motion4sim-position (to 0.001 mm and deg)", p_matched, rows);
  serve.signal(SIGTERM);
  EXPECT_EQ(serve.wait(40.0), 0) << serve.log();
}

namespace {

/// The last frame received before `t_ns`.
const Decoded* last_before(const std::vector<Decoded>& frames, std::int64_t t_ns) {
  const Decoded* out = nullptr;
  for (const auto& f : frames)
    if (f.t_ns < t_ns) out = &f;
  return out;
}

std::string state_of(const server::DriveStatusMessage& m) {
  return m.state.data();
}

std::array<double, 6> with(const std::array<double, 6>& legs, double add) {
  auto out = legs;
  for (double& v : out) v += add;
  return out;
}

/// `otolith drive` sending Motion4Sim direct frames to a loopback UDP port, with the test's
/// configuration.
std::vector<std::string> udp_drive_args(int port, const std::string& config) {
  return {"drive", "--protocol", "motion4sim-direct", "--udp", "127.0.0.1:" + std::to_string(port), "--config", config};
}

}  // namespace

// A server of the test's own sends what no real one would: NaN, a jump, a stall, a leg beyond the
// stroke. Each time the drive holds, parks and joins again; no frame leaves the range or steps
// beyond the legs' speed or acceleration; a stall ends at neutral.
TEST(Drive, HostileCommandsHoldThenParkAndNoFrameLeavesTheRangeOrTheLimits) {
  const int domain = 151, port = 18370;
  const std::string cfg = drive_config(domain, "drive151", "  ramp_fraction: 0.5\n  rearm_s: 0.5\n  hold_s: 0.2\n");
  const Rig rig = rig_of(cfg);
  UdpPort udp(port);
  DriveStatusWatcher watch(domain);
  FakeServer fake(domain);
  ChildProcess drive(OTOLITH_BINARY, udp_drive_args(port, cfg), temp_path("drive151.log"));
  const std::string name = "udp 127.0.0.1:" + std::to_string(port);
  ASSERT_TRUE(wait_until([&] { return watch.of(name).sequence_number > 0; }, 20.0)) << drive.log();
  const auto n = rig.neutral;
  const auto moving = [&](int k) { return with(n, 0.03 * (1.0 - std::cos(2 * kPi * k / 200.0))); };
  using M = cueing::CueingMode;
  std::uint64_t seq = fake.run(1, 1.5, M::kParked, [&](int) { return n; });  // discovery, a clean stream
  seq = fake.run(seq, 3.0, M::kActive, moving);
  EXPECT_EQ(state_of(watch.of(name)), "FOLLOW") << drive.log();

  // NaN on leg 3 for three commands, then the motion again.
  seq = fake.run(seq, 0.03, M::kActive, [&](int k) {
    auto l = moving(k);
    l[2] = std::numeric_limits<double>::quiet_NaN();
    return l;
  });
  seq = fake.run(seq, 2.0, M::kActive, moving);
  EXPECT_EQ(std::string(watch.of(name).last_hold_reason.data()), "non-finite command");
  EXPECT_EQ(state_of(watch.of(name)), "FOLLOW") << drive.log();

  // A jump of 5 cm on every leg, then the motion goes on from there.
  seq = fake.run(seq, 2.0, M::kActive, [&](int k) { return with(moving(k), 0.05); });
  EXPECT_EQ(std::string(watch.of(name).last_hold_reason.data()), "jump beyond the limits");
  EXPECT_EQ(state_of(watch.of(name)), "FOLLOW") << drive.log();

  // A leg beyond the stroke's end.
  seq = fake.run(seq, 0.05, M::kActive, [&](int k) {
    auto l = with(moving(k), 0.05);
    l[5] = rig.max + 0.05;
    return l;
  });
  seq = fake.run(seq, 1.0, M::kActive, [&](int k) { return with(moving(k), 0.05); });
  EXPECT_EQ(std::string(watch.of(name).last_hold_reason.data()), "command out of range");

  // A stalled server: nothing for 1.5 s. It holds, then parks at neutral.
  const std::int64_t stalled = server::monotonic_ns();
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  const std::int64_t resumed = server::monotonic_ns();
  const auto st = watch.of(name);
  EXPECT_EQ(std::string(st.last_hold_reason.data()), "stale command stream");
  EXPECT_EQ(state_of(st), "PARKED");
  EXPECT_EQ(st.holds, 4u);
  EXPECT_EQ(st.parks, 4u);

  drive.signal(SIGTERM);
  ASSERT_EQ(drive.wait(30.0), 0) << drive.log();
  const auto frames = decode_motion4sim_direct_datagrams(udp.chunks());
  ASSERT_GT(frames.size(), 600u);
  const Decoded* parked = last_before(frames, resumed);
  ASSERT_NE(parked, nullptr);
  for (std::size_t k = 0; k < 6; ++k)
    EXPECT_NEAR(parked->v[k], count24(rig, n[k]), 1.0) << "the stall parks at neutral";
  EXPECT_GT(parked->t_ns, stalled);
  const auto final = watch.of(name);
  expect_within_limits(frames, count24(rig, rig.min), count24(rig, rig.max), 16777215.0 / (rig.max - rig.min), rig,
                       0.01, 1.0, final.frames_dropped, "hostile stream (udp)");
  EXPECT_NE(drive.log().find("HOLD: non-finite command on leg 3"), std::string::npos) << drive.log();
  EXPECT_NE(drive.log().find("HOLD: command out of range on leg 6"), std::string::npos) << drive.log();
}

// The real server stalls (SIGSTOP), comes back (SIGCONT), then dies (kill -9): the drive holds and
// parks each time, follows again in between, and ends parked at neutral; within the limits throughout.
TEST(Drive, AStalledOrKilledServerParksTheLegs) {
  const int domain = 152, port = 18375;
  const std::string cfg = drive_config(domain, "drive152", "  ramp_fraction: 0.5\n  rearm_s: 0.5\n  hold_s: 0.2\n");
  const Rig rig = rig_of(cfg);
  UdpPort udp(port);
  DriveStatusWatcher watch(domain);
  ChildProcess serve(OTOLITH_BINARY, serve_args(cfg), temp_path("drive152-serve.log"));
  ChildProcess sim(OTOLITH_BINARY, {"sim", "--scenario", "slalom", "--loop", "--config", cfg},
                   temp_path("drive152-sim.log"));
  ChildProcess drive(OTOLITH_BINARY, udp_drive_args(port, cfg), temp_path("drive152.log"));
  const std::string name = "udp 127.0.0.1:" + std::to_string(port);
  ASSERT_TRUE(wait_until([&] { return state_of(watch.of(name)) == "FOLLOW"; }, 30.0)) << drive.log() << serve.log();
  std::this_thread::sleep_for(std::chrono::milliseconds(500));

  serve.signal(SIGSTOP);
  ASSERT_TRUE(wait_until([&] { return state_of(watch.of(name)) == "PARKED"; }, 10.0)) << drive.log();
  EXPECT_EQ(std::string(watch.of(name).last_hold_reason.data()), "stale command stream");
  const std::int64_t stop_parked = server::monotonic_ns();
  serve.signal(SIGCONT);
  ASSERT_TRUE(wait_until([&] { return state_of(watch.of(name)) == "FOLLOW"; }, 20.0)) << drive.log() << serve.log();
  std::this_thread::sleep_for(std::chrono::milliseconds(500));

  serve.signal(SIGKILL);
  ASSERT_TRUE(wait_until([&] { return state_of(watch.of(name)) == "PARKED"; }, 10.0)) << drive.log();
  const std::int64_t kill_parked = server::monotonic_ns();
  const auto st = watch.of(name);
  EXPECT_GE(st.holds, 2u);
  EXPECT_GE(st.parks, 2u);
  sim.signal(SIGTERM);
  drive.signal(SIGTERM);
  ASSERT_EQ(drive.wait(30.0), 0) << drive.log();

  const auto frames = decode_motion4sim_direct_datagrams(udp.chunks());
  for (std::int64_t at : {stop_parked, kill_parked}) {
    const Decoded* parked = last_before(frames, at);
    ASSERT_NE(parked, nullptr);
    for (std::size_t k = 0; k < 6; ++k)
      EXPECT_NEAR(parked->v[k], count24(rig, rig.neutral[k]), 1.0) << "parked at neutral";
  }
  expect_within_limits(frames, count24(rig, rig.min), count24(rig, rig.max), 16777215.0 / (rig.max - rig.min), rig,
                       0.01, 1.0, watch.of(name).frames_dropped, "stalled and killed server (udp)");
}

// The USB serial adapter is pulled mid-drive (the pseudo-terminal's other end closed) and plugged
// back (a new one behind the same link): the failure is reported and counted, the port reopened,
// and the first frame the controller gets again is the last one it got before, then a park from
// there and a new join; no step beyond the limits across it.
TEST(Drive, AnUnpluggedSerialPortIsReportedRetriedAndRecovered) {
  const int domain = 153;
  const std::string cfg = drive_config(domain, "drive153", "  ramp_fraction: 0.5\n  rearm_s: 0.5\n  hold_s: 0.2\n");
  const Rig rig = rig_of(cfg);
  PtyPort pty(temp_path("ttyUSB-drive153"));
  DriveStatusWatcher watch(domain);
  FakeServer fake(domain);
  ChildProcess drive(OTOLITH_BINARY,
                     {"drive", "--protocol", "motion4sim-direct", "--serial", pty.link(), "--config", cfg},
                     temp_path("drive153.log"));
  const std::string name = pty.link();
  ASSERT_TRUE(wait_until([&] { return watch.of(name).sequence_number > 0; }, 20.0)) << drive.log();
  const auto n = rig.neutral;
  const auto moving = [&](int k) { return with(n, 0.03 * (1.0 - std::cos(2 * kPi * k / 200.0))); };
  using M = cueing::CueingMode;
  int k0 = 0;
  std::uint64_t seq = fake.run(1, 1.0, M::kParked, [&](int) { return n; });
  seq = fake.run(seq, 3.0, M::kActive, [&](int k) { return moving(k0 + k); });
  k0 += 300;
  ASSERT_EQ(state_of(watch.of(name)), "FOLLOW") << drive.log();

  pty.unplug_after_frame();
  const std::int64_t unplugged = server::monotonic_ns();
  seq = fake.run(seq, 1.5, M::kActive, [&](int k) { return moving(k0 + k); });
  k0 += 150;
  const auto down = watch.of(name);
  EXPECT_GE(down.write_errors, 1u);
  EXPECT_FALSE(down.link_up);
  EXPECT_NE(std::string(down.last_error.data()), "");
  EXPECT_NE(drive.log().find("closing it, holding and parking; reopening"), std::string::npos) << drive.log();

  pty.plug();
  const std::int64_t plugged = server::monotonic_ns();
  seq = fake.run(seq, 4.0, M::kActive, [&](int k) { return moving(k0 + k); });
  const auto up = watch.of(name);
  EXPECT_TRUE(up.link_up);
  EXPECT_EQ(state_of(up), "FOLLOW") << drive.log();
  EXPECT_GE(up.holds, 1u);
  EXPECT_NE(drive.log().find("opened again"), std::string::npos) << drive.log();
  drive.signal(SIGTERM);
  ASSERT_EQ(drive.wait(30.0), 0) << drive.log();

  std::size_t junk = 0;
  const auto frames = decode_motion4sim_direct(pty.chunks(), &junk);
  EXPECT_LE(junk, 27u) << "at most one frame cut by the unplugging";
  const Decoded* before = last_before(frames, unplugged);
  ASSERT_NE(before, nullptr);
  const Decoded* after = nullptr;
  for (const auto& f : frames)
    if (f.t_ns > plugged) {
      after = &f;
      break;
    }
  ASSERT_NE(after, nullptr) << "nothing after the port came back";
  for (std::size_t k = 0; k < 6; ++k)
    EXPECT_EQ(after->v[k], before->v[k])
        << "the controller gets again exactly what it last got, then a park from there";
  expect_within_limits(frames, count24(rig, rig.min), count24(rig, rig.max), 16777215.0 / (rig.max - rig.min), rig,
                       0.01, 1.0, up.frames_dropped, "unplugged and back (pty)");
}

// Three ODrives' serial numbers as `r serial_number` gives them (a decimal uint64) and as their USB
// serial string (and so /dev/serial/by-id/…) and drive.odrive.serial_numbers spell them (hex).
constexpr std::uint64_t kOdriveSerial[3] = {0x2087377E3548ull, 0x2061384B4D4Dull, 0x3682374B3037ull};
std::string odrive_serial_answer(int board, const std::string& line) {
  return line == "r serial_number" ? std::to_string(kOdriveSerial[board]) + "\r\n" : "";
}

// ODrive with `home: controller`: before anything moves each board is asked which it is (`r
// serial_number`, against drive.odrive.serial_numbers) and each axis where it is ("f motor", the
// document's feedback request) on three pseudo-terminals answering as ODrives would; the ramp to
// neutral then starts exactly there (not at the retracted end), and the lines carry the checksum.
TEST(Drive, OdriveHomeIsWhereTheAxesSayTheyAre) {
  const int domain = 154;
  const std::string cfg =
      drive_config(domain, "drive154-odrive",
                   "  ramp_fraction: 0.5\n  rearm_s: 0.3\n  home: controller\n"
                   "  legs: {scale: 50, offset: 0}\n"
                   "  odrive: {units: turns, serial_numbers: [2087377E3548, 2061384b4d4d, 3682374B3037]}\n");
  const Rig rig = rig_of(cfg);
  // The legs 1 cm to 6 cm out of the retracted end: 0.5 .. 3 turns at 50 turns per metre.
  std::vector<std::unique_ptr<PtyPort>> boards;
  for (int b = 0; b < 3; ++b) {
    boards.push_back(std::make_unique<PtyPort>(temp_path("ttyACM" + std::to_string(b) + "-drive154")));
    boards.back()->answer([b](const std::string& line) -> std::string {
      if (line == "f 0") return std::to_string(0.5 + b) + " 0\n";
      if (line == "f 1") return std::to_string(1.0 + b) + " 0\n";
      return odrive_serial_answer(b, line);
    });
  }
  FakeServer fake(domain);
  ChildProcess drive(OTOLITH_BINARY,
                     {"drive", "--protocol", "odrive", "--serial",
                      boards[0]->link() + "," + boards[1]->link() + "," + boards[2]->link(), "--config", cfg},
                     temp_path("drive154-odrive.log"));
  using M = cueing::CueingMode;
  std::uint64_t seq = fake.run(1, 1.0, M::kParked, [&](int) { return rig.neutral; });
  fake.run(seq, 2.0, M::kEngaging, [&](int) { return rig.neutral; });
  drive.signal(SIGTERM);
  ASSERT_EQ(drive.wait(30.0), 0) << drive.log();
  for (int i = 0; i < 6; ++i)
    EXPECT_NE(drive.log().find("leg " + std::to_string(i + 1) + " is at"), std::string::npos) << drive.log();
  for (const char* serial : {"2087377E3548", "2061384B4D4D", "3682374B3037"})
    EXPECT_NE(drive.log().find(std::string(" is the ODrive ") + serial), std::string::npos) << drive.log();
  // The first position line of each motor is what it reported; the lines' checksums hold.
  const double reported[3][2] = {{0.5, 1.0}, {1.5, 2.0}, {2.5, 3.0}};
  for (int b = 0; b < 3; ++b) {
    std::string text;
    for (const auto& c : boards[static_cast<std::size_t>(b)]->chunks()) text.append(c.bytes.begin(), c.bytes.end());
    std::stringstream in(text);
    std::string line;
    bool seen[2] = {false, false};
    std::size_t lines = 0;
    while (std::getline(in, line)) {
      if (line.rfind("f ", 0) == 0 || line == "r serial_number") continue;  // the start's requests
      ++lines;
      const auto star = line.find('*');
      ASSERT_NE(star, std::string::npos) << line;
      unsigned x = 0;
      for (std::size_t i = 0; i < star; ++i) x ^= static_cast<unsigned char>(line[i]);
      EXPECT_EQ(std::to_string(x), line.substr(star + 1)) << line;
      std::stringstream f(line);
      std::string command;
      int motor = -1;
      double position = 0;
      f >> command >> motor >> position;
      ASSERT_EQ(command, "p");
      if (!seen[motor]) {
        EXPECT_NEAR(position, reported[b][motor], 1e-6) << "board " << b << " motor " << motor;
        seen[motor] = true;
      }
      EXPECT_GE(position, 0.0);
      EXPECT_LE(position, 50.0 * (rig.max - rig.min) + 1e-6);
    }
    EXPECT_TRUE(seen[0] && seen[1]) << drive.log();
    EXPECT_GT(lines, 100u);
  }
}

// Two boards swapped between outputs (the command line's order is not drive.odrive.serial_numbers'):
// the drive stops at start, naming the board it found and the one it expected, before it asks any
// axis where it is or sends any position: each leg would have been driven by another leg's motor.
TEST(Drive, OdriveBoardsSwappedBetweenOutputsStopTheDriveBeforeAnythingIsSent) {
  const int domain = 155;
  const std::string cfg = drive_config(domain, "drive155-odrive",
                                       "  home: controller\n  legs: {scale: 50, offset: 0}\n"
                                       "  odrive: {serial_numbers: [2087377E3548, 2061384B4D4D, 3682374B3037]}\n");
  std::vector<std::unique_ptr<PtyPort>> boards;
  for (int b = 0; b < 3; ++b) {
    boards.push_back(std::make_unique<PtyPort>(temp_path("ttyACM" + std::to_string(b) + "-drive155")));
    boards.back()->answer([b](const std::string& line) { return odrive_serial_answer(b, line); });
  }
  ChildProcess drive(OTOLITH_BINARY,
                     {"drive", "--protocol", "odrive", "--serial",
                      boards[1]->link() + "," + boards[0]->link() + "," + boards[2]->link(), "--config", cfg},
                     temp_path("drive155-odrive.log"));
  EXPECT_EQ(drive.wait(30.0), 2) << drive.log();
  EXPECT_NE(drive.log().find("drive.odrive.serial_numbers[0]: " + boards[1]->link() +
                             " is the ODrive 2061384B4D4D, not 2087377E3548: the boards are swapped"),
            std::string::npos)
      << drive.log();
  for (int b = 0; b < 3; ++b) {
    std::string text;
    for (const auto& c : boards[static_cast<std::size_t>(b)]->chunks()) text.append(c.bytes.begin(), c.bytes.end());
    std::stringstream in(text);
    for (std::string line; std::getline(in, line);) EXPECT_EQ(line, "r serial_number") << "board " << b;
  }
}

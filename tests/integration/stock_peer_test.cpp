// Stock DDS peers (issue 26): a ROS 2 node's DDS with no configuration at all — Cyclone DDS as
// rmw_cyclonedds runs it without CYCLONEDDS_URI (tests/peer/cyclone_peer.c --network stock), Fast
// DDS as rmw_fastrtps runs it (tests/peer/ros2_fastdds_peer.cpp without a profile) — finds the
// server on the shipped default profile (the one config/otolith.yaml names), both ways, with
// samples counted.
//
// Each test moves its own process into a network namespace of its own shaped like a computer on a
// network: lo (without the MULTICAST flag, as Linux sets it up) and an Ethernet-like interface with
// an address and the default route (one end of a veth pair whose other end is in the same
// namespace: nothing can leave it). Stock Cyclone then picks that interface, not loopback, and
// stock Fast DDS announces that address and not loopback, as on a real computer — which is why
// the unicast-only UDP profile met neither (the two control tests; in the suite's own namespace,
// loopback only, Fast DDS was found). The rig profile (config/dds-rig.xml) is checked between two
// such namespaces joined by a veth pair: two computers on a rig network. Domains 165-169.
#include <gtest/gtest.h>

#include <sched.h>
#include <signal.h>
#include <stdlib.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "dds_harness.hpp"
#include "server/config/server_config.hpp"

using namespace otolith::testing;

namespace {

bool sh(const std::string& command) {
  return std::system(command.c_str()) == 0;
}

/// The network namespace of /proc/<process> ("self" or a pid), empty if it cannot be read.
std::string network_namespace(const std::string& process) {
  char target[128] = {};
  const ssize_t n = ::readlink(("/proc/" + process + "/ns/net").c_str(), target, sizeof target - 1);
  return n > 0 ? std::string(target, static_cast<std::size_t>(n)) : std::string();
}

/// Moves this process into a fresh network namespace shaped like a networked computer (see the top
/// of the file). Empty on success, else why not (the test is then skipped).
std::string enter_networked_host_namespace(const std::string& address) {
  if (::unshare(CLONE_NEWNET) != 0) return std::string("unshare(CLONE_NEWNET): ") + std::strerror(errno);
  const std::string setup =
      "ip link set lo up && ip link add eth0 type veth peer name eth0-wire && "
      "ip addr add " +
      address +
      "/24 dev eth0 && ip link set eth0 up && "
      "ip link set eth0-wire up && ip route add default via " +
      address.substr(0, address.rfind('.')) + ".254 dev eth0";
  if (!sh(setup)) return "ip: cannot set up the namespace's interfaces (iproute2, veth)";
  return "";
}

/// The DDS profile the shipped configuration uses (config/otolith.yaml's dds.profile_file).
std::string shipped_profile() {
  return otolith::server::load_config(OTOLITH_SOURCE_DIR "/config/otolith.yaml").dds.profile_file;
}

/// The profile as shipped before issue 26: dds-loopback.xml without the SPDP multicast group.
std::string unicast_only_profile() {
  std::ifstream shipped(OTOLITH_SOURCE_DIR "/config/dds-loopback.xml");
  std::string xml((std::istreambuf_iterator<char>(shipped)), std::istreambuf_iterator<char>());
  const auto from = xml.find("<metatrafficMulticastLocatorList>");
  const auto to = xml.find("</metatrafficMulticastLocatorList>");
  EXPECT_TRUE(from != std::string::npos && to != std::string::npos);
  if (from == std::string::npos || to == std::string::npos) return "";
  xml.erase(from, to + std::strlen("</metatrafficMulticastLocatorList>") - from);
  return write_temp_file("unicast-only.xml", xml);
}

/// The peer's last stdout line: {"published": N, "received": M, ...}.
nlohmann::json peer_summary(const std::string& stdout_path) {
  std::ifstream in(stdout_path);
  std::string line, last;
  while (std::getline(in, line))
    if (!line.empty()) last = line;
  return nlohmann::json::parse(last, nullptr, false);
}

struct CommandCounts {
  int rows = 0, active = 0;
  double min_pitch_after_onset = 0.0;  // rad, after the peer's braking onset (2 s into its run)
};

/// cyclone_peer --record CSV: recv_ns,sequence_number,stamp_ns,source_stamp_ns,mode,x,y,z,roll,pitch,...
CommandCounts count_commands(const std::string& csv, std::int64_t peer_start_ns) {
  CommandCounts c;
  std::ifstream in(csv);
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line)) {
    std::stringstream s(line);
    std::string cell;
    std::vector<double> v;
    while (std::getline(s, cell, ',')) v.push_back(std::stod(cell));
    if (v.size() < 10) continue;
    ++c.rows;
    if (static_cast<int>(v[4]) == 2) ++c.active;
    if ((v[0] - static_cast<double>(peer_start_ns)) * 1e-9 > 2.5)
      c.min_pitch_after_onset = std::min(c.min_pitch_after_onset, v[9]);
  }
  return c;
}

/// The stock Cyclone peer braking against a server on `profile_file`; its summary and commands.
struct CycloneRun {
  nlohmann::json summary;
  CommandCounts commands;
  std::string server_log, peer_log;
};

CycloneRun run_stock_cyclone(int domain, const std::string& profile_file, double duration_s) {
  CycloneRun r;
  const std::string config =
      write_temp_file("stock-" + std::to_string(domain) + ".yaml",
                      "dds:\n  domain: " + std::to_string(domain) + "\n  profile_file: " + profile_file +
                          "\n  profile: otolith_loopback\nhttp:\n  listen: \"\"\nengage:\n  engage_time_s: 0.3\n");
  ChildProcess server(OTOLITH_BINARY, serve_args(config), temp_path("stock-serve-" + std::to_string(domain) + ".log"));
  {
    Observer observer(domain);  // the server is up: its commands are on the wire
    EXPECT_TRUE(wait_until([&] { return !observer.commands().empty(); }, 15.0)) << server.log();
  }
  const std::string csv = temp_path("stock-peer-" + std::to_string(domain) + ".csv");
  const std::string out = temp_path("stock-peer-" + std::to_string(domain) + ".out");
  const std::int64_t start = otolith::server::monotonic_ns();
  {
    // stdout (the summary) to a file through sh; the peer's stderr to its log.
    // Cyclone's stock configuration: no CYCLONEDDS_URI, taken from the peer's environment only.
    ChildProcess peer("/usr/bin/env",
                      {"-u", "CYCLONEDDS_URI", "/bin/sh", "-c", std::string("exec \"$0\" \"$@\" > ") + out,
                       OTOLITH_CYCLONE_PEER, "--network", "stock", "--domain", std::to_string(domain), "--duration",
                       std::to_string(duration_s), "--publish", "brake", "--record", csv},
                      temp_path("stock-peer-" + std::to_string(domain) + ".log"));
    EXPECT_EQ(peer.wait(duration_s + 20.0), 0) << peer.log();
    r.peer_log = peer.log();
  }
  server.signal(SIGTERM);
  EXPECT_EQ(server.wait(40.0), 0) << server.log();
  r.server_log = server.log();
  r.summary = peer_summary(out);
  r.commands = count_commands(csv, start);
  return r;
}

}  // namespace

TEST(StockPeers, CycloneDdsWithItsDefaultConfigurationFindsTheServerBothWays) {
  if (std::string(OTOLITH_CYCLONE_PEER).empty()) GTEST_SKIP() << "Cyclone DDS not installed: peer not built";
  const std::string why = enter_networked_host_namespace("10.87.0.1");
  if (!why.empty()) GTEST_SKIP() << why;
  const CycloneRun r = run_stock_cyclone(165, shipped_profile(), 8.0);
  ASSERT_TRUE(r.summary.is_object()) << r.peer_log;
  // Peer -> server: it published the drive, the server engaged on it (the only input there is) and
  // pitched the platform nose down when the peer braked at 6 m/s².
  EXPECT_GT(r.summary["published"].get<int>(), 1000);
  EXPECT_GT(r.commands.active, 200) << r.server_log;
  EXPECT_LT(r.commands.min_pitch_after_onset, -3.0 * M_PI / 180);
  // Server -> peer: ~100 Hz for most of 8 s (the server ran first: discovery at the peer's start).
  EXPECT_GT(r.summary["received"].get<int>(), 400);
  EXPECT_EQ(r.summary["received"].get<int>(), r.commands.rows);
}

TEST(StockPeers, UnicastOnlyProfileNeverMeetsStockCycloneDds) {
  // The control: the profile as shipped before issue 26 (UDP on 127.0.0.1, unicast discovery only)
  // in the same namespace — 0 samples either way, as reported. Without it the test above could
  // pass because Cyclone happened to pick loopback.
  if (std::string(OTOLITH_CYCLONE_PEER).empty()) GTEST_SKIP() << "Cyclone DDS not installed: peer not built";
  const std::string why = enter_networked_host_namespace("10.87.1.1");
  if (!why.empty()) GTEST_SKIP() << why;
  const CycloneRun r = run_stock_cyclone(166, unicast_only_profile(), 5.0);
  ASSERT_TRUE(r.summary.is_object()) << r.peer_log;
  EXPECT_GT(r.summary["published"].get<int>(), 500);
  EXPECT_EQ(r.summary["received"].get<int>(), 0);
  EXPECT_EQ(r.commands.rows, 0);
  EXPECT_EQ(r.server_log.find("following publisher"), std::string::npos) << r.server_log;
}

namespace {

struct FastDdsRun {
  int active = 0;            // the server's ACTIVE commands: it engaged on the node's Imu, its only input
  int pose = 0, joints = 0;  // the server's ROS 2 outputs the node received
  std::string server_log;
};

/// A stock Fast DDS ROS 2 node (no profile: Fast DDS's defaults, as rmw_fastrtps) braking for 6 s
/// against a server with dds.input: ros2_imu and its ROS 2 outputs on, on `profile_file`.
FastDdsRun run_stock_fastdds(int domain, const std::string& profile_file) {
  FastDdsRun r;
  const std::string config = write_temp_file(
      "stock-fastdds-" + std::to_string(domain) + ".yaml",
      "dds:\n  domain: " + std::to_string(domain) + "\n  profile_file: " + profile_file +
          "\n  profile: otolith_loopback\n  input: ros2_imu\n  ros2:\n    imu_topic: /imu\n    publish: true\n"
          "http:\n  listen: \"\"\nengage:\n  engage_time_s: 0.3\n");
  ChildProcess server(OTOLITH_BINARY, serve_args(config),
                      temp_path("stock-fastdds-serve-" + std::to_string(domain) + ".log"));
  Observer observer(domain);
  EXPECT_TRUE(wait_until([&] { return !observer.commands().empty(); }, 15.0)) << server.log();
  const std::string outputs = temp_path("stock-fastdds-outputs-" + std::to_string(domain) + ".csv");
  {
    // The node without the tests' profile, as it comes. Taken from its environment only (env -u):
    // unsetenv() here, with the Observer's Fast DDS threads running, raced their getenv() (a
    // "double free or corruption" abort, once).
    ChildProcess peer("/usr/bin/env",
                      {"-u", "OTOLITH_LOOPBACK_PROFILE", "-u", "FASTRTPS_DEFAULT_PROFILES_FILE",
                       OTOLITH_ROS2_FASTDDS_PEER, "--domain", std::to_string(domain), "--manoeuvre", "brake", "--rest",
                       "1", "--duration", "6", "--record-outputs", outputs},
                      temp_path("stock-fastdds-peer-" + std::to_string(domain) + ".log"));
    EXPECT_EQ(peer.wait(40.0), 0) << peer.log();
  }
  server.signal(SIGTERM);
  EXPECT_EQ(server.wait(40.0), 0) << server.log();
  r.server_log = server.log();
  for (const auto& c : observer.commands())
    if (c.message.mode == otolith::cueing::CueingMode::kActive) ++r.active;
  std::ifstream in(outputs);
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("pose,", 0) == 0) ++r.pose;
    if (line.rfind("joints,", 0) == 0) ++r.joints;
  }
  return r;
}

}  // namespace

TEST(StockPeers, FastDdsWithItsDefaultConfigurationFindsTheServerBothWays) {
  // A ROS 2 node on rmw_fastrtps as it comes (UDP on every interface, shared memory, multicast
  // discovery) and run by the same user: the Imu in, the server's ROS 2 outputs back.
  const std::string why = enter_networked_host_namespace("10.87.2.1");
  if (!why.empty()) GTEST_SKIP() << why;
  const FastDdsRun r = run_stock_fastdds(167, shipped_profile());
  EXPECT_GT(r.active, 200) << r.server_log;  // engaged on the node's Imu: ~100 Hz over 5 s of braking
  EXPECT_GT(r.pose, 300);                    // the platform's pose at 100 Hz for most of the 6 s
  EXPECT_GT(r.joints, 300);
}

TEST(StockPeers, UdpOnlyProfileNeverMeetsStockFastDdsOnANetworkedComputer) {
  // The control for the test above: dds-loopback.xml (UDP on 127.0.0.1, no shared memory). The
  // node announces its network address only, which a transport bound to 127.0.0.1 may not use
  // (Fast DDS 2.9), so nothing flows either way. Shared memory is why the default has it.
  const std::string why = enter_networked_host_namespace("10.87.3.1");
  if (!why.empty()) GTEST_SKIP() << why;
  const FastDdsRun r = run_stock_fastdds(168, OTOLITH_SOURCE_DIR "/config/dds-loopback.xml");
  EXPECT_EQ(r.active, 0) << r.server_log;
  EXPECT_EQ(r.pose, 0);
}

TEST(StockPeers, RigProfileReachesAStockCycloneNodeOnAnotherComputer) {
  // Two computers on a rig network: this process's namespace (the server, config/dds-rig.xml with
  // its placeholder address replaced by this computer's, 10.88.0.1) and a second namespace (a stock
  // Cyclone DDS node, 10.88.0.2) joined by a veth pair, the rig's cable. The node picks its one
  // network interface by itself; discovery is multicast on the rig network.
  if (std::string(OTOLITH_CYCLONE_PEER).empty()) GTEST_SKIP() << "Cyclone DDS not installed: peer not built";
  if (::unshare(CLONE_NEWNET) != 0) GTEST_SKIP() << "unshare(CLONE_NEWNET): " << std::strerror(errno);
  ASSERT_TRUE(sh("ip link set lo up"));
  const int domain = 169;
  const std::string go = temp_path("rig-go"), out = temp_path("rig-peer.out"), csv = temp_path("rig-peer.csv");
  // The other computer (Cyclone's stock configuration: no CYCLONEDDS_URI in its environment): waits (bounded) for its
  // end of the cable and for the server, then runs.
  const std::string other =
      "ip link set lo up; for i in $(seq 1 300); do ip link show rig1 >/dev/null 2>&1 && break; sleep 0.05; done; "
      "ip addr add 10.88.0.2/24 dev rig1 && ip link set rig1 up || exit 3; "
      "for i in $(seq 1 600); do [ -e \"$1\" ] && break; sleep 0.05; done; [ -e \"$1\" ] || exit 4; "
      "exec \"$2\" --network stock --domain " +
      std::to_string(domain) + " --duration 8 --publish brake --record \"$3\" > \"$4\"";
  ChildProcess peer("/usr/bin/env",
                    {"-u", "CYCLONEDDS_URI", "/usr/bin/unshare", "-n", "/bin/sh", "-c", other, "sh", go,
                     OTOLITH_CYCLONE_PEER, csv, out},
                    temp_path("rig-peer.log"));
  // The veth's far end goes into the other computer's namespace, which is its own only once its
  // unshare has run: before that, `netns PID` put rig1 in this process's namespace, and the other
  // computer waited 15 s for it in vain ("Cannot find device rig1", twice in a row under load).
  const std::string ours = network_namespace("self");
  ASSERT_TRUE(wait_until(
      [&] {
        const std::string theirs = network_namespace(std::to_string(peer.pid()));
        return !theirs.empty() && theirs != ours;
      },
      10.0))
      << "the other computer's namespace: " << peer.log();
  ASSERT_TRUE(sh("ip link add rig0 type veth peer name rig1 netns " + std::to_string(peer.pid()) +
                 " && ip addr add 10.88.0.1/24 dev rig0 && ip link set rig0 up"))
      << "veth into the second namespace";
  std::ifstream shipped(OTOLITH_SOURCE_DIR "/config/dds-rig.xml");
  std::string xml((std::istreambuf_iterator<char>(shipped)), std::istreambuf_iterator<char>());
  const auto at = xml.find("<address>192.0.2.10</address>");
  ASSERT_NE(at, std::string::npos);
  xml.replace(at, std::strlen("<address>192.0.2.10</address>"), "<address>10.88.0.1</address>");
  const std::string config = write_temp_file(
      "rig.yaml", "dds:\n  domain: 169\n  profile_file: " + write_temp_file("dds-rig.xml", xml) +
                      "\n  profile: otolith_rig\nhttp:\n  listen: \"\"\nengage:\n  engage_time_s: 0.3\n");
  ChildProcess server(OTOLITH_BINARY, serve_args(config), temp_path("rig-serve.log"));
  {
    Observer observer(domain);  // on this computer, over loopback (the rig profile keeps 127.0.0.1)
    ASSERT_TRUE(wait_until([&] { return !observer.commands().empty(); }, 15.0)) << server.log();
  }
  const std::int64_t start = otolith::server::monotonic_ns();
  write_temp_file("rig-go", "");
  EXPECT_EQ(peer.wait(40.0), 0) << peer.log();
  server.signal(SIGTERM);
  EXPECT_EQ(server.wait(40.0), 0) << server.log();
  const nlohmann::json summary = peer_summary(out);
  ASSERT_TRUE(summary.is_object()) << peer.log();
  const CommandCounts commands = count_commands(csv, start);
  EXPECT_GT(summary["published"].get<int>(), 1000);
  EXPECT_GT(summary["received"].get<int>(), 400);   // server -> the other computer
  EXPECT_GT(commands.active, 200) << server.log();  // the other computer -> server: engaged on its drive
  EXPECT_LT(commands.min_pitch_after_onset, -3.0 * M_PI / 180);
}

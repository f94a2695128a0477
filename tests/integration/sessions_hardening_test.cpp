// Issue 26, the session files, through the real binary: what an attacker or a bad disk puts into
// http.sessions_dir never reaches outside it, never stops the start, and costs neither time nor
// memory; what the operator writes there (markers) survives kill -9 and is checked first.
// Domains 160-169, ports 18460-18469.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "dds_harness.hpp"
#include "http_client.hpp"
#include "server/mcap/mcap_reader.hpp"
#include "server/mcap/mcap_writer.hpp"
#include "vehicle_publisher.hpp"

using namespace otolith;
using namespace otolith::testing;
using cueing::CueingMode;
namespace fs = std::filesystem;
using nlohmann::json;

namespace {
constexpr const char* kHeader =
    "t,mode,algorithm,fv_x,fv_y,fv_z,wv_x,wv_y,wv_z,fp_x,fp_y,fp_z,wp_x,wp_y,wp_z,x,y,z,roll,pitch,yaw,"
    "vx,vy,vz,droll,dpitch,dyaw,ax,ay,az,ddroll,ddpitch,ddyaw,limiter_active\n";

std::string row(double t, const std::string& mode = "ACTIVE", const std::string& algorithm = "classical") {
  std::string r = std::to_string(t) + "," + mode + "," + algorithm;
  for (int i = 0; i < 30; ++i) r += i == 2 || i == 8 ? ",-9.80665" : ",0";
  return r + ",0\n";
}

std::string read(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}
void write(const std::string& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

/// A fresh sessions directory as the service would have it (owned by us, 0755).
std::string fresh_dir(const std::string& name) {
  const std::string dir = temp_path(name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  ::chmod(dir.c_str(), 0755);
  return dir;
}

/// A closed session as the recorder writes it: CSV and complete sidecar (rows at t0 + k/100).
void closed_session(const std::string& dir, const std::string& id, double t0, int rows) {
  std::string csv = kHeader;
  for (int k = 0; k < rows; ++k) csv += row(t0 + k * 0.01);
  write(dir + "/" + id + ".csv", csv);
  json sidecar = {{"id", id},
                  {"start", "2025-01-01T00:00:00Z"},
                  {"duration_s", (rows - 1) * 0.01},
                  {"algorithms", {"classical"}},
                  {"samples", rows},
                  {"rows", rows},
                  {"truncated", false},
                  {"truncated_reason", ""},
                  {"recovered", false},
                  {"complete", true},
                  {"notes", json::array()}};
  write(dir + "/" + id + ".json", sidecar.dump(2));
}

std::string config(int domain, int port, const std::string& dir, const std::string& extra = "") {
  return test_config(domain,
                     "loop:\n  input_timeout_ms: 400\nengage:\n  engage_time_s: 0.3\nhttp:\n  listen: 127.0.0.1:" +
                         std::to_string(port) + "\n  sessions_dir: " + dir + "\n" + extra);
}

bool answers(int port) {
  try {
    return get(port, "/api/status").status == 200;
  } catch (...) {
    return false;
  }
}

/// A line of /proc/PID/status or /proc/PID/io ("VmHWM:", "rchar:") as a number (kB for Vm*).
std::uint64_t proc_value(pid_t pid, const std::string& file, const std::string& key) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/" + file);
  std::string line;
  while (std::getline(in, line))
    if (line.rfind(key, 0) == 0) return std::stoull(line.substr(key.size()));
  return ~0ULL;
}

std::string escaped_for_test(const std::string& bytes) {
  std::string out;
  for (const char ch : bytes) {
    const auto c = static_cast<unsigned char>(ch);
    char hex[8];
    std::snprintf(hex, sizeof hex, "\\x%02x", c);
    out += c >= 0x20 && c < 0x7f ? std::string(1, ch) : std::string(hex);
  }
  return out;
}

bool complete_mcap(const std::string& bytes) {
  try {
    return mcap::parse_mcap(bytes, "download").complete;
  } catch (const mcap::McapError&) {
    return false;
  }
}
}  // namespace

TEST(SessionsHardening, SymbolicLinksInTheSessionsDirectoryAreNeverFollowed) {
  const int domain = 160, port = 18460;
  const std::string dir = fresh_dir("sessions-160");
  // GIVEN files outside the directory, and links to them planted inside under session names
  const std::string precious = "precious data\nwithout a final newline";
  std::vector<std::string> victims;
  for (const char* v : {"a", "b", "c", "d"}) {
    victims.push_back(temp_path(std::string("victim-160-") + v));
    write(victims.back(), precious);
  }
  fs::create_symlink(victims[0], dir + "/a.csv");
  fs::create_symlink(victims[1], dir + "/20250101-000000.csv");  // a crashed session's CSV, say
  // a real crashed session (no sidecar: recovered at start-up), its sidecar's temporary a link
  write(dir + "/20250101-000002.csv", std::string(kHeader) + row(1.0) + row(1.01) + "1.02,ACT");
  fs::create_symlink(victims[2], dir + "/20250101-000002.json.tmp");
  // a closed session whose MCAP is a link
  closed_session(dir, "20250101-000003", 5.0, 10);
  fs::create_symlink(victims[3], dir + "/20250101-000003.mcap");

  ChildProcess server(OTOLITH_BINARY, serve_args(config(domain, port, dir)), temp_path("serve160.log"));
  ASSERT_TRUE(wait_until([&] { return answers(port); }, 30.0)) << server.log();
  // THEN nothing outside the directory changed (today: a, b truncated to their last newline, c
  // overwritten with the recovered session's sidecar)
  for (const auto& v : victims) EXPECT_EQ(read(v), precious) << v;
  // AND the real sessions are listed, the links are not
  const json sessions = get(port, "/api/sessions").js();
  ASSERT_TRUE(sessions.is_array()) << sessions.dump();
  std::vector<std::string> ids;
  for (const auto& s : sessions) ids.push_back(s["id"]);
  std::sort(ids.begin(), ids.end());  // (listed by their start: the closed one's sidecar says 00:00:00)
  EXPECT_EQ(ids, (std::vector<std::string>{"20250101-000002", "20250101-000003"})) << sessions.dump();
  for (const auto& s : sessions)
    if (s["id"] == "20250101-000003") EXPECT_EQ(s["mcap"], false) << s.dump();
  EXPECT_EQ(read(dir + "/20250101-000002.csv"), std::string(kHeader) + row(1.0) + row(1.01));  // trimmed
  EXPECT_TRUE(fs::is_regular_file(fs::symlink_status(dir + "/20250101-000002.json")));
  EXPECT_NE(server.log().find("symbolic link"), std::string::npos) << server.log();
  server.signal(SIGTERM);
  EXPECT_EQ(server.wait(40.0), 0) << server.log();
}

TEST(SessionsHardening, ASessionsDirectoryOfAnotherUserOrWritableByOthersIsRefused) {
  const int domain = 161;
  struct Case {
    std::string name, says;
    std::function<void(const std::string&)> spoil;
  };
  const std::string good = fresh_dir("sessions-161-target");
  const std::vector<Case> cases = {
      {"owner", "owned by", [](const std::string& d) { ASSERT_EQ(::chown(d.c_str(), 65534, 65534), 0); }},
      {"others", "writable by", [](const std::string& d) { ::chmod(d.c_str(), 0777); }},
      {"group", "writable by", [](const std::string& d) { ::chmod(d.c_str(), 0775); }},
      {"link", "symbolic link",
       [&](const std::string& d) {
         fs::remove(d);
         fs::create_symlink(good, d);
       }},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    const std::string dir = fresh_dir("sessions-161-" + c.name);
    c.spoil(dir);
    ChildProcess server(OTOLITH_BINARY,
                        serve_args(test_config(domain, "http:\n  listen: \"\"\n  sessions_dir: " + dir + "\n")),
                        temp_path("serve161-" + c.name + ".log"));
    EXPECT_EQ(server.wait(30.0), 2) << server.log();
    const std::string log = server.log();
    EXPECT_NE(log.find("http.sessions_dir"), std::string::npos) << log;
    EXPECT_NE(log.find(c.says), std::string::npos) << log;
    EXPECT_EQ(log.find("serving on DDS"), std::string::npos) << log;
  }
  // A directory the server creates itself is the service user's, 0750 whatever the umask.
  const std::string created = temp_path("sessions-161-created");
  fs::remove_all(created);
  ChildProcess server(OTOLITH_BINARY,
                      serve_args(test_config(domain, "http:\n  listen: \"\"\n  sessions_dir: " + created + "\n")),
                      temp_path("serve161-created.log"));
  ASSERT_TRUE(wait_until([&] { return server.log().find("serving on DDS") != std::string::npos; }, 30.0))
      << server.log();
  struct stat st {};
  ASSERT_EQ(::stat(created.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0750u);
  server.signal(SIGTERM);
  EXPECT_EQ(server.wait(40.0), 0) << server.log();
}

TEST(SessionsHardening, ANonUtf8FileNameOrByteInASessionCsvDoesNotStopTheStart) {
  const int domain = 162, port = 18462;
  const std::string dir = fresh_dir("sessions-162");
  write(dir + "/\xff\xfe.csv", std::string(kHeader) + row(1.0) + row(1.01));
  write(dir + "/20250101-000004.csv", std::string(kHeader) +
                                          row(2.0, "ACTIVE",
                                              "class\xff"
                                              "ical") +
                                          row(2.01));
  for (int attempt = 0; attempt < 2; ++attempt) {  // and again, with the sidecar now written
    SCOPED_TRACE(attempt);
    ChildProcess server(OTOLITH_BINARY, serve_args(config(domain, port, dir)), temp_path("serve162.log"));
    // today: exit 1 at once (json type_error 316 writing the recovered sidecar), and again under
    // Restart=on-failure
    ASSERT_TRUE(wait_until([&] { return answers(port) || !server.running(); }, 30.0)) << server.log();
    ASSERT_TRUE(server.running()) << server.log();
    const Reply r = get(port, "/api/sessions");
    ASSERT_EQ(r.status, 200u);
    const json sessions = r.js();
    ASSERT_TRUE(sessions.is_array() && sessions.size() == 1) << r.body;
    EXPECT_EQ(sessions[0]["id"], "20250101-000004");
    EXPECT_EQ(sessions[0]["algorithms"][0], "class\xef\xbf\xbdical");  // U+FFFD for the byte
    EXPECT_EQ(sessions[0]["rows"], 2);
    server.signal(SIGTERM);
    EXPECT_EQ(server.wait(40.0), 0) << server.log();
  }
  EXPECT_TRUE(fs::exists(dir + "/\xff\xfe.csv"));  // not a session's name: left alone
}

TEST(SessionsHardening, AMarkerPostedJustBeforeKill9IsKept) {
  const int domain = 163, port = 18463;
  const std::string dir = fresh_dir("sessions-163");
  Observer observer(domain);
  Publisher vehicle(domain, "vehicle-163");
  {
    ChildProcess server(OTOLITH_BINARY, serve_args(config(domain, port, dir)), temp_path("serve163.log"));
    ASSERT_TRUE(wait_until([&] { return answers(port); }, 20.0)) << server.log();
    engage(observer, vehicle);
    const Reply marked = post(port, "/api/markers", R"({"text": "cone 3 hit"})");
    ASSERT_EQ(marked.status, 200u) << marked.body;
    for (int k = 0; k < 100; ++k) {  // one more second of the session
      vehicle.send(0.5);
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    server.signal(SIGKILL);
    ASSERT_EQ(server.wait(10.0), -SIGKILL);
  }
  ChildProcess again(OTOLITH_BINARY, serve_args(config(domain, port, dir)), temp_path("serve163b.log"));
  ASSERT_TRUE(wait_until([&] { return answers(port); }, 20.0)) << again.log();
  const json sessions = get(port, "/api/sessions").js();
  ASSERT_TRUE(sessions.is_array() && sessions.size() == 1) << sessions.dump();
  EXPECT_EQ(sessions[0]["recovered"], true);
  // today: notes_count 0, the marker is gone
  EXPECT_EQ(sessions[0]["notes_count"], 1) << sessions.dump();
  const json one = get(port, "/api/sessions/" + sessions[0]["id"].get<std::string>()).js();
  ASSERT_EQ(one["notes"].size(), 1u) << one.dump();
  EXPECT_EQ(one["notes"][0]["text"], "cone 3 hit");
  EXPECT_TRUE(one["notes"][0]["t_s"].is_number()) << one.dump();
  again.signal(SIGTERM);
  EXPECT_EQ(again.wait(40.0), 0) << again.log();
}

// Issue 26: a marker's sidecar is written and fsynced off the thread that serves the API. While the
// write waits on a slow disk (the note_write failpoint holds every one 4 s), GET /api/status is
// answered before the marker's write has reached the file; the marker is answered once it has.
TEST(SessionsHardening, TheApiAnswersWhileAMarkersSidecarWriteIsSlow) {
  const int domain = 167, port = 18467;
  const std::string dir = fresh_dir("sessions-167");
  Observer observer(domain);
  Publisher vehicle(domain, "vehicle-167");
  const auto marker_on_disk = [&] {  // in the session's (incomplete) sidecar
    for (const auto& entry : fs::directory_iterator(dir))
      if (entry.path().extension() == ".json" && read(entry.path().string()).find("cone 7 hit") != std::string::npos)
        return true;
    return false;
  };
  setenv("OTOLITH_FAILPOINT", "note_write:4", 1);
  ChildProcess server(OTOLITH_BINARY, serve_args(config(domain, port, dir)), temp_path("serve167.log"));
  unsetenv("OTOLITH_FAILPOINT");
  ASSERT_TRUE(wait_until([&] { return answers(port); }, 20.0)) << server.log();
  engage(observer, vehicle);
  std::atomic<bool> answered{false};
  Reply marked;
  std::thread poster([&] {
    marked = post(port, "/api/markers", R"({"text": "cone 7 hit"})");
    answered.store(true);
  });
  struct JoinAtExit {
    std::thread& thread;
    ~JoinAtExit() {
      if (thread.joinable()) thread.join();
    }
  } join_poster{poster};
  // The vehicle goes on (the session stays open) until the server says the write waits.
  bool waiting = false;
  for (int k = 0; k < 1000 && !waiting; ++k) {
    vehicle.send(0.5);
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    waiting = server.log().find("failpoint note_write") != std::string::npos;
  }
  ASSERT_TRUE(waiting) << server.log();
  // THEN the API answers meanwhile (today: the status waits behind the marker's fsync on the HTTP
  // thread, and is answered only once the marker is in the file)
  vehicle.send(0.5);
  const Reply status = get(port, "/api/status");
  const bool marker_was_on_disk = marker_on_disk();
  EXPECT_EQ(status.status, 200u) << status.body;
  EXPECT_FALSE(marker_was_on_disk) << "the status was answered only after the marker's sidecar write";
  EXPECT_FALSE(answered.load());
  // AND the marker is answered once it is in the file (what kill -9 must not lose)
  for (int k = 0; k < 1500 && !answered.load(); ++k) {
    vehicle.send(0.5);
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  poster.join();
  EXPECT_EQ(marked.status, 200u) << marked.body;
  EXPECT_TRUE(marker_on_disk());
  EXPECT_EQ(get(port, "/api/markers").js()["markers"].size(), 1u);
  server.signal(SIGTERM);
  EXPECT_EQ(server.wait(40.0), 0) << server.log();
}

TEST(SessionsHardening, AfterADiskFullCloseTheMcapIsOfferedOnlyWhenItCanBeOpened) {
  const int domain = 164, port = 18464;
  const std::string dir = fresh_dir("sessions-164");
  Observer observer(domain);
  Publisher vehicle(domain, "vehicle-164");
  std::string id;
  {
    ChildProcess server(OTOLITH_BINARY, serve_args(config(domain, port, dir)), temp_path("serve164.log"));
    ASSERT_TRUE(wait_until([&] { return answers(port); }, 20.0)) << server.log();
    engage(observer, vehicle);
    // GIVEN a session whose MCAP has whole chunks on disk
    std::string mcap;
    for (int k = 0; k < 1000; ++k) {
      vehicle.send(1.0 + std::sin(k * 0.05));
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
      for (const auto& e : fs::directory_iterator(dir))
        if (e.path().extension() == ".mcap" && e.file_size() > 60000) mcap = e.path().string();
      if (!mcap.empty()) break;
    }
    ASSERT_FALSE(mcap.empty());
    // WHEN the disk fills up: no file of the server's can grow beyond 20 kB any more (smaller
    // than the MCAP already is, so its completion at close fails too)
    rlimit limit{20000, 20000};
    ASSERT_EQ(prlimit(server.pid(), RLIMIT_FSIZE, &limit, nullptr), 0);
    for (int k = 0; k < 200; ++k) {
      vehicle.send(1.0);
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    ASSERT_TRUE(wait_until(
        [&] {
          const json s = get(port, "/api/sessions").js();
          return s.is_array() && s.size() == 1 && s[0]["recording"] == false;
        },
        40.0))
        << server.log();
    const json s = get(port, "/api/sessions").js()[0];
    id = s["id"];
    const Reply file = get(port, "/api/sessions/" + id + "/session.mcap");
    // THEN an MCAP is offered only when it opens (today: offered, 200, and no reader opens it)
    if (s["mcap"] == true) {
      EXPECT_EQ(file.status, 200u);
      EXPECT_TRUE(complete_mcap(file.body)) << file.body.size() << " bytes, " << s.dump();
    } else {
      EXPECT_EQ(file.status, 404u) << file.body;
      EXPECT_NE(s.value("mcap_truncated_reason", "").find("next start"), std::string::npos) << s.dump();
    }
    server.signal(SIGTERM);
    EXPECT_EQ(server.wait(40.0), 0) << server.log();
  }
  // AND once there is room again, the next start completes it from its whole chunks
  ChildProcess again(OTOLITH_BINARY, serve_args(config(domain, port, dir)), temp_path("serve164b.log"));
  ASSERT_TRUE(wait_until([&] { return answers(port); }, 20.0)) << again.log();
  const json s = get(port, "/api/sessions").js()[0];
  EXPECT_EQ(s["mcap"], true) << s.dump();
  const Reply file = get(port, "/api/sessions/" + id + "/session.mcap");
  EXPECT_EQ(file.status, 200u);
  EXPECT_TRUE(complete_mcap(file.body)) << file.body.size();
  EXPECT_GT(mcap::parse_mcap(file.body, "download").messages.size(), 100u);
  again.signal(SIGTERM);
  EXPECT_EQ(again.wait(40.0), 0) << again.log();
}

TEST(SessionsHardening, NotesRefuseTimesOutsideTheSessionAndDisplayControlCharacters) {
  const int domain = 165, port = 18465;
  const std::string dir = fresh_dir("sessions-165");
  closed_session(dir, "20250101-000005", 12.0, 1001);  // t from 12 s to 22 s
  ChildProcess server(OTOLITH_BINARY, serve_args(config(domain, port, dir)), temp_path("serve165.log"));
  ASSERT_TRUE(wait_until([&] { return answers(port); }, 20.0)) << server.log();
  const std::string notes = "/api/sessions/20250101-000005/notes";
  auto note = [&](const json& body) { return post(port, notes, body.dump()); };
  // today: all of these are accepted (200) and kept
  for (const double t : {1e300, -1e300, 1e9, -5.0, 0.0, 30.0}) {
    const Reply r = note({{"text", "mark"}, {"t_s", t}});
    EXPECT_EQ(r.status, 400u) << t << ": " << r.body;
    EXPECT_EQ(r.js().value("field", ""), "t_s") << r.body;
  }
  for (const std::string text : {"\xe2\x80\xae"
                                 "evil",  // U+202E RIGHT-TO-LEFT OVERRIDE
                                 "a\xe2\x81\xa6"
                                 "b",                      // U+2066 LEFT-TO-RIGHT ISOLATE
                                 "zero\xe2\x80\x8bwidth",  // U+200B ZERO WIDTH SPACE
                                 "next\xc2\x85line",       // U+0085 NEXT LINE (a C1 control)
                                 "line\xe2\x80\xa8"
                                 "break",  // U+2028 LINE SEPARATOR
                                 "\xef\xbb\xbf"
                                 "bom"}) {  // U+FEFF
    const Reply r = note({{"text", text}, {"t_s", 15.0}});
    EXPECT_EQ(r.status, 400u) << escaped_for_test(text) << ": " << r.body;
    const Reply m = post(port, "/api/markers", json({{"text", text}}).dump());
    EXPECT_EQ(m.status, 400u) << m.body;  // the text is refused before "no session is recording"
  }
  // Ordinary text in any script, at a time inside the session (its ends included), is kept.
  for (const double t : {12.0, 15.5, 22.0})
    EXPECT_EQ(note({{"text", "virage à droite — ok ✓ 左"}, {"t_s", t}}).status, 200u);
  EXPECT_EQ(note({{"text", "whole session"}}).status, 200u);
  const json one = get(port, "/api/sessions/20250101-000005").js();
  EXPECT_EQ(one["notes"].size(), 4u) << one.dump();
  server.signal(SIGTERM);
  EXPECT_EQ(server.wait(40.0), 0) << server.log();
}

TEST(SessionsHardening, AGigabyteSparseMcapCostsNeitherMemoryNorAFullReadAtStartUp) {
  const int domain = 166, port = 18466;
  const std::string dir = fresh_dir("sessions-166");
  closed_session(dir, "20250101-000006", 3.0, 100);
  // GIVEN its MCAP: a real beginning (header, schema, channel, one chunk of 50 messages) and then
  // a hole to 1 GiB (no summary, no footer: what a crash or a hostile `truncate -s 1G` leaves)
  mcap::Writer writer("otolith", "test");
  const auto schema = writer.add_schema("t", "jsonschema", "{}");
  const auto channel = writer.add_channel(schema, "/t", "json", {});
  for (int k = 0; k < 50; ++k) writer.add_message(channel, 1000 + k, 1000 + k, "{\"k\": " + std::to_string(k) + "}");
  writer.end_chunk();
  const std::string path = dir + "/20250101-000006.mcap";
  write(path, writer.out());
  ASSERT_EQ(::truncate(path.c_str(), std::int64_t{1} << 30), 0);

  ChildProcess server(OTOLITH_BINARY, serve_args(config(domain, port, dir)), temp_path("serve166.log"));
  ASSERT_TRUE(wait_until([&] { return answers(port); }, 90.0)) << server.log();
  // THEN the start read no more than a little of it and stayed small (today: 1 GiB read into
  // memory twice, 2.1 GB resident, 24 s)
  const std::uint64_t peak_kb = proc_value(server.pid(), "status", "VmHWM:");
  const std::uint64_t read_bytes = proc_value(server.pid(), "io", "rchar:");
  std::printf("[measure] start-up with a 1 GiB sparse MCAP: peak RSS %llu kB, %llu bytes read\n",
              static_cast<unsigned long long>(peak_kb), static_cast<unsigned long long>(read_bytes));
  EXPECT_LT(peak_kb, 300u * 1024u);
  EXPECT_LT(read_bytes, 64u << 20);
  // AND its whole records are kept, as a complete file
  const json s = get(port, "/api/sessions").js()[0];
  EXPECT_EQ(s["mcap"], true) << s.dump();
  const Reply file = get(port, "/api/sessions/20250101-000006/session.mcap");
  ASSERT_EQ(file.status, 200u);
  EXPECT_LT(file.body.size(), 1u << 20);
  ASSERT_TRUE(complete_mcap(file.body));
  EXPECT_EQ(mcap::parse_mcap(file.body, "download").messages.size(), 50u);
  server.signal(SIGTERM);
  EXPECT_EQ(server.wait(40.0), 0) << server.log();
}

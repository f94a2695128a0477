// Sessions that survive: rows on disk within the flush interval, complete at close, write errors
// reported, sessions listed again after a restart or a crash, the oldest deleted beyond the bound.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/resource.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "server/mcap/mcap_reader.hpp"
#include "server/sessions/session_recorder.hpp"
#include "tests/common/scratch_path.hpp"

using namespace otolith;
using namespace otolith::server;
namespace fs = std::filesystem;

namespace {
constexpr std::int64_t kMs = 1'000'000;

// A directory of this test's own, removed when the test program ends.
std::string fresh_dir(const std::string& name) {
  return otolith::testing::scratch_path(name);
}

SessionRecorderSettings settings(const std::string& dir) {
  SessionRecorderSettings s;
  s.dir = dir;
  s.sample_time_s = 0.01;
  return s;
}

const std::vector<std::string> kNames = {"classical", "adaptive"};

SessionSample sample(double t_s, cueing::CueingMode mode = cueing::CueingMode::kActive) {
  SessionSample s;
  s.t_s = t_s;
  s.mode = mode;
  // Platform: 0.8 × the vehicle one row (10 ms) later, as a command is the platform's next state.
  for (int c = 0; c < 12; ++c) s.felt(c) = c < 6 ? std::sin(t_s + c) : 0.8 * std::sin(t_s + 0.01 + (c - 6));
  s.command.pose(0) = 0.01 * std::sin(t_s);
  return s;
}

std::string read(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

std::size_t rows_in(const std::string& path) {
  const std::string text = read(path);
  std::size_t lines = 0;
  for (char c : text) lines += c == '\n';
  return lines == 0 ? 0 : lines - 1;  // the header
}

bool ends_with_newline(const std::string& path) {
  const std::string text = read(path);
  return !text.empty() && text.back() == '\n';
}

// `n` samples of 10 ms from t0 (server time and now alike); returns the time after the last.
double feed(SessionRecorder& dut, double t0, int n, cueing::CueingMode mode = cueing::CueingMode::kActive) {
  for (int k = 0; k < n; ++k) {
    const double t = t0 + 0.01 * k;
    dut.record(sample(t, mode), static_cast<std::int64_t>(std::llround(t * 1e3)) * kMs);
  }
  return t0 + 0.01 * n;
}
/// A parked sample at `t` (10 ms late) ends the session; returns once the recorder has written it.
void end_session(SessionRecorder& dut, double t) {
  dut.record(sample(t, cueing::CueingMode::kParked), static_cast<std::int64_t>((t + 0.01) * 1e9));
  dut.wait_idle();
}
/// A session of `n` active samples from t = 1 s, ended and written.
void record_session(SessionRecorder& dut, int n) {
  end_session(dut, feed(dut, 1.0, n));
}
}  // namespace

TEST(SessionRecorder, RowsReachTheFileWithinTheFlushIntervalAndCompletelyAtClose) {
  const std::string dir = fresh_dir("sessions");
  SessionRecorder dut(settings(dir), kNames);
  // GIVEN 0.5 s of samples: buffered
  double t = feed(dut, 10.0, 50);
  ASSERT_EQ(dut.sessions().size(), 1u);
  const std::string csv = dut.sessions()[0].csv_path;
  EXPECT_TRUE(dut.sessions()[0].open);
  // WHEN 1 s has passed since the session opened, THEN every row so far is in the file
  t = feed(dut, t, 51);
  EXPECT_GE(rows_in(csv), 100u);
  EXPECT_TRUE(ends_with_newline(csv));
  // and without any further sample, the tick after another second writes the rest
  t = feed(dut, t, 30);
  dut.tick(static_cast<std::int64_t>(std::llround((t + 1.0) * 1e3)) * kMs);
  EXPECT_EQ(rows_in(csv), 131u);
  // WHEN PARKED: closed, complete, listed with its metrics, a sidecar next to it
  dut.record(sample(t, cueing::CueingMode::kParked), static_cast<std::int64_t>((t + 1.01) * 1e9));
  dut.wait_idle();
  const auto listed = dut.sessions();
  ASSERT_EQ(listed.size(), 1u);
  EXPECT_FALSE(listed[0].open);
  EXPECT_FALSE(listed[0].truncated);
  EXPECT_EQ(listed[0].samples, 132u);
  EXPECT_EQ(listed[0].rows, 132u);
  EXPECT_EQ(rows_in(csv), 132u);
  EXPECT_NEAR(listed[0].duration_s, 1.31, 1e-9);
  EXPECT_GT(listed[0].metrics[0].correlation, 0.99);  // platform = 0.8 vehicle, aligned
  EXPECT_NEAR(listed[0].metrics[0].scale, 0.8, 1e-6);
  // The felt score over the aligned ACTIVE rows: e = −0.2 × the vehicle's felt signal at the next
  // row, over vehicle rows 1..130 of the 131 running ones (each command against the row after it), per channel
  // threshold.
  {
    const auto p = vestibular::reid_nahon_parameters();
    double sum = 0.0;
    int n = 0;
    for (int k = 1; k <= 130; ++k)
      for (int c = 0; c < 6; ++c) {
        const double thr = c < 3 ? p.otolith[static_cast<std::size_t>(c)].threshold_m_s2
                                 : p.canal[static_cast<std::size_t>(c - 3)].threshold_rad_s;
        const double e = 0.2 * std::sin(10.0 + 0.01 * k + c) / thr;
        sum += e * e;
        ++n;
      }
    EXPECT_NEAR(listed[0].felt_score, std::sqrt(sum / n), 1e-9);
    const std::string side = read(session_sidecar_path(csv));
    EXPECT_NE(side.find("\"felt_score\""), std::string::npos);
  }
  EXPECT_TRUE(fs::exists(session_sidecar_path(csv)));
}

TEST(SessionRecorder, ClosedSessionsAreListedAgainAfterARestart) {
  const std::string dir = fresh_dir("sessions");
  std::vector<SessionInfo> before;
  {
    SessionRecorder first(settings(dir), kNames);
    feed(first, 1.0, 300);
    first.record(sample(4.0, cueing::CueingMode::kParked), 4 * 1000 * kMs);
    first.wait_idle();
    feed(first, 5.0, 100);  // a second session in the same second: its own id
    first.close();
    first.wait_idle();
    before = first.sessions();
  }
  ASSERT_EQ(before.size(), 2u);
  EXPECT_NE(before[0].id, before[1].id);
  SessionRecorder dut(settings(dir), kNames);
  const auto after = dut.sessions();
  ASSERT_EQ(after.size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(after[i].id, before[i].id);
    EXPECT_EQ(after[i].start_utc, before[i].start_utc);
    EXPECT_EQ(after[i].samples, before[i].samples);
    EXPECT_EQ(after[i].rows, before[i].rows);
    EXPECT_EQ(after[i].algorithms, before[i].algorithms);
    EXPECT_FALSE(after[i].recovered);
    EXPECT_DOUBLE_EQ(after[i].metrics[3].rmse, before[i].metrics[3].rmse);
  }
  EXPECT_TRUE(dut.take_log().empty());
}

TEST(SessionRecorder, ASessionLeftOpenByACrashIsTrimmedAndListedAgain) {
  const std::string dir = fresh_dir("sessions"), crashed = fresh_dir("crashed");
  std::size_t flushed_rows = 0;
  {
    SessionRecorder running(settings(dir), kNames);
    feed(running, 1.0, 250);  // flushed at 1 s and 2 s: 200 rows on disk
    const std::string csv = running.sessions()[0].csv_path;
    flushed_rows = rows_in(csv);
    // The crash: the file as it is now, plus a row the kernel cut half-way.
    fs::create_directories(crashed);
    fs::copy_file(csv, crashed + "/" + fs::path(csv).filename().string());
    std::ofstream(crashed + "/" + fs::path(csv).filename().string(), std::ios::app) << "3.510,ACTIVE,class";
  }
  ASSERT_GE(flushed_rows, 200u);
  SessionRecorder dut(settings(crashed), kNames);
  const auto listed = dut.sessions();
  ASSERT_EQ(listed.size(), 1u);
  EXPECT_TRUE(listed[0].recovered);
  EXPECT_TRUE(listed[0].truncated);
  EXPECT_FALSE(listed[0].truncated_reason.empty());
  EXPECT_FALSE(listed[0].open);
  EXPECT_EQ(listed[0].rows, flushed_rows);
  EXPECT_EQ(listed[0].algorithms, std::vector<std::string>{"classical"});
  EXPECT_NEAR(listed[0].duration_s, 0.01 * static_cast<double>(flushed_rows - 1), 1e-6);
  EXPECT_NEAR(listed[0].metrics[0].scale, 0.8, 1e-3);  // rebuilt from the rows
  EXPECT_TRUE(ends_with_newline(listed[0].csv_path));
  EXPECT_EQ(rows_in(listed[0].csv_path), flushed_rows);
  EXPECT_TRUE(fs::exists(session_sidecar_path(listed[0].csv_path)));
  EXPECT_EQ(dut.take_log().size(), 1u);
  // Listed from its sidecar from now on, the same.
  SessionRecorder again(settings(crashed), kNames);
  ASSERT_EQ(again.sessions().size(), 1u);
  EXPECT_EQ(again.sessions()[0].rows, flushed_rows);
  EXPECT_TRUE(again.sessions()[0].recovered);
  EXPECT_TRUE(again.take_log().empty());
}

TEST(SessionRecorder, AWriteErrorTruncatesTheSessionWithAReasonLoggedOnce) {
  const std::string dir = fresh_dir("sessions");
  SessionRecorder dut(settings(dir), kNames);
  // GIVEN a file-size limit of 40 kB (as a full disk: writes beyond it fail, here with EFBIG; 20 kB
  // until the rows grew by the predictor's four columns)
  signal(SIGXFSZ, SIG_IGN);
  rlimit old{};
  getrlimit(RLIMIT_FSIZE, &old);
  rlimit limit = old;
  limit.rlim_cur = 40000;
  ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &limit), 0);
  double t = feed(dut, 1.0, 500);  // ~150 kB of rows
  ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &old), 0);
  t = feed(dut, t, 100);
  end_session(dut, t);
  const auto listed = dut.sessions();
  ASSERT_EQ(listed.size(), 1u);
  EXPECT_TRUE(listed[0].truncated);
  EXPECT_NE(listed[0].truncated_reason.find("File too large"), std::string::npos) << listed[0].truncated_reason;
  EXPECT_EQ(listed[0].samples, 601u);  // the session and its metrics continued
  EXPECT_GT(listed[0].rows, 0u);
  EXPECT_LT(listed[0].rows, 200u);
  EXPECT_EQ(rows_in(listed[0].csv_path), listed[0].rows);  // cut back to the last complete row
  EXPECT_TRUE(ends_with_newline(listed[0].csv_path));
  EXPECT_LE(fs::file_size(listed[0].csv_path), 40000u);
  const auto log = dut.take_log();
  int write_errors = 0, mcap_write_errors = 0;
  for (const auto& line : log) {
    const bool failed = line.find("write failed") != std::string::npos;
    (line.find("MCAP") != std::string::npos ? mcap_write_errors : write_errors) += failed;
  }
  EXPECT_EQ(write_errors, 1);       // the CSV's, once
  EXPECT_EQ(mcap_write_errors, 1);  // and the MCAP's, once
  // And after a restart it is still listed as truncated, with the reason.
  SessionRecorder again(settings(dir), kNames);
  ASSERT_EQ(again.sessions().size(), 1u);
  EXPECT_TRUE(again.sessions()[0].truncated);
  EXPECT_EQ(again.sessions()[0].truncated_reason, listed[0].truncated_reason);
}

TEST(SessionRecorder, TheSessionSizeBoundStopsTheCsvWithAReason) {
  const std::string dir = fresh_dir("sessions");
  SessionRecorderSettings s = settings(dir);
  s.max_session_bytes = 30000;
  SessionRecorder dut(s, kNames);
  record_session(dut, 500);
  const auto listed = dut.sessions();
  ASSERT_EQ(listed.size(), 1u);
  EXPECT_TRUE(listed[0].truncated);
  EXPECT_NE(listed[0].truncated_reason.find("max_session_mb"), std::string::npos);
  EXPECT_LE(fs::file_size(listed[0].csv_path), 30000u);
  EXPECT_EQ(rows_in(listed[0].csv_path), listed[0].rows);
  EXPECT_EQ(listed[0].samples, 501u);
}

TEST(SessionRecorder, TheTotalBoundDeletesTheOldestSessionsFirst) {
  const std::string dir = fresh_dir("sessions");
  fs::create_directories(dir);
  // GIVEN four sessions of 1 MB each, oldest first
  const std::vector<std::string> ids = {"20200101-000000", "20200101-000001", "20200102-000000", "20200102-000000-2"};
  std::string rows = "t,mode,algorithm\n";
  while (rows.size() < 1'000'000) rows += "1.000,ACTIVE,classical,0,0,0,0,0,0,0,0,0,0,0,0\n";
  for (const auto& id : ids) std::ofstream(dir + "/" + id + ".csv") << rows;
  std::ofstream(dir + "/notes.txt") << "not a session";
  SessionRecorderSettings s = settings(dir);
  s.max_session_bytes = 100'000;
  s.max_mcap_bytes = 100'000;
  s.max_total_bytes = 3'250'000;
  {
    // WHEN the server starts with a bound of 3.25 MB (and room for one session: a 0.1 MB CSV and a
    // 0.1 MB MCAP)
    SessionRecorder dut(s, kNames);
    // THEN the oldest is deleted, files and all
    auto listed = dut.sessions();
    ASSERT_EQ(listed.size(), 3u);
    EXPECT_EQ(listed[0].id, ids[1]);
    EXPECT_EQ(listed[1].id, ids[2]);
    EXPECT_EQ(listed[2].id, ids[3]);
    EXPECT_FALSE(fs::exists(dir + "/" + ids[0] + ".csv"));
    EXPECT_FALSE(fs::exists(dir + "/" + ids[0] + ".json"));
    // WHEN a new session fills its 0.1 MB
    record_session(dut, 500);
    // THEN the next oldest goes, the newest stays
    listed = dut.sessions();
    ASSERT_EQ(listed.size(), 3u);
    EXPECT_EQ(listed[0].id, ids[2]);
    EXPECT_EQ(listed[1].id, ids[3]);
    EXPECT_FALSE(fs::exists(dir + "/" + ids[1] + ".csv"));
    EXPECT_TRUE(fs::exists(listed[2].csv_path));
  }
  EXPECT_TRUE(fs::exists(dir + "/notes.txt"));  // only sessions are ever deleted
  std::uint64_t total = 0;
  for (const auto& e : fs::directory_iterator(dir)) total += fs::file_size(e.path());
  EXPECT_LE(total, s.max_total_bytes);
}

TEST(SessionRecorder, AnUnusableDirectoryIsRefusedAtStartUp) {
  const std::string base = fresh_dir("base");
  fs::create_directories(base);
  std::ofstream(base + "/file") << "x";
  EXPECT_THROW(SessionRecorder(settings(base + "/file"), kNames), SessionsDirError);
  EXPECT_THROW(SessionRecorder(settings(base + "/file/sessions"), kNames), SessionsDirError);
  EXPECT_THROW(SessionRecorder(settings(""), kNames), SessionsDirError);
  // An absent one is created.
  SessionRecorder dut(settings(base + "/new/sessions"), kNames);
  EXPECT_TRUE(fs::is_directory(base + "/new/sessions"));
}

namespace {
std::size_t messages_on(const otolith::mcap::McapContents& file, const std::string& topic) {
  std::size_t n = 0;
  for (const auto& c : file.channels)
    if (c.topic == topic)
      for (const auto& m : file.messages) n += m.channel_id == c.id;
  return n;
}
}  // namespace

TEST(SessionRecorder, TheMcapHoldsEveryRowOnEachChannelAndIsCompleteAtClose) {
  const std::string dir = fresh_dir("sessions");
  SessionRecorder dut(settings(dir), kNames);
  record_session(dut, 250);
  const auto listed = dut.sessions();
  ASSERT_EQ(listed.size(), 1u);
  ASSERT_EQ(listed[0].mcap_path, session_mcap_path(listed[0].csv_path));
  const auto file = otolith::mcap::read_mcap(listed[0].mcap_path);
  EXPECT_TRUE(file.complete);
  EXPECT_EQ(rows_in(listed[0].csv_path), 251u);
  for (const char* topic : {"/vehicle_input", "/felt/vehicle", "/felt/platform", "/platform_command", "/legs"})
    EXPECT_EQ(messages_on(file, topic), 251u) << topic;
  EXPECT_EQ(messages_on(file, "/events"), 2u);  // the start (ACTIVE) and the change to PARKED
  EXPECT_TRUE(listed[0].mcap_truncated_reason.empty());
}

// The MCAP takes about 5x the CSV's bytes per row: bounded by the CSV's bound it stopped after a
// fifth of the CSV's rows (20 of the CSV's 100 minutes with the defaults). Its own bound keeps every
// row while the CSV's bound holds, and still stops it, with a reason naming the field, beyond.
TEST(SessionRecorder, TheMcapHasABoundOfItsOwnSoItLastsAsLongAsTheCsv) {
  const std::string dir = fresh_dir("sessions");
  SessionRecorderSettings s = settings(dir);
  s.max_session_bytes = 200'000;  // the CSV of 500 rows fits
  s.max_mcap_bytes = 5'000'000;
  {
    SessionRecorder dut(s, kNames);
    record_session(dut, 500);
    const auto listed = dut.sessions();
    ASSERT_EQ(listed.size(), 1u);
    EXPECT_FALSE(listed[0].truncated);
    ASSERT_GT(fs::file_size(listed[0].mcap_path), s.max_session_bytes);  // bigger than the CSV's bound
    const auto file = otolith::mcap::read_mcap(listed[0].mcap_path);
    EXPECT_EQ(messages_on(file, "/platform_command"), 501u);
    EXPECT_TRUE(listed[0].mcap_truncated_reason.empty()) << listed[0].mcap_truncated_reason;
  }
  const std::string dir2 = fresh_dir("sessions-small");
  s = settings(dir2);
  s.max_session_bytes = 200'000;
  s.max_mcap_bytes = 400'000;  // about half the rows' MCAP
  SessionRecorder dut(s, kNames);
  record_session(dut, 500);
  const auto listed = dut.sessions();
  ASSERT_EQ(listed.size(), 1u);
  EXPECT_NE(listed[0].mcap_truncated_reason.find("http.max_session_mcap_mb"), std::string::npos)
      << listed[0].mcap_truncated_reason;
  EXPECT_LE(fs::file_size(listed[0].mcap_path), s.max_mcap_bytes);
  const std::size_t kept = messages_on(otolith::mcap::read_mcap(listed[0].mcap_path), "/platform_command");
  EXPECT_GT(kept, 0u);
  EXPECT_LT(kept, 501u);
  EXPECT_FALSE(listed[0].truncated);  // the CSV goes on
  EXPECT_EQ(rows_in(listed[0].csv_path), 501u);
}

TEST(SessionRecorder, AnMcapLeftWithoutItsSummaryByACrashIsRewrittenFromItsWholeChunks) {
  const std::string dir = fresh_dir("sessions"), crashed = fresh_dir("crashed");
  std::size_t flushed_rows = 0;
  {
    SessionRecorder running(settings(dir), kNames);
    feed(running, 1.0, 250);  // flushed at 1 s and 2 s: 200 rows in both files
    const SessionInfo open = running.sessions()[0];
    flushed_rows = rows_in(open.csv_path);
    fs::create_directories(crashed);
    fs::copy_file(open.csv_path, crashed + "/" + fs::path(open.csv_path).filename().string());
    const std::string mcap_copy = crashed + "/" + fs::path(open.mcap_path).filename().string();
    fs::copy_file(open.mcap_path, mcap_copy);
    EXPECT_FALSE(otolith::mcap::mcap_has_footer(mcap_copy));
    std::ofstream(mcap_copy, std::ios::app | std::ios::binary) << std::string("\x06\x40\x00", 3);  // a chunk cut short
  }
  ASSERT_GE(flushed_rows, 200u);
  SessionRecorder dut(settings(crashed), kNames);
  const auto listed = dut.sessions();
  ASSERT_EQ(listed.size(), 1u);
  ASSERT_FALSE(listed[0].mcap_path.empty());
  EXPECT_TRUE(otolith::mcap::mcap_has_footer(listed[0].mcap_path));
  const auto file = otolith::mcap::read_mcap(listed[0].mcap_path);
  EXPECT_TRUE(file.complete);
  EXPECT_EQ(messages_on(file, "/platform_command"), flushed_rows);  // the same rows as the CSV
  EXPECT_EQ(messages_on(file, "/vehicle_input"), flushed_rows);
  EXPECT_FALSE(listed[0].mcap_truncated_reason.empty());
  const auto log = dut.take_log();
  EXPECT_EQ(log.size(), 2u);  // the CSV recovered, the MCAP rewritten
}

TEST(SessionRecorder, MetricsDoNotPairARowBeforeAParkingStretchWithTheFirstRowAfterIt) {
  const std::string dir = fresh_dir("sessions");
  SessionRecorder dut(settings(dir), kNames);
  // GIVEN 50 ACTIVE rows, 30 PARKING rows, then 50 ACTIVE rows again, then PARKED (one session)
  double t = feed(dut, 10.0, 50);
  t = feed(dut, t, 30, cueing::CueingMode::kParking);
  const double second = t;
  t = feed(dut, t, 50);
  dut.record(sample(t, cueing::CueingMode::kParked), static_cast<std::int64_t>(std::llround(t * 1e3)) * kMs);
  dut.wait_idle();
  const auto listed = dut.sessions();
  ASSERT_EQ(listed.size(), 1u);
  // THEN each ACTIVE row is paired only with the row right after it: 49 pairs in each stretch
  // (the last ACTIVE row before PARKING has no next running row), e = −0.2 × the vehicle's felt
  // signal 10 ms later; pairing 10.49 s with 10.80 s (what the recorder did) changes the score.
  const auto p = vestibular::reid_nahon_parameters();
  double sum = 0.0;
  int n = 0;
  for (const double start : {10.0, second})
    for (int k = 0; k < 49; ++k)
      for (int c = 0; c < 6; ++c) {
        const double thr = c < 3 ? p.otolith[static_cast<std::size_t>(c)].threshold_m_s2
                                 : p.canal[static_cast<std::size_t>(c - 3)].threshold_rad_s;
        const double e = 0.2 * std::sin(start + 0.01 * k + 0.01 + c) / thr;
        sum += e * e;
        ++n;
      }
  EXPECT_NEAR(listed[0].felt_score, std::sqrt(sum / n), 1e-9);
}

// False cues next to the felt score (issue 24): counted over the same pairs as the metrics (each
// ACTIVE command's platform felt against the vehicle felt of the next row) by eval's rule, per
// channel; in the sidecar and listed again after a restart. By construction: the platform feels a
// 0.5 m/s² surge (threshold 0.17) on rows 50–99 where the car feels nothing (50 false f_x cues), and
// +5 °/s of roll on rows 120–129 where the car feels −5 °/s from row 120 to 130 (perceived both,
// opposite signs: 10 false ω_x cues); the platform feels 0.5 m/s² of sway on rows 200–249 and the car
// the same one row later (no false cue).
TEST(SessionRecorder, FalseCuesAreCountedAsEvalCountsThemAndKeptInTheSidecar) {
  const std::string dir = fresh_dir("sessions");
  constexpr double kDeg = M_PI / 180.0;
  {
    SessionRecorder dut(settings(dir), kNames);
    for (int k = 0; k < 300; ++k) {
      SessionSample s;
      s.t_s = 1.0 + 0.01 * k;
      s.mode = cueing::CueingMode::kActive;
      s.felt.setZero();
      if (k >= 50 && k < 100) s.felt(6) = 0.5;            // platform f_x
      if (k >= 120 && k < 130) s.felt(9) = 5.0 * kDeg;    // platform ω_x
      if (k >= 120 && k <= 130) s.felt(3) = -5.0 * kDeg;  // vehicle ω_x
      if (k >= 201 && k <= 250) s.felt(1) = 0.5;          // vehicle f_y, one row later than
      if (k >= 200 && k < 250) s.felt(7) = 0.5;           // the platform's (its next state)
      dut.record(s, static_cast<std::int64_t>(std::llround(s.t_s * 1e3)) * kMs);
    }
    dut.record(sample(4.0, cueing::CueingMode::kParked), 4 * 1000 * kMs);
    dut.wait_idle();
    const auto listed = dut.sessions();
    ASSERT_EQ(listed.size(), 1u);
    EXPECT_TRUE(listed[0].false_cue_counts_known);
    EXPECT_EQ(listed[0].false_cue_counts, (std::array<int, 6>{50, 0, 0, 10, 0, 0}));
    const auto j = session_metrics_json(listed[0]);
    EXPECT_EQ(j["false_cues"]["specific_force"], 50);
    EXPECT_EQ(j["false_cues"]["rotation"], 10);
    EXPECT_EQ(j["false_cues"]["by_channel"]["w_x"], 10);
  }
  SessionRecorder again(settings(dir), kNames);
  const auto listed = again.sessions();
  ASSERT_EQ(listed.size(), 1u);
  EXPECT_TRUE(listed[0].false_cue_counts_known);
  EXPECT_EQ(listed[0].false_cue_counts, (std::array<int, 6>{50, 0, 0, 10, 0, 0}));
}

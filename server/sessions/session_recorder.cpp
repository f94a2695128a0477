#include "server/sessions/session_recorder.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>

#include "controllers/core/text_input.hpp"
#include "controllers/evaluation/evaluation.hpp"
#include "server/files/atomic_file.hpp"
#include "server/files/directory.hpp"
#include "server/mcap/mcap_reader.hpp"
#include "server/sessions/session_mcap.hpp"

namespace otolith::server {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {
constexpr std::size_t kFlushBytes = 64 * 1024;
constexpr std::size_t kMaxMetricSamples = 720000;  // two hours at 100 Hz
constexpr const char* kCsvHeader =
    "t,mode,algorithm,fv_x,fv_y,fv_z,wv_x,wv_y,wv_z,fp_x,fp_y,fp_z,wp_x,wp_y,wp_z,x,y,z,roll,pitch,yaw,"
    "vx,vy,vz,droll,dpitch,dyaw,ax,ay,az,ddroll,ddpitch,ddyaw,limiter_active,leg1,leg2,leg3,leg4,leg5,leg6,"
    "predictor,preview_weight,route_weight,pedal_weight\n";
constexpr const char* kNotOfferedYet = "not offered until the next start completes it from its whole chunks";
constexpr const char* kCompletedAtStart = "completed from its whole chunks at the next start";
constexpr const char* kRecoveredReason =
    "recovered after an unclean stop (crash, kill, power loss): rows of the last second or less may be missing";

std::string errno_text(int error) {
  return std::strerror(error);
}

bool running(cueing::CueingMode mode) {
  return mode == cueing::CueingMode::kEngaging || mode == cueing::CueingMode::kActive;
}

std::uint64_t file_size(const files::Directory& dir, const std::string& name) {
  std::uint64_t size = 0;
  return dir.regular_file(name, &size) ? size : 0;
}

std::string file_name(const std::string& path) {
  return fs::path(path).filename().string();
}

// A session's name as the recorder gives it: "YYYYmmdd-HHMMSS" and an optional "-N". Nothing else
// in the directory is a session (nothing else is listed, trimmed or rewritten).
bool session_id(const std::string& id) {
  if (id.size() < 15 || id[8] != '-') return false;
  for (std::size_t i = 0; i < 15; ++i)
    if (i != 8 && !std::isdigit(static_cast<unsigned char>(id[i]))) return false;
  if (id.size() == 15) return true;
  if (id[15] != '-' || id.size() == 16 || id.size() > 24) return false;
  for (std::size_t i = 16; i < id.size(); ++i)
    if (!std::isdigit(static_cast<unsigned char>(id[i]))) return false;
  return true;
}

// JSON text that never throws: bytes that are not UTF-8 (a file name, a CSV's column) become U+FFFD.
std::string json_text(const json& j) {
  return j.dump(2, ' ', false, json::error_handler_t::replace);
}

// "20261215-131500[-N]" → "2026-12-15T13:15:00Z" (sessions recovered without a sidecar).
std::string start_from_id(const std::string& id) {
  if (id.size() < 15 || id[8] != '-') return "";
  return id.substr(0, 4) + "-" + id.substr(4, 2) + "-" + id.substr(6, 2) + "T" + id.substr(9, 2) + ":" +
         id.substr(11, 2) + ":" + id.substr(13, 2) + "Z";
}

double number_or_nan(const json& j, const char* key) {
  const auto it = j.find(key);
  return it != j.end() && it->is_number() ? it->get<double>() : std::numeric_limits<double>::quiet_NaN();
}

// The sidecar: complete once the session is closed; while it records, an incomplete one carries the
// operator's notes so far (so that kill -9 does not lose them).
json sidecar_json(const SessionInfo& s, bool complete = true) {
  json j;
  j["id"] = s.id;
  j["start"] = s.start_utc;
  if (std::isfinite(s.t_start_s)) j["t_start_s"] = s.t_start_s;
  j["duration_s"] = s.duration_s;
  j["algorithms"] = s.algorithms;
  j["samples"] = s.samples;
  j["rows"] = s.rows;
  j["truncated"] = s.truncated;
  j["truncated_reason"] = s.truncated_reason;
  j["recovered"] = s.recovered;
  if (!s.mcap_truncated_reason.empty()) j["mcap_truncated_reason"] = s.mcap_truncated_reason;
  j["complete"] = complete;
  j["metrics"] = session_metrics_json(s);
  j["notes"] = session_notes_json(s.notes);
  j["events"] = session_notes_json(s.events);
  j.update(session_timeline_json(s.segments, s.false_cues, s.false_cues_truncated));
  return j;
}

constexpr std::uint64_t kMaxSidecarBytes = 1u << 20;

std::vector<SessionNote> notes_from(const json& j, const char* key = "notes", std::size_t most = kMaxSessionNotes) {
  std::vector<SessionNote> notes;
  if (const auto it = j.find(key); it != j.end() && it->is_array())
    for (const auto& n : *it) {
      if (!n.is_object() || !n.contains("text") || !n["text"].is_string()) continue;
      SessionNote note;
      note.t_s = number_or_nan(n, "t_s");
      note.utc = n.value("utc", std::string());
      note.text = n["text"].get<std::string>().substr(0, kMaxNoteBytes);
      if (notes.size() < most) notes.push_back(std::move(note));
    }
  return notes;
}

// The sidecar `name` as JSON (discarded if absent, a link, too large or not JSON).
json sidecar_file(const files::Directory& dir, const std::string& name) {
  std::string text;
  if (!dir.read(name, kMaxSidecarBytes, text).empty()) return json(json::value_t::discarded);
  return json::parse(text, nullptr, false);
}

// A complete sidecar into `s`; false if absent, unreadable or not from a closed session.
bool read_sidecar(const json& j, SessionInfo& s) {
  if (j.is_discarded() || !j.is_object() || !j.value("complete", false)) return false;
  try {
    s.start_utc = j.value("start", s.start_utc);
    s.duration_s = j.value("duration_s", 0.0);
    s.algorithms = j.value("algorithms", std::vector<std::string>{});
    s.samples = j.value("samples", std::size_t{0});
    s.rows = j.value("rows", std::size_t{0});
    s.truncated = j.value("truncated", false);
    s.truncated_reason = j.value("truncated_reason", std::string());
    s.recovered = j.value("recovered", false);
    s.mcap_truncated_reason = j.value("mcap_truncated_reason", std::string());
    s.t_start_s = number_or_nan(j, "t_start_s");
    s.notes = notes_from(j, "notes", kMaxSessionNotes);
    s.events = notes_from(j, "events", kMaxSessionEvents);
    read_session_timeline(j, s.segments, s.false_cues, s.false_cues_truncated);
    if (j.contains("metrics") && j["metrics"].is_object()) {
      s.felt_score = number_or_nan(j["metrics"], "felt_score");
      s.false_cue_counts_known = false;
      if (const auto fc = j["metrics"].find("false_cues"); fc != j["metrics"].end() && fc->is_object()) {
        const auto by = fc->find("by_channel");
        if (by != fc->end() && by->is_object()) {
          s.false_cue_counts_known = true;
          for (std::size_t c = 0; c < 6; ++c) {
            const auto it = by->find(evaluation::kChannelNames[c]);
            if (it == by->end() || !it->is_number_integer())
              s.false_cue_counts_known = false;
            else
              s.false_cue_counts[c] = it->get<int>();
          }
        }
      }
      for (std::size_t c = 0; c < 6; ++c) {
        const auto it = j["metrics"].find(evaluation::kChannelNames[c]);
        if (it == j["metrics"].end() || !it->is_object()) continue;
        s.metrics[c] = {number_or_nan(*it, "rmse"), number_or_nan(*it, "correlation"), number_or_nan(*it, "delay_s"),
                        number_or_nan(*it, "scale"), it->value("delay_at_window_edge", false)};
      }
    }
  } catch (const json::exception&) {
    return false;
  }
  return true;
}

using files::write_all;

// Cuts a partial last row (a crash mid-write) so the file ends with '\n'. Returns the new size.
std::uint64_t trim_partial_row(int fd) {
  struct stat st {};
  ::fstat(fd, &st);
  auto end = static_cast<std::uint64_t>(st.st_size);
  char buffer[4096];
  std::uint64_t keep = 0;
  while (end > 0) {
    const std::uint64_t chunk = std::min<std::uint64_t>(end, sizeof buffer);
    const ssize_t n = ::pread(fd, buffer, chunk, static_cast<off_t>(end - chunk));
    if (n != static_cast<ssize_t>(chunk)) break;
    const char* last = static_cast<const char*>(memrchr(buffer, '\n', chunk));
    if (last != nullptr) {
      keep = end - chunk + static_cast<std::uint64_t>(last - buffer) + 1;
      break;
    }
    end -= chunk;
  }
  if (keep != static_cast<std::uint64_t>(st.st_size) && ::ftruncate(fd, static_cast<off_t>(keep)) != 0)
    keep = static_cast<std::uint64_t>(st.st_size);
  return keep;
}

// Reads an open file line by line (its own buffer: the descriptor is the one checked).
class LineReader {
 public:
  explicit LineReader(int fd) : fd_(fd) {}
  bool next(std::string& line) {
    line.clear();
    while (true) {
      const auto eol = buffer_.find('\n', at_);
      if (eol != std::string::npos) {
        line.assign(buffer_, at_, eol - at_);
        at_ = eol + 1;
        return true;
      }
      buffer_.erase(0, at_);
      at_ = 0;
      char chunk[64 * 1024];
      const ssize_t n = ::read(fd_, chunk, sizeof chunk);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) {  // the rest, without its newline
        if (buffer_.empty()) return false;
        line.swap(buffer_);
        buffer_.clear();
        return true;
      }
      buffer_.append(chunk, static_cast<std::size_t>(n));
    }
  }

 private:
  int fd_;
  std::string buffer_;
  std::size_t at_ = 0;
};
}  // namespace

nlohmann::json session_notes_json(const std::vector<SessionNote>& notes) {
  json out = json::array();
  for (const auto& n : notes) {
    json j;
    j["t_s"] = std::isfinite(n.t_s) ? json(n.t_s) : json(nullptr);
    j["utc"] = n.utc;
    j["text"] = n.text;
    out.push_back(std::move(j));
  }
  return out;
}

nlohmann::json session_metrics_json(const std::array<evaluation::ChannelMetrics, 6>& metrics, double felt_score) {
  nlohmann::json j;
  j["felt_score"] = std::isfinite(felt_score) ? json(felt_score) : json(nullptr);
  for (std::size_t c = 0; c < 6; ++c)
    j[evaluation::kChannelNames[c]] = {
        {"rmse", metrics[c].rmse},
        {"correlation", metrics[c].correlation},
        {"delay_s", metrics[c].delay_measured() ? json(metrics[c].delay_s) : json(nullptr)},
        {"scale", metrics[c].scale},
        {"delay_at_window_edge", metrics[c].delay_at_window_edge}};
  return j;
}

nlohmann::json session_metrics_json(const SessionInfo& session) {
  nlohmann::json j = session_metrics_json(session.metrics, session.felt_score);
  if (session.false_cue_counts_known) {
    const auto& f = session.false_cue_counts;
    json by;
    for (std::size_t c = 0; c < 6; ++c) by[evaluation::kChannelNames[c]] = f[c];
    j["false_cues"] = {{"specific_force", f[0] + f[1] + f[2]}, {"rotation", f[3] + f[4] + f[5]}, {"by_channel", by}};
  } else {
    j["false_cues"] = nullptr;
  }
  return j;
}

namespace {
// The metrics and false cues as `otolith eval` computes them (evaluation.hpp): the platform felt of
// each row commanded in ACTIVE mode against the vehicle felt of the next row (rows whose next row was not
// kept — PARKING, PARKED, FAULT — are marked not ACTIVE by the caller).
void set_session_metrics(SessionInfo& s, const std::array<std::vector<double>, 12>& felt,
                         const std::vector<unsigned char>& active, const SessionRecorderSettings& settings) {
  std::array<std::vector<double>, 6> vehicle, platform;
  for (std::size_t k = 0; k + 1 < active.size(); ++k) {
    if (!active[k]) continue;
    for (std::size_t c = 0; c < 6; ++c) {
      vehicle[c].push_back(felt[c][k + 1]);
      platform[c].push_back(felt[c + 6][k]);
    }
  }
  for (std::size_t c = 0; c < 6; ++c)
    s.metrics[c] = evaluation::channel_metrics(vehicle[c], platform[c], settings.sample_time_s);
  s.felt_score = vehicle[0].empty() ? std::numeric_limits<double>::quiet_NaN()
                                    : evaluation::felt_score(vehicle, platform, settings.vestibular);
  s.false_cue_counts = {};
  s.false_cue_counts_known = !vehicle[0].empty();
  for (std::size_t c = 0; c < 6; ++c) {
    const double threshold = evaluation::channel_threshold(settings.vestibular, c);
    for (std::size_t k = 0; k < vehicle[c].size(); ++k)
      s.false_cue_counts[c] += evaluation::is_false_cue(vehicle[c][k], platform[c][k], threshold) ? 1 : 0;
  }
}
}  // namespace

std::string session_sidecar_path(const std::string& csv_path) {
  fs::path p(csv_path);
  p.replace_extension(".json");
  return p.string();
}

std::string session_mcap_path(const std::string& csv_path) {
  fs::path p(csv_path);
  p.replace_extension(".mcap");
  return p.string();
}

struct SessionRecorder::Open {
  SessionInfo info;
  int fd = -1;
  bool failed = false;  ///< a write failed: no more rows
  std::string pending;  ///< formatted rows not yet written
  std::size_t pending_rows = 0;
  std::uint64_t committed = 0;  ///< bytes written (always a row boundary)
  std::int64_t last_flush_ns = 0;
  std::array<std::vector<double>, 12> felt;  // for the metrics at the end
  std::vector<unsigned char> active;         // per row of `felt`: commanded in ACTIVE mode
  std::vector<unsigned> segment_of;          // per row of `felt`: its segment of `timeline`
  std::unique_ptr<SessionTimeline> timeline;
  bool seen_first = false;  // note_events(): the previous row's mode and algorithm
  cueing::CueingMode last_mode = cueing::CueingMode::kParked;
  std::string last_algorithm;
  double first_t_s = 0.0;
  // The MCAP: rows go into the writer's open chunk, each flush writes the chunk whole.
  int mcap_fd = -1;
  bool mcap_failed = false;          ///< a write failed or the bound was reached: no more rows
  std::uint64_t mcap_committed = 0;  ///< bytes written (always a record boundary)
  std::unique_ptr<mcap::Writer> mcap;
  VehicleChannels vehicle_channels;
  CommandChannels command_channels;
  std::int64_t wall_start_ns = 0;  ///< CLOCK_REALTIME at the first row: the messages' log time base
};

SessionRecorder::SessionRecorder(SessionRecorderSettings settings, std::vector<std::string> algorithm_names)
    : settings_(std::move(settings)), names_(std::move(algorithm_names)), dir_(std::make_unique<files::Directory>()) {
  if (names_.empty()) names_.push_back("?");
  const std::string& dir = settings_.dir;
  if (dir.empty()) throw SessionsDirError("is empty");
  const std::string shown = "'" + printable(dir) + "'";
  struct stat st {};
  if (::lstat(dir.c_str(), &st) != 0 && errno == ENOENT) {
    // Created by the service for itself: 0750 whatever the umask (its parents as the umask says).
    std::error_code ec;
    const fs::path parent = fs::path(dir).parent_path();
    if (!parent.empty()) fs::create_directories(parent, ec);
    if (::mkdir(dir.c_str(), 0750) != 0 && errno != EEXIST)
      throw SessionsDirError(shown + " cannot be created: " + errno_text(errno));
    ::chmod(dir.c_str(), 0750);
  }
  if (const std::string why = dir_->open(dir); !why.empty()) throw SessionsDirError(shown + " " + why);
  // The server may run as root: a directory someone else can write to would let them plant a link
  // (a.csv -> /etc/shadow) that start-up's recovery truncates. Refused, as sshd refuses such a home.
  if (const std::string why = dir_->private_problem(); !why.empty()) throw SessionsDirError(shown + " " + why);
  const std::string probe = ".otolith-write-check-" + std::to_string(::getpid());
  dir_->remove(probe);
  const int fd = dir_->create_file(probe, 0600);
  if (fd < 0) throw SessionsDirError(shown + " is not writable: " + errno_text(errno));
  ::close(fd);
  dir_->remove(probe);
  restore();
  enforce_total_bound(settings_.max_session_bytes +
                      settings_.max_mcap_bytes);  // room for a next session's CSV and MCAP
}

SessionRecorder::~SessionRecorder() {
  close();
  wait_idle();
  for (const auto& line : log_) std::fprintf(stderr, "otolith: %s\n", line.c_str());  // not taken yet
}

std::vector<SessionInfo> SessionRecorder::sessions() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return sessions_;
}

std::vector<std::string> SessionRecorder::take_log() {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<std::string> out;
  out.swap(log_);
  return out;
}

namespace {
// One row of a session's CSV as the recorder wrote it: t, mode, algorithm, then the twelve felt
// columns (vehicle f, ω; platform f, ω). false for a row that does not parse (it is skipped).
struct CsvRow {
  double t = 0.0;
  std::string mode, algorithm;
  std::array<double, 12> felt{};
};
bool parse_row(const std::string& line, CsvRow& row) {
  std::stringstream fields(line);
  std::string t, value;
  if (!std::getline(fields, t, ',') || !std::getline(fields, row.mode, ',') ||
      !std::getline(fields, row.algorithm, ','))
    return false;
  for (double& x : row.felt) {
    if (!std::getline(fields, value, ',')) return false;
    x = std::strtod(value.c_str(), nullptr);
  }
  row.t = std::strtod(t.c_str(), nullptr);
  return true;
}

// What the metrics and the timeline are computed from, row by row, as record() keeps it: the felt
// columns of the ENGAGING/ACTIVE rows (at most kMaxMetricSamples), which of them are ACTIVE, and
// each one's segment of the timeline.
struct FeltRows {
  explicit FeltRows(const SessionRecorderSettings& settings) : timeline(settings.vestibular) {}
  void add(const CsvRow& row) {
    timeline.add_row(row.t, row.algorithm, row.felt.data());
    const bool driven = row.mode == "ENGAGING" || row.mode == "ACTIVE";
    if (driven && felt[0].size() < kMaxMetricSamples) {
      for (std::size_t c = 0; c < 12; ++c) felt[c].push_back(row.felt[c]);
      active.push_back(row.mode == "ACTIVE" ? 1 : 0);
      segment_of.push_back(static_cast<unsigned>(timeline.segment()));
    } else if (!driven && !active.empty()) {
      active.back() = 0;  // as record(): no pair across a stretch that is not kept
    }
  }
  void finish_timeline(SessionInfo& s, double sample_time_s) {
    timeline.finish(felt, active, segment_of, sample_time_s);
    s.segments = timeline.segments();
    s.false_cues = timeline.false_cues();
    s.false_cues_truncated = timeline.false_cues_truncated();
  }
  std::array<std::vector<double>, 12> felt;
  std::vector<unsigned char> active;
  std::vector<unsigned> segment_of;
  SessionTimeline timeline;
};

// A session's segments and false cues (session_timeline.hpp) read back from its CSV, open as `fd`
// (relative to the sessions directory, never through a link), for a sidecar from before they were
// recorded.
void rebuild_timeline(SessionInfo& s, const SessionRecorderSettings& settings, int fd) {
  if (::lseek(fd, 0, SEEK_SET) != 0) return;
  LineReader in(fd);
  std::string line;
  in.next(line);  // header
  FeltRows rows(settings);
  CsvRow row;
  while (in.next(line))
    if (parse_row(line, row)) rows.add(row);
  rows.finish_timeline(s, settings.sample_time_s);
}
}  // namespace

void SessionRecorder::restore() {
  std::vector<SessionInfo> found;
  const files::Directory& dir = *dir_;
  const auto entries = dir.list();
  for (const auto& entry : entries) {
    const std::string& name = entry.name;
    if (name.size() > 4 && name.compare(name.size() - 4, 4, ".tmp") == 0) {  // a write cut short
      dir.remove(name);                                                      // a link is removed itself, never followed
      continue;
    }
    if (name.size() <= 4 || name.compare(name.size() - 4, 4, ".csv") != 0) continue;
    const std::string id = name.substr(0, name.size() - 4);
    if (!session_id(id)) continue;  // not a session's name: not ours to list, trim or rewrite
    try {
      if (!entry.regular) {
        log("session " + id + ": its CSV is " + (entry.symlink ? "a symbolic link" : "not a regular file") +
            ": ignored (never followed)");
        continue;
      }
      SessionInfo s;
      s.id = id;
      s.csv_path = dir.path_of(name);
      s.start_utc = start_from_id(s.id);
      const std::string sidecar = id + ".json", mcap_file = id + ".mcap";
      bool mcap_rewritten = false;
      if (dir.exists(mcap_file)) {
        if (!dir.regular_file(mcap_file)) {
          log("session " + s.id + ": its MCAP is a symbolic link or not a regular file: not offered (never followed)");
        } else {
          s.mcap_path = dir.path_of(mcap_file);
          if (!mcap::mcap_has_footer_at(dir.fd(), mcap_file)) {
            try {
              const std::uint64_t kept = mcap::recover_mcap_at(dir.fd(), mcap_file, s.mcap_path);
              mcap_rewritten = true;
              log("session " + s.id +
                  ": its MCAP had no summary (an unclean stop or a failed write): rewritten complete "
                  "from its " +
                  std::to_string(kept) + " messages in whole chunks");
            } catch (const mcap::McapError& e) {
              log(std::string("session ") + s.id + ": its MCAP cannot be recovered (not listed): " + e.what());
              s.mcap_path.clear();
            }
          }
        }
      }
      const json side = sidecar_file(dir, sidecar);
      const bool sidecar_read = read_sidecar(side, s);
      if (mcap_rewritten && s.mcap_truncated_reason.empty()) s.mcap_truncated_reason = kRecoveredReason;
      if (const auto at = s.mcap_truncated_reason.find(kNotOfferedYet); mcap_rewritten && at != std::string::npos)
        s.mcap_truncated_reason.replace(at, std::strlen(kNotOfferedYet), kCompletedAtStart);
      // A sidecar of an earlier version has no segments: they are computed from the CSV once.
      const bool add_timeline = sidecar_read && s.segments.empty() && s.rows > 0;
      if (add_timeline) {
        if (const int fd = dir.open_regular(name, O_RDONLY); fd >= 0) {
          rebuild_timeline(s, settings_, fd);
          ::close(fd);
        }
      }
      if (sidecar_read && (mcap_rewritten || add_timeline)) {
        if (const std::string error = dir.write_atomically(sidecar, json_text(sidecar_json(s)), 0644, ".tmp");
            !error.empty())
          log("session " + s.id + ": cannot write " + sidecar + ": " + error);
      }
      if (!sidecar_read && !recover(s, side)) continue;
      if (!std::isfinite(s.t_start_s)) s.t_start_s = first_row_time(name);
      found.push_back(std::move(s));
    } catch (const std::exception& e) {  // nothing of one session stops the start
      log("session " + id + ": cannot be listed: " + e.what());
    }
  }
  std::sort(found.begin(), found.end(), [](const SessionInfo& a, const SessionInfo& b) {
    if (a.start_utc != b.start_utc) return a.start_utc < b.start_utc;
    if (a.id.size() != b.id.size()) return a.id.size() < b.id.size();  // "…-2" before "…-10"
    return a.id < b.id;
  });
  std::vector<std::uint64_t> sizes;
  for (const auto& s : found)
    sizes.push_back(file_size(dir, s.id + ".csv") + file_size(dir, s.id + ".json") + file_size(dir, s.id + ".mcap"));
  std::lock_guard<std::mutex> lock(mutex_);
  sessions_ = std::move(found);
  bytes_ = std::move(sizes);
}

double SessionRecorder::first_row_time(const std::string& csv_name) const {
  const int fd = dir_->open_regular(csv_name, O_RDONLY);
  if (fd < 0) return std::numeric_limits<double>::quiet_NaN();
  LineReader lines(fd);
  std::string line;
  double t = std::numeric_limits<double>::quiet_NaN();
  if (lines.next(line) && lines.next(line)) {
    char* end = nullptr;
    const double v = std::strtod(line.c_str(), &end);
    if (end != line.c_str() && *end == ',' && std::isfinite(v)) t = v;
  }
  ::close(fd);
  return t;
}

bool SessionRecorder::recover(SessionInfo& s, const json& sidecar) {
  // Left open by a crash: trim, rebuild the listing and the metrics from the rows. Only a file
  // that is ours (our header) is touched.
  const std::string name = s.id + ".csv";
  const int fd = dir_->open_regular(name, O_RDWR);
  if (fd < 0) {
    log("session " + s.id + ": its CSV cannot be opened: " + errno_text(errno) + ": ignored");
    return false;
  }
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  LineReader lines(fd);
  std::string line;
  // Ours: the columns every version of the recorder began with (kCsvHeader's first three).
  if (!lines.next(line) || !(line == "t,mode,algorithm" || line.rfind("t,mode,algorithm,", 0) == 0)) {
    log("session " + s.id +
        ": its CSV does not begin with Otolith's header and it has no complete sidecar: "
        "ignored (left as it is)");
    return false;
  }
  trim_partial_row(fd);
  if (::lseek(fd, 0, SEEK_SET) != 0) return false;
  LineReader lines_after(fd);
  lines_after.next(line);  // the header
  FeltRows rows(settings_);
  CsvRow row;
  double first_t = 0.0, last_t = 0.0;
  while (lines_after.next(line)) {
    if (!parse_row(line, row)) continue;
    if (s.rows == 0) first_t = row.t;
    last_t = row.t;
    ++s.rows;
    if (s.algorithms.size() < 16 &&
        std::find(s.algorithms.begin(), s.algorithms.end(), row.algorithm) == s.algorithms.end())
      s.algorithms.push_back(row.algorithm.substr(0, 64));
    rows.add(row);
  }
  s.samples = s.rows;
  s.duration_s = last_t - first_t;
  if (s.rows > 0) s.t_start_s = first_t;
  set_session_metrics(s, rows.felt, rows.active, settings_);
  rows.finish_timeline(s, settings_.sample_time_s);
  s.truncated = true;
  s.truncated_reason = kRecoveredReason;
  s.recovered = true;
  // The operator's notes of the session, kept in its incomplete sidecar while it recorded.
  if (sidecar.is_object()) s.notes = notes_from(sidecar);
  const std::string sidecar_name = s.id + ".json";
  if (const std::string error = dir_->write_atomically(sidecar_name, json_text(sidecar_json(s)), 0644, ".tmp");
      !error.empty())
    log("session " + s.id + ": cannot write " + sidecar_name + ": " + error);
  log("session " + s.id + ": recovered after an unclean stop (" + std::to_string(s.rows) + " rows" +
      (s.notes.empty() ? "" : ", " + std::to_string(s.notes.size()) + " notes") + ")");
  return true;
}

void SessionRecorder::log(std::string line) {
  std::lock_guard<std::mutex> lock(mutex_);
  log_.push_back(std::move(line));
}

void SessionRecorder::enforce_total_bound(std::uint64_t reserve_bytes) {
  std::vector<std::string> removed;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    std::uint64_t total = 0;
    for (auto b : bytes_) total += b;
    // Oldest first; never an open (or closing) session, never the newest closed one.
    std::size_t newest_closed = sessions_.size();
    for (std::size_t i = 0; i < sessions_.size(); ++i)
      if (!sessions_[i].open) newest_closed = i;
    std::vector<bool> drop(sessions_.size(), false);
    for (std::size_t i = 0; i < sessions_.size() && total + reserve_bytes > settings_.max_total_bytes; ++i) {
      if (sessions_[i].open || i == newest_closed) continue;
      drop[i] = true;
      total -= std::min(total, bytes_[i]);
      removed.push_back(sessions_[i].csv_path);
    }
    if (removed.empty()) return;
    std::size_t kept = 0;
    for (std::size_t i = 0; i < sessions_.size(); ++i) {
      if (drop[i]) continue;
      if (kept != i) {
        sessions_[kept] = std::move(sessions_[i]);
        bytes_[kept] = bytes_[i];
      }
      ++kept;
    }
    sessions_.resize(kept);
    bytes_.resize(kept);
  }
  for (const auto& csv : removed) {
    std::error_code ec;
    const std::string id = fs::path(csv).stem().string();
    dir_->remove(id + ".csv");
    dir_->remove(id + ".json");
    dir_->remove(id + ".mcap");
    log("session " + fs::path(csv).stem().string() + " deleted: the sessions exceed http.max_sessions_total_mb");
  }
}

void SessionRecorder::open_session(const SessionSample& first) {
  open_ = std::make_unique<Open>();
  open_->timeline = std::make_unique<SessionTimeline>(settings_.vestibular);
  Open& s = *open_;
  const std::time_t now = std::time(nullptr);
  std::tm utc{};
  gmtime_r(&now, &utc);
  char id[32], iso[32];
  std::strftime(id, sizeof id, "%Y%m%d-%H%M%S", &utc);
  std::strftime(iso, sizeof iso, "%Y-%m-%dT%H:%M:%SZ", &utc);
  s.info.start_utc = iso;
  s.info.open = true;
  s.first_t_s = first.t_s;
  s.info.t_start_s = first.t_s;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    std::string candidate = id;
    for (int n = 2;; ++n) {
      bool taken =
          dir_->exists(candidate + ".csv") || dir_->exists(candidate + ".mcap") || dir_->exists(candidate + ".json");
      for (const auto& other : sessions_) taken = taken || other.id == candidate;
      if (!taken) break;
      candidate = std::string(id) + "-" + std::to_string(n);
    }
    s.info.id = candidate;
    s.info.csv_path = dir_->path_of(candidate + ".csv");
    sessions_.push_back(s.info);
    bytes_.push_back(0);
  }
  s.fd = dir_->create_file(s.info.id + ".csv", 0644);
  if (s.fd < 0) {
    fail("cannot create " + s.info.csv_path + ": " + errno_text(errno));
    s.mcap_failed = true;  // no MCAP either
    return;
  }
  s.pending = kCsvHeader;
  s.pending.reserve(kFlushBytes + 1024);

  s.info.mcap_path = session_mcap_path(s.info.csv_path);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (SessionInfo* entry = listed(s.info.id)) entry->mcap_path = s.info.mcap_path;
  }
  timespec wall{};
  clock_gettime(CLOCK_REALTIME, &wall);
  s.wall_start_ns = static_cast<std::int64_t>(wall.tv_sec) * 1'000'000'000 + wall.tv_nsec;
  s.mcap = std::make_unique<mcap::Writer>(kMcapProfile, kMcapLibrary);
  const McapSchemaIds schemas = add_otolith_schemas(*s.mcap);
  s.vehicle_channels = add_vehicle_channels(*s.mcap, schemas);
  s.command_channels = add_command_channels(*s.mcap, schemas, "");
  s.mcap_fd = dir_->create_file(s.info.id + ".mcap", 0644);
  if (s.mcap_fd < 0) fail_mcap("cannot create " + s.info.mcap_path + ": " + errno_text(errno));
}

void SessionRecorder::fail_mcap(const std::string& reason) {
  Open& s = *open_;
  if (s.mcap_failed) return;
  s.mcap_failed = true;
  if (s.mcap) s.mcap->out().clear();
  if (s.mcap_fd >= 0 && ::ftruncate(s.mcap_fd, static_cast<off_t>(s.mcap_committed)) != 0)
    s.mcap_committed = file_size(*dir_, file_name(s.info.mcap_path));
  s.info.mcap_truncated_reason = reason;
  log("session " + s.info.id + ": MCAP: " + reason +
      "; it keeps its rows so far (completed at close), the CSV "
      "and the session continue");
}

void SessionRecorder::write_mcap(std::int64_t) {
  Open& s = *open_;
  if (s.mcap_failed || !s.mcap) return;
  s.mcap->end_chunk();
  std::string& bytes = s.mcap->out();
  if (bytes.empty()) return;
  // Room is kept for the summary (about 100 bytes per chunk written so far, and the schemas).
  if (s.mcap_committed + bytes.size() + 8192 > settings_.max_mcap_bytes) {
    char mb[32];
    std::snprintf(mb, sizeof mb, "%g", static_cast<double>(settings_.max_mcap_bytes) * 1e-6);
    fail_mcap(std::string("the MCAP reached http.max_session_mcap_mb (") + mb + " MB)");
    return;
  }
  int error = 0;
  if (!write_all(s.mcap_fd, bytes.data(), bytes.size(), error)) {
    fail_mcap("write failed: " + errno_text(error));
    return;
  }
  s.mcap_committed += bytes.size();
  bytes.clear();
}

void SessionRecorder::fail(const std::string& reason) {
  Open& s = *open_;
  if (s.failed) return;
  s.failed = true;
  s.pending.clear();
  s.pending_rows = 0;
  // Back to the last complete row (if this fails too, a restart trims the partial one).
  if (s.fd >= 0 && ::ftruncate(s.fd, static_cast<off_t>(s.committed)) != 0)
    s.committed = file_size(*dir_, file_name(s.info.csv_path));
  s.info.truncated = true;
  s.info.truncated_reason = reason;
  log("session " + s.info.id + ": " + reason + "; the CSV keeps its first " + std::to_string(s.info.rows) +
      " rows, the session (and its metrics) continue");
  publish_open_info();
}

bool SessionRecorder::flush(std::int64_t now_ns) {
  Open& s = *open_;
  s.last_flush_ns = now_ns;
  write_mcap(now_ns);
  if (s.failed || s.pending.empty()) return !s.failed;
  int error = 0;
  if (!write_all(s.fd, s.pending.data(), s.pending.size(), error)) {
    fail("write failed: " + errno_text(error));
    return false;
  }
  s.committed += s.pending.size();
  s.info.rows += s.pending_rows;
  s.pending.clear();
  s.pending_rows = 0;
  publish_open_info();
  return true;
}

SessionInfo* SessionRecorder::listed(const std::string& id) {
  for (std::size_t i = sessions_.size(); i-- > 0;)
    if (sessions_[i].id == id) return &sessions_[i];
  return nullptr;
}

void SessionRecorder::publish_open_info() {
  const Open& s = *open_;
  std::lock_guard<std::mutex> lock(mutex_);
  SessionInfo* entry = listed(s.info.id);
  if (entry == nullptr) return;
  SessionInfo& listed = *entry;
  listed.duration_s = s.info.duration_s;
  listed.samples = s.info.samples;
  listed.rows = s.info.rows;
  listed.truncated = s.info.truncated;
  if (listed.truncated_reason != s.info.truncated_reason) listed.truncated_reason = s.info.truncated_reason;
  if (listed.algorithms.size() != s.info.algorithms.size()) listed.algorithms = s.info.algorithms;
  bytes_[static_cast<std::size_t>(entry - sessions_.data())] = s.committed + s.mcap_committed;
  listed.mcap_truncated_reason = s.info.mcap_truncated_reason;
}

void SessionRecorder::record(const SessionSample& sample, std::int64_t now_ns) {
  if (!open_) {
    if (!running(sample.mode)) return;
    open_session(sample);
    open_->last_flush_ns = now_ns;
  }
  Open& s = *open_;
  const std::string& name = sample.algorithm_index < names_.size() ? names_[sample.algorithm_index] : names_.front();
  note_events(sample, name);
  if (std::find(s.info.algorithms.begin(), s.info.algorithms.end(), name) == s.info.algorithms.end())
    s.info.algorithms.push_back(name);
  ++s.info.samples;
  s.info.duration_s = sample.t_s - s.first_t_s;
  {
    std::array<double, 12> felt{};
    for (int c = 0; c < 12; ++c) felt[static_cast<std::size_t>(c)] = sample.felt(c);
    s.timeline->add_row(sample.t_s, name, felt.data());
  }
  // The metrics cover the cueing itself (ENGAGING and ACTIVE), not the return to neutral. A kept
  // row followed by one that is not kept has no next state to be compared with: not paired.
  if (running(sample.mode) && s.felt[0].size() < kMaxMetricSamples) {
    for (int c = 0; c < 12; ++c) s.felt[static_cast<std::size_t>(c)].push_back(sample.felt(c));
    s.active.push_back(sample.mode == cueing::CueingMode::kActive ? 1 : 0);
    s.segment_of.push_back(static_cast<unsigned>(s.timeline->segment()));
  } else if (!running(sample.mode) && !s.active.empty()) {
    s.active.back() = 0;
  }

  if (!s.failed) {
    char row[1024];
    int n = std::snprintf(row, sizeof row, "%.3f,%s,%s", sample.t_s, cueing::mode_name(sample.mode), name.c_str());
    auto add = [&](double v) {
      if (n >= 0 && static_cast<std::size_t>(n) < sizeof row)
        n += std::snprintf(row + n, sizeof row - static_cast<std::size_t>(n), ",%.6g", v);
    };
    for (int c = 0; c < 12; ++c) add(sample.felt(c));
    for (int i = 0; i < 6; ++i) add(sample.command.pose(i));
    for (int i = 0; i < 6; ++i) add(sample.command.velocity(i));
    for (int i = 0; i < 6; ++i) add(sample.command.acceleration(i));
    if (n >= 0 && static_cast<std::size_t>(n) < sizeof row)
      n += std::snprintf(row + n, sizeof row - static_cast<std::size_t>(n), ",%d", sample.limiter_active ? 1 : 0);
    // The legs (ActuatorCommand.length) to 10 nm, below one count of a 24-bit controller over a
    // metre of stroke, so what `otolith drive` sent can be checked against the session.
    for (int i = 0; i < 6; ++i)
      if (n >= 0 && static_cast<std::size_t>(n) < sizeof row)
        n += std::snprintf(row + n, sizeof row - static_cast<std::size_t>(n), ",%.9g", sample.legs.length(i));
    if (n >= 0 && static_cast<std::size_t>(n) < sizeof row)
      n += std::snprintf(row + n, sizeof row - static_cast<std::size_t>(n), ",%s,%.3g,%.3g,%.3g\n",
                         prediction::predictor_name(sample.predictor), sample.preview_weight, sample.route_weight,
                         sample.pedal_weight);
    const auto length = static_cast<std::size_t>(std::max(n, 0));
    if (length >= sizeof row) {
      // cannot happen with these formats; never write a cut row
    } else if (s.committed + s.pending.size() + length > settings_.max_session_bytes) {
      if (flush(now_ns)) {
        s.failed = true;  // no more rows: a limit, not an error
        s.info.truncated = true;
        char mb[32];
        std::snprintf(mb, sizeof mb, "%g", static_cast<double>(settings_.max_session_bytes) * 1e-6);
        s.info.truncated_reason = std::string("the CSV reached http.max_session_mb (") + mb + " MB)";
        log("session " + s.info.id + ": " + s.info.truncated_reason + "; no more rows are written");
      }
    } else {
      s.pending.append(row, length);
      ++s.pending_rows;
    }
  }
  if (!s.mcap_failed && s.mcap) {
    const auto log_time = static_cast<std::uint64_t>(
        s.wall_start_ns + static_cast<std::int64_t>(std::llround((sample.t_s - s.first_t_s) * 1e9)));
    write_vehicle_row(*s.mcap, s.vehicle_channels, log_time, sample.t_s, sample.input, sample.input_fresh,
                      sample.input_age_s, sample.felt.segment<3>(0), sample.felt.segment<3>(3));
    write_command_row(*s.mcap, s.command_channels, log_time, sample.t_s, sample.mode, name, sample.command, sample.legs,
                      sample.limiter_active, sample.felt.segment<3>(6), sample.felt.segment<3>(9), sample.fault);
  }
  if ((!s.failed || !s.mcap_failed) &&
      (s.pending.size() >= kFlushBytes || now_ns - s.last_flush_ns >= settings_.flush_interval_ns))
    flush(now_ns);
  else if (s.info.samples % 64 == 1)
    publish_open_info();  // duration and samples for /api/sessions, without locking every sample
  if (sample.mode == cueing::CueingMode::kParked) close();
}

// A mode change (and its reason, as far as the rows tell it) or an algorithm switch, as an event of
// the session: in the listing at once (every page fetches it) and in the sidecar at close.
void SessionRecorder::note_events(const SessionSample& sample, const std::string& algorithm) {
  Open& s = *open_;
  std::string text;
  if (!s.seen_first) {
    text = std::string("the session begins: ") + cueing::mode_name(sample.mode) + " under " + algorithm;
  } else if (sample.mode != s.last_mode) {
    const auto from = s.last_mode, to = sample.mode;
    using M = cueing::CueingMode;
    std::string why;
    if (to == M::kFault)
      why = std::string(": ") + (sample.fault && *sample.fault ? sample.fault : "fault");
    else if (from == M::kEngaging && to == M::kActive)
      why = " (engage fade complete)";
    else if (to == M::kParked)
      why = sample.stopping ? " (neutral reached; the server exits now)" : " (neutral reached)";
    else if (to == M::kParking)
      why = sample.stopping       ? " (server stopping: it parks before it exits)"
            : !sample.input_fresh ? " (vehicle input lost)"
                                  : " (park requested)";
    else if (to == M::kEngaging)
      why = " (engage requested)";
    text = std::string("mode ") + cueing::mode_name(from) + " → " + cueing::mode_name(to) + why;
  } else if (algorithm != s.last_algorithm) {
    text = "algorithm " + s.last_algorithm + " → " + algorithm + " (bumpless blend)";
  }
  s.seen_first = true;
  s.last_mode = sample.mode;
  if (algorithm != s.last_algorithm) s.last_algorithm = algorithm;
  if (text.empty() || s.info.events.size() >= kMaxSessionEvents) return;
  SessionNote event;
  event.t_s = sample.t_s;
  event.text = std::move(text);
  {
    char utc[32];
    const std::time_t now = std::time(nullptr);
    std::tm tm{};
    gmtime_r(&now, &tm);
    std::strftime(utc, sizeof utc, "%Y-%m-%dT%H:%M:%SZ", &tm);
    event.utc = utc;
  }
  s.info.events.push_back(event);
  std::lock_guard<std::mutex> lock(mutex_);
  if (SessionInfo* entry = listed(s.info.id)) entry->events.push_back(std::move(event));
  notes_revision_.fetch_add(1);
}

void SessionRecorder::tick(std::int64_t now_ns) {
  if (open_ && now_ns - open_->last_flush_ns >= settings_.flush_interval_ns) flush(now_ns);
}

void SessionRecorder::close() {
  if (!open_) return;
  flush(open_->last_flush_ns);  // the rows: a write(2), quick
  // fsync, the metrics (a long session: a noticeable computation) and the sidecar on a thread of
  // their own: the I/O thread also writes the platform's commands and must not wait for them.
  wait_idle();
  closing_ = std::move(open_);
  try {
    finisher_ = std::thread([this] { finish(std::move(closing_)); });
  } catch (const std::system_error&) {
    finish(std::move(closing_));  // no thread: here, then
  }
}

void SessionRecorder::wait_idle() {
  if (finisher_.joinable()) finisher_.join();
}

void SessionRecorder::finish(std::unique_ptr<Open> done) {
  Open& s = *done;
  if (s.fd >= 0) {
    if (::fsync(s.fd) != 0 && !s.failed) {
      s.info.truncated = true;
      s.info.truncated_reason = "fsync failed: " + errno_text(errno);
      log("session " + s.info.id + ": " + s.info.truncated_reason);
    }
    ::close(s.fd);
    s.fd = -1;
  }
  if (s.mcap_fd >= 0) {
    bool whole = false;
    if (!s.mcap_failed) {
      s.mcap->finish();
      const std::string& bytes = s.mcap->out();
      int error = 0;
      if (!write_all(s.mcap_fd, bytes.data(), bytes.size(), error)) {
        s.info.mcap_truncated_reason = "write failed: " + errno_text(error);
        log("session " + s.info.id + ": MCAP: " + s.info.mcap_truncated_reason);
        if (::ftruncate(s.mcap_fd, static_cast<off_t>(s.mcap_committed)) != 0) { /* a restart recovers it */
        }
      } else if (::fsync(s.mcap_fd) != 0) {
        s.info.mcap_truncated_reason = "fsync failed: " + errno_text(errno);
        log("session " + s.info.id + ": MCAP: " + s.info.mcap_truncated_reason);
      } else {
        whole = true;
      }
    }
    ::close(s.mcap_fd);
    s.mcap_fd = -1;
    if (!whole) {
      // Cut short: rewrite it complete from its whole chunks now (or at the next start-up).
      const std::string name = file_name(s.info.mcap_path);
      try {
        mcap::recover_mcap_at(dir_->fd(), name, s.info.mcap_path);
      } catch (const mcap::McapError& e) {
        if (s.mcap_committed == 0) {
          // Not even its header reached the disk: there is no recording to keep.
          log("session " + s.info.id + ": MCAP: nothing of it was written; the session has no MCAP file");
          dir_->remove(name);
        } else {
          // A file without its summary opens in no reader: not offered until it is complete.
          const std::string why = s.info.mcap_truncated_reason.empty() ? "" : s.info.mcap_truncated_reason + "; ";
          s.info.mcap_truncated_reason = why + "it could not be completed now (" + e.what() + "): " + kNotOfferedYet;
          log("session " + s.info.id + ": MCAP: " + e.what() +
              " (its whole chunks are kept: the next start completes it)");
        }
        s.info.mcap_path.clear();
      }
    }
  }
  s.info.open = false;
  set_session_metrics(s.info, s.felt, s.active, settings_);
  s.timeline->finish(s.felt, s.active, s.segment_of, settings_.sample_time_s);
  s.info.segments = s.timeline->segments();
  s.info.false_cues = s.timeline->false_cues();
  s.info.false_cues_truncated = s.timeline->false_cues_truncated();
  const std::string sidecar = s.info.id + ".json";
  {
    // The operator's markers were kept in the listed entry; a note arriving meanwhile waits for
    // notes_mutex_ and then finds the session closed (and rewrites the sidecar itself).
    std::lock_guard<std::mutex> notes_lock(notes_mutex_);
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (const SessionInfo* entry = listed(s.info.id)) s.info.notes = entry->notes;
    }
    if (const std::string error = dir_->write_atomically(sidecar, json_text(sidecar_json(s.info)), 0644, ".tmp");
        !error.empty())
      log("session " + s.info.id + ": cannot write " + sidecar + ": " + error +
          " (after a restart it is rebuilt from the CSV)");
    const std::uint64_t size =
        file_size(*dir_, s.info.id + ".csv") + file_size(*dir_, sidecar) + file_size(*dir_, s.info.id + ".mcap");
    std::lock_guard<std::mutex> lock(mutex_);
    if (SessionInfo* entry = listed(s.info.id)) {
      *entry = s.info;
      bytes_[static_cast<std::size_t>(entry - sessions_.data())] = size;
    }
  }
  enforce_total_bound(settings_.max_session_bytes + settings_.max_mcap_bytes);
}

std::string SessionRecorder::write_note_sidecar(const SessionInfo& s, bool complete) {
  if (settings_.failpoint_note_write_ns > 0) {
    log("failpoint note_write: the sidecar write of session " + s.id + " waits " +
        std::to_string(settings_.failpoint_note_write_ns / 1'000'000) + " ms");
    std::this_thread::sleep_for(std::chrono::nanoseconds(settings_.failpoint_note_write_ns));
  }
  return dir_->write_atomically(s.id + ".json", json_text(sidecar_json(s, complete)), 0644, ".tmp");
}

SessionRecorder::NoteResult SessionRecorder::add_note(const std::string& id, SessionNote note) {
  NoteResult result;
  std::lock_guard<std::mutex> notes_lock(notes_mutex_);
  SessionInfo copy;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    SessionInfo* entry = nullptr;
    if (id.empty()) {
      if (!sessions_.empty() && sessions_.back().open) entry = &sessions_.back();
    } else {
      entry = listed(id);
    }
    if (entry == nullptr) {
      result.outcome = NoteResult::Outcome::kNoSession;
      result.error =
          id.empty() ? "no session is recording (sessions run from ENGAGING to PARKED)" : "no session '" + id + "'";
      return result;
    }
    result.session = entry->id;
    if (entry->notes.size() >= kMaxSessionNotes) {
      result.outcome = NoteResult::Outcome::kFull;
      result.error =
          "session " + entry->id + " already has " + std::to_string(kMaxSessionNotes) + " notes (the most kept)";
      return result;
    }
    entry->notes.push_back(std::move(note));
    notes_revision_.fetch_add(1);
    copy = *entry;
  }
  const std::string sidecar = copy.id + ".json";
  if (copy.open) {
    // Kept for the sidecar written at close, and now in an incomplete one, which a restart after
    // kill -9 reads the notes from (the closing session's complete sidecar waits for notes_mutex_).
    if (const std::string error = write_note_sidecar(copy, false); !error.empty())
      log("session " + copy.id + ": cannot write " + sidecar + " now (" + error + "): the note is kept for its close");
    return result;
  }
  if (const std::string error = write_note_sidecar(copy, true); !error.empty()) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (SessionInfo* entry = listed(copy.id); entry != nullptr && !entry->notes.empty()) entry->notes.pop_back();
    result.outcome = NoteResult::Outcome::kWriteFailed;
    result.error = "cannot write " + session_sidecar_path(copy.csv_path) + ": " + error;
  }
  return result;
}

}  // namespace otolith::server

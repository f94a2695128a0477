// Recorded sessions (ENGAGING to PARKED): one CSV per session under http.sessions_dir, the same
// rows as MCAP next to it (ID.mcap, the channels of session_mcap.hpp) and a small sidecar JSON with
// what /api/sessions lists (metrics included). Runs on the I/O thread; sessions() may be called
// from any thread.
//
// The MCAP follows the CSV's rules: its rows are written with the CSV's (one whole chunk and its
// message indexes per flush, so the file ends at a record boundary), its summary and footer at
// close, then fsync; a failed write cuts it back to its last whole chunk and stops it (logged; the
// CSV goes on). A file without its footer (a crash, a failed write) is rewritten complete from its
// whole chunks, at close or at the next start-up. The CSV is bounded by max_session_bytes, the MCAP by max_mcap_bytes.
//
// Durability: rows are formatted into a buffer and written with write(2) at least every
// flush_interval (1 s) and whenever 64 KiB are pending, so the file always ends at a row boundary
// except for a write cut by the kernel; closing writes the rest and fsyncs. A failed write (disk
// full, file-size limit, I/O error) is detected, the file cut back to its last complete row, the
// session marked truncated with the reason, and logged once. The sidecar is written atomically
// (temporary file, fsync, rename, fsync of the directory).
//
// Start-up: the directory is created if absent (mode 0750); not a directory, a symbolic link, not
// owned by the server's user, writable by its group or others, or not writable throws
// SessionsDirError (the server may run as root: see files/directory.hpp). Every file in it is then
// opened relative to it with O_NOFOLLOW and created exclusively, so a link planted inside is never
// followed. The sessions already in it (files named as the recorder names them, ID.csv) are
// listed again; one left open by a crash (no complete sidecar, our CSV header) has a partial last
// row trimmed and its listing and metrics rebuilt from its rows, its notes taken from the
// incomplete sidecar written with each note while it recorded. Nothing of one session (bytes that
// are not UTF-8, a malformed file) stops the start: it is logged and skipped. A total-size bound deletes the oldest
// sessions first (at start-up and after each session, keeping room for a full next one: never during motion). Closing a
// session (fsync, metrics, sidecar) happens on a thread of its own.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <limits>
#include <nlohmann/json.hpp>

#include "controllers/evaluation/metrics.hpp"
#include "server/sessions/session_sample.hpp"
#include "server/sessions/session_timeline.hpp"

namespace otolith::server {
namespace files {
class Directory;
}

/// The sessions directory cannot be used (not a directory, not writable, cannot be created).
class SessionsDirError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// An operator's note on a session (POST /api/markers, POST /api/sessions/{id}/notes): a marker at
/// `t_s` on the session's time axis (the CSV's t, seconds since server start) or, with t_s NaN, a note
/// on the whole session. Kept in the sidecar; at most kMaxSessionNotes of at most kMaxNoteBytes each.
struct SessionNote {
  double t_s = std::numeric_limits<double>::quiet_NaN();
  std::string utc;  ///< when it was written, ISO 8601
  std::string text;
};
constexpr std::size_t kMaxNoteBytes = 280;
constexpr std::size_t kMaxSessionNotes = 100;
constexpr std::size_t kMaxSessionEvents = 200;

struct SessionInfo {
  std::string id, start_utc, csv_path;
  std::string mcap_path;              ///< the same session as MCAP (session_mcap.hpp); "" if none
  std::string mcap_truncated_reason;  ///< why the MCAP holds fewer rows than the CSV, or may
  double duration_s = 0.0;
  std::vector<std::string> algorithms;
  std::size_t samples = 0;  ///< samples of the session (its metrics cover them all)
  std::size_t rows = 0;     ///< rows in the CSV (fewer when truncated)
  bool truncated = false, open = false;
  std::string truncated_reason;  ///< why the CSV holds fewer rows than samples, or may
  bool recovered = false;        ///< listed again from its CSV after an unclean stop
  /// The metrics of the six felt channels and the felt score (docs/design/evaluation.md), as
  /// `otolith eval` computes them: over the rows commanded in ACTIVE mode, each command against the
  /// vehicle at the next row (a command is the platform's state one tick later). NaN: no such rows.
  std::array<evaluation::ChannelMetrics, 6> metrics{};
  double felt_score = std::numeric_limits<double>::quiet_NaN();
  /// False cues over the same rows, as `otolith eval` counts them (evaluation::is_false_cue), per
  /// channel (order kChannelNames); absent (false_cue_counts_known false) for a sidecar written before
  /// they were recorded, or without rows.
  std::array<int, 6> false_cue_counts{};
  bool false_cue_counts_known = false;
  std::vector<SessionNote> notes;  ///< oldest first
  /// The t of its first row (the CSV's time axis): notes are placed within [t_start_s,
  /// t_start_s + duration_s]. NaN when unknown (an empty session).
  double t_start_s = std::numeric_limits<double>::quiet_NaN();
  /// The session's own events, found in its rows (mode changes with their reason, algorithm
  /// switches), as notes at their time: shared with every page (GET /api/markers) and kept in the
  /// sidecar; oldest first, at most kMaxSessionEvents.
  std::vector<SessionNote> events;
  /// Along the session's time (session_timeline.hpp): its algorithm segments with their metrics and
  /// its false cues; complete once the session is closed.
  std::vector<SessionSegment> segments;
  std::vector<FalseCueSpan> false_cues;
  bool false_cues_truncated = false;
};

/// The §7 metrics of a session's six felt channels as JSON (the sidecar and GET /api/sessions):
/// {"felt_score": …, "false_cues": {"specific_force": …, "rotation": …, "by_channel": {"f_x": …,
/// …}} (null when not known), "f_x": {"rmse", "correlation", "delay_s" (null at the ±1 s edge),
/// "scale", "delay_at_window_edge"}, …}. The false cues are channel-samples, as eval's
/// false_cues_specific_force / false_cues_rotation.
nlohmann::json session_metrics_json(const SessionInfo& session);
/// The same without the false cues (a segment of a session: its false cues are its spans).
nlohmann::json session_metrics_json(const std::array<evaluation::ChannelMetrics, 6>& metrics, double felt_score);

/// Notes as JSON (the sidecar and GET /api/sessions/{id}): [{"t_s": … or null, "utc", "text"}].
nlohmann::json session_notes_json(const std::vector<SessionNote>& notes);

struct SessionRecorderSettings {
  std::string dir;
  std::uint64_t max_session_bytes = 200'000'000;  ///< a session's CSV stops growing beyond this
  std::uint64_t max_mcap_bytes = 1'000'000'000;   ///< its MCAP (about 5x the CSV per row) beyond this
  std::uint64_t max_total_bytes = 3'000'000'000;  ///< all sessions: the oldest are deleted beyond
  double sample_time_s = 0.01;                    ///< loop period (for the metrics)
  vestibular::VestibularParameters vestibular = vestibular::reid_nahon_parameters();  ///< thresholds of the felt score
  std::int64_t flush_interval_ns = 1'000'000'000;  ///< rows reach the file at least this often
  /// Test hook (OTOLITH_FAILPOINT=note_write:SECONDS, server/serve/cueing_server.hpp): every note's
  /// sidecar write sleeps this long first, as on a slow disk. 0: none.
  std::int64_t failpoint_note_write_ns = 0;
};

class SessionRecorder {
 public:
  /// Checks (creates) the directory and lists the sessions in it. Throws SessionsDirError.
  SessionRecorder(SessionRecorderSettings settings, std::vector<std::string> algorithm_names);
  ~SessionRecorder();  ///< closes an open session
  SessionRecorder(const SessionRecorder&) = delete;
  SessionRecorder& operator=(const SessionRecorder&) = delete;

  /// One sample from the loop; opens a session on the first running one, closes it on PARKED.
  void record(const SessionSample& sample, std::int64_t now_ns);
  /// Writes pending rows if the flush interval has passed (call regularly, also without samples).
  void tick(std::int64_t now_ns);
  /// Writes the pending rows; then fsync, metrics and sidecar on a thread of their own (the caller,
  /// the I/O thread, also writes the platform's commands). Nothing happens without an open session.
  void close();
  /// Waits until a closed session is complete on disk and listed with its metrics.
  void wait_idle();

  std::vector<SessionInfo> sessions() const;  ///< oldest first (thread-safe)

  /// Adds `note` to session `id` ("" = the one recording now). Thread-safe. The open session keeps
  /// it until it closes (its sidecar is written then) and writes it now into an incomplete sidecar
  /// (so that kill -9 loses nothing); a closed session's sidecar is rewritten atomically now. Either
  /// write is durable (fsync) before it returns, so it may block on the disk: call it from a thread
  /// that may wait (the HTTP server's file thread), never from the one that serves the API. The text
  /// is the caller's to check (length, characters).
  struct NoteResult {
    enum class Outcome { kAdded, kNoSession, kFull, kWriteFailed } outcome = Outcome::kAdded;
    std::string session, error;
  };
  NoteResult add_note(const std::string& id, SessionNote note);
  /// Grows with every note added (the stream frame carries it, so pages refetch the markers).
  std::uint64_t notes_revision() const { return notes_revision_.load(); }
  /// Log lines produced since the last call (I/O thread; the caller prints them).
  std::vector<std::string> take_log();  // (thread-safe)

 private:
  struct Open;
  void open_session(const SessionSample& first);
  void note_events(const SessionSample& sample, const std::string& algorithm);
  bool flush(std::int64_t now_ns);
  void fail(const std::string& reason);
  void fail_mcap(const std::string& reason);
  void write_mcap(std::int64_t now_ns);
  void enforce_total_bound(std::uint64_t reserve_bytes);
  void restore();
  bool recover(SessionInfo& s, const nlohmann::json& sidecar);  // a CSV left open by a crash
  double first_row_time(const std::string& csv_name) const;
  void publish_open_info();
  void finish(std::unique_ptr<Open> done);  // on finisher_
  void log(std::string line);
  std::string write_note_sidecar(const SessionInfo& s, bool complete);  // add_note's durable write
  SessionInfo* listed(const std::string& id);                           // under mutex_

  SessionRecorderSettings settings_;
  std::vector<std::string> names_;
  std::unique_ptr<files::Directory> dir_;  // every file is opened relative to it, never through a link
  std::unique_ptr<Open> open_;             // I/O thread
  std::unique_ptr<Open> closing_;          // handed to finisher_
  std::thread finisher_;                   // completes the last closed session

  std::mutex notes_mutex_;  // a sidecar rewrite for a note vs. the closing one (taken before mutex_)
  std::atomic<std::uint64_t> notes_revision_{0};
  mutable std::mutex mutex_;  // guards what follows
  std::vector<SessionInfo> sessions_;
  std::vector<std::uint64_t> bytes_;  ///< per listed session: its files' size on disk
  std::vector<std::string> log_;
};

/// Sidecar path of a session CSV ("…/ID.csv" → "…/ID.json").
std::string session_sidecar_path(const std::string& csv_path);
/// MCAP path of a session CSV ("…/ID.csv" → "…/ID.mcap").
std::string session_mcap_path(const std::string& csv_path);

}  // namespace otolith::server

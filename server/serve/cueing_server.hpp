// `otolith serve`: the cueing server. Threads meet only through the real-time primitives:
//   DDS listener  --TripleBuffer<ReceivedSample>-->  control loop  --SpscQueue-->  I/O thread
// The control loop runs at the configured rate on its own thread, steps the CueingEngine on the
// newest valid sample and hands commands, status and log lines to the I/O thread, which does every
// DDS write() and every print. The loop never allocates, locks, logs or writes to DDS itself.
#pragma once

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <map>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "controllers/evaluation/metrics.hpp"

#include "controllers/evaluation/perception.hpp"
#include "controllers/supervisor/cueing_engine.hpp"
#include "server/config/server_config.hpp"
#include "server/dds/dds_bridge.hpp"
#include "server/dds/ros2/ros2_input.hpp"
#include "server/inputs/input_gate.hpp"
#include "server/realtime/spsc_queue.hpp"
#include "server/realtime/timing_histogram.hpp"
#include "server/realtime/triple_buffer.hpp"
#include "server/serve/telemetry.hpp"
#include "server/sessions/session_recorder.hpp"

namespace otolith::server {

struct ReceivedSample {
  VehicleMessage message;
  std::int64_t receive_ns = 0;  ///< server clock at reception
};

/// `otolith drive`'s status as the DDS listener received it.
struct ReceivedDriveStatus {
  DriveStatusMessage message;
  std::int64_t receive_ns = 0;  ///< server clock
};
/// The newest prediction inputs (docs/reference/dds.md#prediction-inputs), as received.
struct ReceivedPreview {
  PreviewMessage message;
  std::int64_t receive_ns = 0;
};
struct ReceivedDriverInput {
  DriverMessage message;
  std::int64_t receive_ns = 0;
};

/// A line for the log, filled without allocation on the real-time thread.
struct LogLine {
  std::array<char, 160> text{};
};

/// Counters the outside (status, metrics, tests) can read at any time.
struct ServerCounters {
  std::atomic<std::uint64_t> accepted_samples{0};
  std::atomic<std::uint64_t> rejected_samples{0};  ///< non-finite or implausible
  std::atomic<std::uint64_t> stale_sequence{0};    ///< duplicate or older sequence numbers (replays)
  std::atomic<std::uint64_t> stale_stamp{0};       ///< stamp_ns not after the last accepted one
  std::atomic<std::uint64_t> sequence_jumps{0};    ///< held back: too far ahead, or a publisher's first
  std::atomic<std::uint64_t> foreign_samples{0};   ///< from another publisher than the followed one
  // The publishers (writer GUID hashes), written by the DDS listener thread.
  std::atomic<std::uint64_t> followed_publication{0};
  std::atomic<std::uint64_t> publisher_takeovers{0};  ///< times the followed publisher changed
  std::atomic<std::uint64_t> foreign_publication{0};  ///< the last foreign one heard
  std::atomic<std::int64_t> foreign_heard_ns{0};      ///< when (monotonic_ns), 0 = never
  std::atomic<int> foreign_publishers{0};             ///< distinct foreign ones live at that time
  std::atomic<std::int64_t> followed_heard_ns{0};     ///< the followed one's last sample (monotonic_ns)
  // The last takeover (not the first publisher followed): from whom, chosen by the operator or
  // by the policy, when (monotonic_ns; 0 = none yet).
  std::atomic<std::uint64_t> takeover_from{0};
  std::atomic<bool> takeover_by_operator{false};
  std::atomic<std::int64_t> takeover_ns{0};
  std::atomic<std::uint64_t> ticks{0};
  std::atomic<std::uint64_t> overruns{0};  ///< ticks that started a full period late
  std::atomic<std::uint64_t> commands_dropped{0};
  std::atomic<std::uint64_t> limiter_active_ticks{0};
  // dds.input: ros2_imu with an odometry topic (docs/guide/ros2.md).
  std::atomic<std::uint64_t> odometry_accepted{0};
  std::atomic<std::uint64_t> odometry_refused{0};      ///< by its own gate: implausible, order, foreign
  std::atomic<std::uint64_t> imu_without_odometry{0};  ///< Imu samples used with velocity 0: no fresh odometry
  // Prediction inputs: received and handed to the loop, or refused at the edge (implausible, or
  // not newer than the last one).
  std::atomic<std::uint64_t> previews_accepted{0};
  std::atomic<std::uint64_t> previews_refused{0};
  std::atomic<std::uint64_t> driver_inputs_accepted{0};
  std::atomic<std::uint64_t> driver_inputs_refused{0};
};

class CueingServer {
 public:
  /// Checks http.sessions_dir (created if absent) and lists the sessions in it: throws ConfigError
  /// (field http.sessions_dir) if it is not a usable directory, before any DDS entity exists.
  explicit CueingServer(ServerConfig config);
  ~CueingServer();

  /// Creates the DDS entities and starts the loop and I/O threads. Throws std::runtime_error.
  void start();
  /// Starts the loop and I/O threads without any DDS entity: no input arrives and commands and
  /// status go nowhere. For tests and fuzzing of what sits on top (the HTTP API), so that a switch
  /// is confirmed by a real control loop instead of timing out.
  void start_without_dds();
  /// Parks smoothly (bounded by loop.park_timeout_s), publishes the final neutral command, stops.
  void request_shutdown() { shutdown_requested_.store(true); }
  /// Whether a shutdown was requested (SIGTERM/SIGINT, a failure): the platform parks, then the
  /// server exits. The stream says so, so that a page tells it from stale input.
  bool shutdown_requested() const { return shutdown_requested_.load(); }
  /// Blocks until the loop has finished after a shutdown request.
  void wait();

  void request_engage() { engage_requested_.store(true); }
  void request_park() { park_requested_.store(true); }

  /// The operator's choice of input publisher (POST /api/input/follow): followed at its next sample
  /// within 2 s. Refused (false, `why`) while the platform is driven by a live followed publisher
  /// (park first), or when it is the followed one already. Any thread.
  bool choose_publisher(std::uint64_t publication, std::string& why);
  /// The mode the loop is in (updated every tick). Any thread.
  cueing::CueingMode mode() const { return static_cast<cueing::CueingMode>(mode_.load(std::memory_order_relaxed)); }

  /// Hands a configured algorithm to the loop, which switches to it at the next cycle boundary
  /// (request, swap at the boundary, confirm: ros2_control's pattern). Waits up to `timeout_s` for
  /// the loop's answer. One switch at a time: while a switch's blend runs, or within
  /// `min_switch_interval_s()` of the last accepted switch, the request is refused (kBusy, nothing
  /// changes), so no sequence of requests can hand the platform over faster than it settles.
  /// Call from one thread (the HTTP thread).
  enum class SwitchOutcome { kSwitched, kBusy, kTimeout };
  SwitchOutcome switch_algorithm(std::unique_ptr<cueing::MotionCueingAlgorithm> configured, double timeout_s = 1.0);
  /// Shortest time between two accepted switches: the blend, and at least 1 s.
  double min_switch_interval_s() const { return std::max(config_.switch_blend_s, 1.0); }
  /// The newest telemetry (single consumer: call from one thread only, the HTTP thread).
  const Telemetry& telemetry();
  /// Sessions recorded so far, and those found in http.sessions_dir at start-up (thread-safe).
  using SessionInfo = server::SessionInfo;
  std::vector<SessionInfo> sessions() const { return recorder_->sessions(); }
  /// An operator's note or marker on session `id` ("" = the one recording now); thread-safe.
  SessionRecorder::NoteResult add_session_note(const std::string& id, SessionNote note) {
    return recorder_->add_note(id, std::move(note));
  }
  std::uint64_t notes_revision() const { return recorder_->notes_revision(); }
  /// The algorithm parameters as they were before each run-time change (PUT /api/config, SIGHUP),
  /// newest last, at most kConfigUndoDepth: POST /api/config/undo. HTTP thread only.
  static constexpr std::size_t kConfigUndoDepth = 20;
  std::vector<std::map<std::string, ParameterValues>>& config_undo() { return config_undo_; }
  /// Grows with every change of the algorithm parameters (PUT /api/config, undo, SIGHUP): the
  /// stream carries it, so that every page refetches the configuration another client changed.
  std::uint64_t config_revision() const { return config_revision_.load(); }
  void note_config_changed() { config_revision_.fetch_add(1); }
  /// Algorithm names by index (the loop reports the index in SessionSample).
  const std::vector<std::string>& algorithm_names() const { return names_; }
  ServerConfig& mutable_config() { return config_; }  ///< HTTP thread only: algorithm parameters

  /// A thread other than the loop failed (an exception it could not handle): the name of it, or
  /// nullptr. The process then parks and exits non-zero once PARKED (main polls this).
  void report_failure(const char* what) { failure_.store(what); }
  const char* failure() const { return failure_.load(); }

  /// The newest DriveStatus of each `otolith drive` heard (by protocol and port), any thread.
  std::vector<ReceivedDriveStatus> drive_statuses() const {
    std::lock_guard<std::mutex> lock(drive_mutex_);
    std::vector<ReceivedDriveStatus> out;
    for (const auto& [key, status] : drives_) out.push_back(status);
    return out;
  }

  const ServerCounters& counters() const { return counters_; }
  const TimingHistogram<>& period_histogram() const { return period_us_; }
  const TimingHistogram<>& step_histogram() const { return step_us_; }
  const ServerConfig& config() const { return config_; }
  DdsParticipant& participant() { return *participant_; }

 private:
  void on_vehicle_sample(const VehicleMessage& message, PublicationId publication);
  void on_vehicle_preview(const PreviewMessage& message);
  void on_driver_input(const DriverMessage& message);
  GateVerdict gate_sample(const VehicleMessage& message, PublicationId publication);
  void on_ros2_imu(const otolith_wire::RosImu& imu, const otolith_wire::RosSampleOrigin& origin);
  void on_ros2_odometry(const otolith_wire::RosOdometry& odometry, const otolith_wire::RosSampleOrigin& origin);
  // The control loop (control_loop.cpp): what it carries from tick to tick, and its parts.
  struct LoopState {
    std::int64_t period_ns = 0, timeout_ns = 0, park_timeout_ns = 0, phase_offset_ns = 0;
    std::int64_t loop_start = 0, next = 0, previous_start = -1;
    ReceivedSample latest;
    bool have_input = false, fresh = false;
    std::int64_t age_ns = -1;    // of the newest sample at this tick, −1: none yet
    std::uint64_t sequence = 0;  // of the commands
    cueing::CueingMode previous_mode = cueing::CueingMode::kParked;
    bool shutting_down = false;
    std::int64_t shutdown_started = -1;
    cueing::MotionCueingAlgorithm* retired_waiting = nullptr;  // for the I/O thread to destroy
    cueing::MotionCueingAlgorithm* refused_waiting = nullptr;
    platform::Usage peak;  // since ENGAGING began
    kinematics::LegUsage peak_legs;
    bool was_running = false;
    // The prediction inputs (a preview is some 10 kB: read into the loop's own copy, no allocation).
    ReceivedPreview preview_latest;
    bool have_preview = false;
    ReceivedDriverInput driver_latest;
    bool have_driver = false;
    VehicleSample input_now;  // the newest sample with the driver's inputs while they are fresh
    prediction::FutureView future;
  };
  void control_loop();
  void apply_loop_thread_policy();
  std::int64_t wait_for_tick(LoopState& s);
  bool take_pending_switch(LoopState& s);
  void take_requests(LoopState& s, std::int64_t start);
  void read_input(LoopState& s, std::int64_t start);
  const cueing::EngineOutput& step_engine(LoopState& s, std::int64_t start);
  void publish(LoopState& s, const cueing::EngineOutput& out, std::int64_t start, bool switched);
  bool finished_parking(const cueing::EngineOutput& out, const LoopState& s, std::int64_t start);
  void command_loop();  // the DDS writes of the commands, alone; carries on after an exception
  void io_loop();       // runs io_loop_once() again after an exception, reporting it
  void io_loop_once();
  void join_output_threads();
  void set_output_priority(int below_loop, const char* thread);
  void log(const char* format, ...) __attribute__((format(printf, 2, 3)));        ///< loop thread
  void input_log(const char* format, ...) __attribute__((format(printf, 2, 3)));  ///< DDS listener thread

  ServerConfig config_;
  std::vector<std::map<std::string, ParameterValues>> config_undo_;
  std::unique_ptr<DdsParticipant> participant_;
  std::unique_ptr<cueing::CueingEngine> engine_;
  std::unique_ptr<evaluation::PerceptionMonitor> perception_;

  realtime::TripleBuffer<ReceivedSample> input_;
  realtime::TripleBuffer<ReceivedPreview> preview_;                    // from the VehiclePreview listener
  realtime::TripleBuffer<ReceivedDriverInput> driver_input_;           // from the DriverInput listener
  std::int64_t last_preview_stamp_ns_ = 0, last_driver_stamp_ns_ = 0;  // owned by their listener threads
  realtime::SpscQueue<CommandMessage, 256> commands_;
  realtime::SpscQueue<StatusMessage, 64> status_;
  realtime::SpscQueue<LogLine, 64> log_lines_;
  // `otolith drive`s: the DDS listener writes, the HTTP thread reads; neither is the control loop.
  mutable std::mutex drive_mutex_;
  std::map<std::string, ReceivedDriveStatus> drives_;

  // Input gate, owned by the DDS listener thread, and its log lines (a queue of its own: SPSC).
  InputGate gate_;
  realtime::SpscQueue<LogLine, 16> input_log_lines_;
  // dds.input: ros2_imu. The Imu listener owns the converter and gate_; the odometry listener owns
  // its own gate and hands the newest accepted velocity over wait-free.
  struct OdometryVelocity {
    Vec3 velocity = Vec3::Zero();
    std::int64_t stamp_ns = 0;
  };
  ros2::ImuConverter imu_converter_;
  InputGate odometry_gate_;
  realtime::TripleBuffer<OdometryVelocity> odometry_;

  ServerCounters counters_;
  TimingHistogram<> period_us_, step_us_;
  std::atomic<bool> shutdown_requested_{false};
  std::atomic<std::uint64_t> config_revision_{0};
  std::atomic<bool> engage_requested_{false};
  std::atomic<bool> park_requested_{false};
  std::atomic<std::uint8_t> mode_{0};                 // the loop's mode, for the input gate and HTTP
  std::atomic<std::uint64_t> chosen_publication_{0};  // the operator's choice, until chosen_until_ns_
  std::atomic<std::int64_t> chosen_until_ns_{0};
  bool blocked_takeover_logged_ = false;  // DDS listener thread: one line per silence
  std::atomic<bool> loop_done_{false};
  std::atomic<bool> io_done_{false};
  std::atomic<const char*> failure_{nullptr};
  // Test hooks, inert unless the environment variable is set, so that the failure paths can be
  // tested through the real binary:
  // - OTOLITH_FAILPOINT=io_thread:SECONDS makes the I/O thread throw once, SECONDS after the server
  //   is constructed;
  // - OTOLITH_FAILPOINT=io_stall:SECONDS makes the I/O thread sleep 2 s once, SECONDS after the
  //   server is constructed, as a stalled disk under the recorder would;
  // - OTOLITH_FAILPOINT=step:SECONDS makes the control step throw once, at the first ACTIVE tick
  //   SECONDS or more after the server is constructed, as an algorithm's update that threw would:
  //   the loop catches it and the engine goes to FAULT (CueingEngine::fail_safe). That throw
  //   allocates the exception on the loop thread: a test hook only.
  std::int64_t failpoint_io_ns_ = 0;
  std::int64_t failpoint_io_stall_ns_ = 0;
  std::int64_t failpoint_step_ns_ = 0;
  struct FailpointStep {};  // what the step failpoint throws
  std::thread loop_thread_, command_thread_, io_thread_;

  // Run-time switching and telemetry.
  std::vector<std::string> names_;
  std::atomic<cueing::MotionCueingAlgorithm*> pending_algorithm_{nullptr};
  std::atomic<std::uint64_t> switches_done_{0};
  std::atomic<std::uint64_t> switches_refused_{0};       ///< by the engine: a blend was running
  std::atomic<bool> blending_{false};                    ///< the loop's engine is blending (per tick)
  std::chrono::steady_clock::time_point last_switch_{};  ///< HTTP thread only
  realtime::SpscQueue<cueing::MotionCueingAlgorithm*, 16> retired_;
  realtime::TripleBuffer<Telemetry> telemetry_buffer_;
  Telemetry telemetry_;
  realtime::SpscQueue<SessionSample, 2048> session_samples_;

  // Session recording (I/O thread), listing (any thread).
  std::unique_ptr<SessionRecorder> recorder_;
};

}  // namespace otolith::server

// `otolith serve`: the cueing server. Threads meet only through the real-time primitives:
//   DDS listener  --TripleBuffer<ReceivedSample>-->  control loop  --SpscQueue-->  I/O thread
// The control loop runs at the configured rate on its own thread, steps the CueingEngine on the
// newest valid sample and hands commands, status and log lines to the I/O thread, which does every
// DDS write() and every print. The loop never allocates, locks, logs or writes to DDS itself.
#pragma once

#include <array>
#include <atomic>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "controllers/evaluation/metrics.hpp"

#include "controllers/evaluation/perception.hpp"
#include "controllers/supervisor/cueing_engine.hpp"
#include "server/app/telemetry.hpp"
#include "server/app/timing_histogram.hpp"
#include "server/config/server_config.hpp"
#include "server/dds/dds_bridge.hpp"
#include "server/realtime/spsc_queue.hpp"
#include "server/realtime/triple_buffer.hpp"

namespace otolith::server {

struct ReceivedSample {
  VehicleMessage message;
  std::int64_t receive_ns = 0;  ///< server clock at reception
};

/// A line for the log, filled without allocation on the real-time thread.
struct LogLine {
  std::array<char, 160> text{};
};

/// Counters the outside (status, metrics, tests) can read at any time.
struct ServerCounters {
  std::atomic<std::uint64_t> accepted_samples{0};
  std::atomic<std::uint64_t> rejected_samples{0};   ///< non-finite or implausible
  std::atomic<std::uint64_t> stale_sequence{0};     ///< duplicate or older sequence numbers
  std::atomic<std::uint64_t> ticks{0};
  std::atomic<std::uint64_t> overruns{0};           ///< ticks that started a full period late
  std::atomic<std::uint64_t> commands_dropped{0};
  std::atomic<std::uint64_t> limiter_active_ticks{0};
};

class CueingServer {
 public:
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
  /// Blocks until the loop has finished after a shutdown request.
  void wait();

  void request_engage() { engage_requested_.store(true); }
  void request_park() { park_requested_.store(true); }

  /// Hands a configured algorithm to the loop, which switches to it at the next cycle boundary
  /// (request, swap at the boundary, confirm: ros2_control's pattern). Waits up to `timeout_s` for
  /// the loop's confirmation; false if it did not come (the switch then still happens).
  bool switch_algorithm(std::unique_ptr<cueing::MotionCueingAlgorithm> configured, double timeout_s = 1.0);
  /// The newest telemetry (single consumer: call from one thread only, the HTTP thread).
  const Telemetry& telemetry();
  /// Sessions recorded so far (thread-safe).
  struct SessionInfo {
    std::string id, start_utc, csv_path;
    double duration_s = 0.0;
    std::vector<std::string> algorithms;
    std::size_t samples = 0;
    bool truncated = false, open = false;
    std::array<evaluation::ChannelMetrics, 6> metrics{};
  };
  std::vector<SessionInfo> sessions() const;
  /// Algorithm names by index (the loop reports the index in SessionSample).
  const std::vector<std::string>& algorithm_names() const { return names_; }
  ServerConfig& mutable_config() { return config_; }  ///< HTTP thread only: algorithm parameters

  const ServerCounters& counters() const { return counters_; }
  const TimingHistogram<>& period_histogram() const { return period_us_; }
  const TimingHistogram<>& step_histogram() const { return step_us_; }
  const ServerConfig& config() const { return config_; }
  DdsParticipant& participant() { return *participant_; }

 private:
  void on_vehicle_sample(const VehicleMessage& message, PublicationId publication);
  void control_loop();
  void io_loop();
  void record(const SessionSample& sample);
  void close_session();
  void log(const char* format, ...) __attribute__((format(printf, 2, 3)));

  ServerConfig config_;
  std::unique_ptr<DdsParticipant> participant_;
  std::unique_ptr<cueing::CueingEngine> engine_;
  std::unique_ptr<evaluation::PerceptionMonitor> perception_;

  realtime::TripleBuffer<ReceivedSample> input_;
  realtime::SpscQueue<CommandMessage, 256> commands_;
  realtime::SpscQueue<StatusMessage, 64> status_;
  realtime::SpscQueue<LogLine, 64> log_lines_;

  // Input gate state, owned by the DDS listener thread.
  PublicationId last_publication_ = 0;
  std::uint64_t last_sequence_ = 0;
  bool have_sequence_ = false;

  ServerCounters counters_;
  TimingHistogram<> period_us_, step_us_;
  std::atomic<bool> shutdown_requested_{false};
  std::atomic<bool> engage_requested_{false};
  std::atomic<bool> park_requested_{false};
  std::atomic<bool> loop_done_{false};
  std::atomic<bool> io_done_{false};
  std::thread loop_thread_, io_thread_;

  // Run-time switching and telemetry.
  std::vector<std::string> names_;
  std::atomic<cueing::MotionCueingAlgorithm*> pending_algorithm_{nullptr};
  std::atomic<std::uint64_t> switches_done_{0};
  realtime::SpscQueue<cueing::MotionCueingAlgorithm*, 16> retired_;
  realtime::TripleBuffer<Telemetry> telemetry_buffer_;
  Telemetry telemetry_;
  realtime::SpscQueue<SessionSample, 2048> session_samples_;

  // Session recording (I/O thread), listing (any thread, under the mutex).
  struct OpenSession;
  std::unique_ptr<OpenSession> open_session_;
  mutable std::mutex sessions_mutex_;
  std::vector<SessionInfo> sessions_;
};

}  // namespace otolith::server

// The output loop: one thread at the controller's rate (absolute clock_nanosleep deadlines; at the
// server's own rate the deadlines are slewed, by at most 2 % of a period a tick, to fall
// drive.phase_offset_ms after the commands arrive, so every frame carries a fresh command). Each
// tick takes the newest command (a wait-free triple buffer filled by the DDS listener), steps the
// safety machine, maps the channels to controller units (clamped into the configured range: no
// value outside it is ever sent), encodes one frame per output and hands each to its writer thread
// (a wait-free latest-value box). It never allocates, locks, logs or writes to a port: the writers
// do the writes (which may block), the main thread prints the lines it queues.
#pragma once

#include <atomic>
#include <memory>
#include <vector>

#include "server/drive/drive_config.hpp"
#include "server/drive/output_writer.hpp"
#include "server/drive/safety.hpp"
#include "server/realtime/spsc_queue.hpp"
#include "server/realtime/triple_buffer.hpp"

namespace otolith::server::drive {

/// Channel values → each output's frame.
class FrameEncoder {
 public:
  explicit FrameEncoder(const DriveConfig& config) : c_(config) {}
  /// `values` in controller units (inside the range), `rates` in controller units per second.
  void encode(std::size_t output, const Values& values, const Values& rates, Frame& out) const;

 private:
  const DriveConfig& c_;
};

/// What the loop shows the outside (status, tests), written by the loop only.
struct LoopCounters {
  std::atomic<std::uint8_t> state{0};      ///< DriveState
  std::atomic<std::uint8_t> last_hold{0};  ///< HoldReason
  std::atomic<std::uint64_t> ticks{0}, frames{0}, overruns{0}, holds{0}, parks{0};
  std::atomic<std::uint64_t> rejoins{0};  ///< FOLLOW → JOIN: a command two periods late or more, caught again
  std::array<std::atomic<double>, kChannels> values{};  ///< the last values sent, controller units
  std::atomic<bool> done{false};
};

class OutputLoop {
 public:
  OutputLoop(const DriveConfig& config, std::vector<std::unique_ptr<OutputWriter>>& writers,
             realtime::TripleBuffer<CommandSample>& input);

  /// Runs ticks until DONE; then returns (the last frame submitted).
  void run();
  /// One tick at `now_ns` (run() calls it; tests call it directly, with writers not started).
  void tick(std::int64_t now_ns);
  void request_exit() { exit_requested_.store(true, std::memory_order_release); }

  const LoopCounters& counters() const { return counters_; }
  /// When the command the last tick took arrived (0: it took none).
  std::int64_t consumed_receive_ns() const { return consumed_receive_ns_; }
  realtime::SpscQueue<DriveLogLine, 64>& log_lines() { return log_; }
  const SafetyMachine& safety() const { return safety_; }
  /// The controller's values for `home` (before anything is sent) as the last value "sent".
  const Values& last_sent() const { return sent_; }

 private:
  void log_event();
  void log(const char* format, ...) __attribute__((format(printf, 2, 3)));

  const DriveConfig& c_;
  std::vector<std::unique_ptr<OutputWriter>>& writers_;
  realtime::TripleBuffer<CommandSample>& input_;
  SafetyMachine safety_;
  FrameEncoder encoder_;
  std::atomic<bool> exit_requested_{false};
  LoopCounters counters_;
  realtime::SpscQueue<DriveLogLine, 64> log_;

  // Per output (sized at construction, never resized).
  std::vector<std::uint32_t> acked_epoch_;
  std::vector<bool> was_up_;
  std::vector<Values> last_written_;
  OutgoingFrame frame_;
  Values sent_{};
  std::uint64_t frame_id_ = 0, event_serial_ = 0;
  DriveState logged_state_ = DriveState::kIdle;
  std::int64_t consumed_receive_ns_ = 0;  ///< arrival of the command this tick took, 0 for none
};

}  // namespace otolith::server::drive

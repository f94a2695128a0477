// One thread per output port: takes the output loop's frames from a short wait-free queue and writes
// them in order (so the controller receives every tick's frame, one period apart in position, even
// when this thread runs late), and on a failure reports it, closes the port and opens it again with
// backoff (0.1 s doubling to 2 s). A port that blocks never delays the loop: when the queue is full
// (the port has taken nothing for kQueuedFrames periods) the loop's frame is dropped and counted.
//
// A port that comes back must not be sent a frame computed for a controller that missed the frames
// in between: every successful open starts a new epoch, frames carry the epoch the loop made them
// for, and the writer drops those of an older one until the loop has taken the controller's
// position (the last frame written before the failure) as its own and parks from there.
#pragma once

#include <atomic>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include <semaphore.h>

#include "server/drive/channels.hpp"
#include "server/drive/protocols.hpp"
#include "server/drive/transport.hpp"
#include "server/realtime/spsc_queue.hpp"
#include "server/realtime/timing_histogram.hpp"
#include "server/realtime/triple_buffer.hpp"

namespace otolith::server::drive {

struct OutgoingFrame {
  Frame frame;
  std::uint64_t id = 0;                 ///< the loop's frame counter
  std::uint32_t epoch = 0;              ///< the writer's epoch the loop made it for
  std::uint64_t command_sequence = 0;   ///< the command it carries (FOLLOW), 0 for none
  std::int64_t command_stamp_ns = 0;    ///< that command's server stamp (CLOCK_MONOTONIC)
  std::int64_t command_receive_ns = 0;  ///< when the drive received it
  Values values{};                      ///< the channel values it encodes [m or rad]
};

struct WrittenFrame {
  std::uint64_t id = 0;
  Values values{};
};

/// A line for the log, filled without allocation.
struct DriveLogLine {
  std::array<char, 200> text{};
};

class OutputWriter {
 public:
  /// `realtime_priority` > 0: the thread runs SCHED_FIFO at it.
  OutputWriter(std::unique_ptr<Transport> transport, double rate_hz, int realtime_priority = 0);
  ~OutputWriter();
  OutputWriter(const OutputWriter&) = delete;
  OutputWriter& operator=(const OutputWriter&) = delete;

  void start();
  void stop();

  static constexpr std::size_t kQueuedFrames = 16;

  // The output loop's side (wait-free).
  void submit(const OutgoingFrame& frame);
  /// The newest frame written since the last call.
  bool read_written(WrittenFrame& out) { return written_.read(out); }
  std::uint32_t epoch() const { return epoch_.load(std::memory_order_acquire); }
  bool up() const { return up_.load(std::memory_order_acquire); }

  // Anyone's side.
  const std::string& name() const { return transport_->name(); }
  std::uint64_t frames_written() const { return frames_written_.load(std::memory_order_relaxed); }
  std::uint64_t frames_dropped() const { return frames_dropped_.load(std::memory_order_relaxed) + frames_.dropped(); }
  std::uint64_t write_errors() const { return write_errors_.load(std::memory_order_relaxed); }
  std::uint64_t last_written_id() const { return last_written_id_.load(std::memory_order_acquire); }
  std::string last_error() const;
  /// Command stamp → frame written, and command received → frame written [µs], one sample per command.
  const TimingHistogram<>& command_to_write_us() const { return command_to_write_us_; }
  const TimingHistogram<>& receive_to_write_us() const { return receive_to_write_us_; }
  /// Lines to print (the main thread pops them).
  realtime::SpscQueue<DriveLogLine, 64>& log_lines() { return log_; }
  /// The open transport, before start() only (ODrive feedback at start-up).
  Transport& transport() { return *transport_; }

 private:
  void run();
  void report(const char* format, ...) __attribute__((format(printf, 2, 3)));
  void set_error(const std::string& text);

  std::unique_ptr<Transport> transport_;
  double rate_hz_;
  int realtime_priority_;
  realtime::SpscQueue<OutgoingFrame, kQueuedFrames> frames_;
  realtime::TripleBuffer<WrittenFrame> written_;
  realtime::SpscQueue<DriveLogLine, 64> log_;
  sem_t wake_{};  // the reopen backoff's sleep (the queue has its own semaphore)
  std::atomic<bool> stop_{false}, up_{false};
  std::atomic<std::uint32_t> epoch_{0};
  std::atomic<std::uint64_t> frames_written_{0}, frames_dropped_{0}, write_errors_{0}, last_written_id_{0};
  mutable std::mutex error_mutex_;  // the writer and the status thread; never the output loop
  std::string last_error_;
  TimingHistogram<> command_to_write_us_, receive_to_write_us_;
  std::thread thread_;
};

}  // namespace otolith::server::drive

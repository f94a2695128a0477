#include "server/drive/output_writer.hpp"

#include <pthread.h>
#include <sched.h>

#include <algorithm>
#include <cerrno>
#include <cstdarg>
#include <cstdio>
#include <ctime>

#include "server/realtime/clock.hpp"

namespace otolith::server::drive {
namespace {

constexpr double kFirstBackoffS = 0.1, kLastBackoffS = 2.0;

void wait_on(sem_t& sem, std::int64_t timeout_ns) {
  timespec deadline{};
  clock_gettime(CLOCK_REALTIME, &deadline);
  const std::int64_t ns = deadline.tv_nsec + timeout_ns;
  deadline.tv_sec += static_cast<time_t>(ns / 1'000'000'000);
  deadline.tv_nsec = static_cast<long>(ns % 1'000'000'000);
  while (sem_timedwait(&sem, &deadline) != 0 && errno == EINTR) {
  }
}

}  // namespace

OutputWriter::OutputWriter(std::unique_ptr<Transport> transport, double rate_hz, int realtime_priority)
    : transport_(std::move(transport)), rate_hz_(rate_hz), realtime_priority_(realtime_priority) {
  sem_init(&wake_, 0, 0);
}

OutputWriter::~OutputWriter() {
  stop();
  sem_destroy(&wake_);
}

void OutputWriter::start() {
  if (transport_->is_open()) {  // opened at start-up (ODrive feedback): the first epoch
    epoch_.store(1, std::memory_order_release);
    up_.store(true, std::memory_order_release);
  }
  thread_ = std::thread([this] { run(); });
}

void OutputWriter::stop() {
  stop_.store(true);
  sem_post(&wake_);
  frames_.wake();
  if (thread_.joinable()) thread_.join();
}

void OutputWriter::submit(const OutgoingFrame& frame) {
  frames_.push(frame);  // never blocks; full: dropped and counted
}

std::string OutputWriter::last_error() const {
  std::lock_guard<std::mutex> lock(error_mutex_);
  return last_error_;
}

void OutputWriter::set_error(const std::string& text) {
  std::lock_guard<std::mutex> lock(error_mutex_);
  last_error_ = text;
}

void OutputWriter::report(const char* format, ...) {
  DriveLogLine line;
  va_list args;
  va_start(args, format);
  std::vsnprintf(line.text.data(), line.text.size(), format, args);
  va_end(args);
  log_.push(line);
}

void OutputWriter::run() {
  if (realtime_priority_ > 0) {
    sched_param p{};
    p.sched_priority = realtime_priority_;
    if (pthread_setschedparam(pthread_self(), SCHED_FIFO, &p) != 0)
      report("otolith drive: %s: warning: cannot set SCHED_FIFO priority %d for its writer", transport_->name().c_str(),
             realtime_priority_);
  }
  double backoff_s = kFirstBackoffS;
  std::int64_t next_try_ns = 0;
  std::string error, last_reported;
  std::uint64_t last_sequence = 0;
  // A frame may take a few periods on a slow line; beyond that the port is stuck.
  const int timeout_ms = static_cast<int>(std::max(50.0, 5000.0 / rate_hz_));
  while (!stop_.load()) {
    if (!transport_->is_open()) {
      const std::int64_t now = monotonic_ns();
      if (now < next_try_ns) {
        wait_on(wake_, std::min<std::int64_t>(next_try_ns - now, 50'000'000));
        continue;
      }
      if (transport_->open(error)) {
        epoch_.fetch_add(1, std::memory_order_acq_rel);
        up_.store(true, std::memory_order_release);
        report("otolith drive: %s: open%s", transport_->name().c_str(),
               write_errors_.load() > 0 ? "ed again: parking from the last position it was sent" : "");
        backoff_s = kFirstBackoffS;
        last_reported.clear();
      } else {
        if (error != last_reported) {  // once per distinct reason, not every retry
          report("otolith drive: %s: %s (retrying every %.1f s at most)", transport_->name().c_str(), error.c_str(),
                 kLastBackoffS);
          last_reported = error;
        }
        set_error(error);
        next_try_ns = now + static_cast<std::int64_t>(backoff_s * 1e9);
        backoff_s = std::min(2.0 * backoff_s, kLastBackoffS);
      }
      continue;
    }
    OutgoingFrame f;
    if (!frames_.pop(f)) {
      frames_.wait(std::chrono::milliseconds(100));
      continue;
    }
    if (f.epoch != epoch_.load(std::memory_order_acquire)) {  // made for the controller before it went away
      frames_dropped_.fetch_add(1, std::memory_order_relaxed);
      continue;
    }
    const WriteResult r = transport_->write_all(f.frame.bytes.data(), f.frame.size, timeout_ms, error);
    const std::int64_t written_ns = monotonic_ns();
    if (r == WriteResult::kOk) {
      frames_written_.fetch_add(1, std::memory_order_relaxed);
      written_.write({f.id, f.values});
      last_written_id_.store(f.id, std::memory_order_release);
      if (f.command_sequence != 0 && f.command_sequence != last_sequence) {
        last_sequence = f.command_sequence;
        command_to_write_us_.record(static_cast<double>(written_ns - f.command_stamp_ns) * 1e-3);
        receive_to_write_us_.record(static_cast<double>(written_ns - f.command_receive_ns) * 1e-3);
      }
      continue;
    }
    // Unplugged, hung up, stuck: report, close, reopen with backoff. The frame is not retried: the
    // controller gets the loop's newest once the loop has re-planned from what it last received.
    write_errors_.fetch_add(1, std::memory_order_relaxed);
    set_error(error);
    report("otolith drive: %s: %s: closing it, holding and parking; reopening", transport_->name().c_str(),
           error.c_str());
    up_.store(false, std::memory_order_release);
    transport_->close();
    last_reported.clear();
    next_try_ns = monotonic_ns() + static_cast<std::int64_t>(backoff_s * 1e9);
    backoff_s = std::min(2.0 * backoff_s, kLastBackoffS);
  }
}

}  // namespace otolith::server::drive

#include "server/app/cueing_server.hpp"

#include <pthread.h>
#include <sched.h>

#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstring>

#include "controllers/core/vehicle_sample_check.hpp"
#include "server/app/clock.hpp"

namespace otolith::server {
namespace {
// Older sequence numbers within this window are duplicates or reordering; further back is a
// publisher that restarted its count, which is accepted.
constexpr std::uint64_t kReorderWindow = 1000;
}  // namespace

CueingServer::CueingServer(ServerConfig config) : config_(std::move(config)) {
  engine_ = std::make_unique<cueing::CueingEngine>(
      config_.context, config_.engine, make_configured_algorithm(config_, config_.active_algorithm));
  perception_ = std::make_unique<evaluation::PerceptionMonitor>(
      config_.context.vestibular, config_.context.sample_time_s, config_.simulator_head_offset_m);
}

CueingServer::~CueingServer() {
  request_shutdown();
  if (loop_thread_.joinable()) loop_thread_.join();
  io_done_.store(true);
  commands_.wake();
  if (io_thread_.joinable()) io_thread_.join();
}

void CueingServer::log(const char* format, ...) {
  LogLine line;
  va_list args;
  va_start(args, format);
  std::vsnprintf(line.text.data(), line.text.size(), format, args);  // no allocation
  va_end(args);
  log_lines_.push(line);
  commands_.wake();
}

void CueingServer::start() {
  DdsEndpointSettings dds;
  dds.domain = config_.dds.domain;
  dds.profile_file = config_.dds.profile_file;
  dds.profile = config_.dds.profile;
  dds.participant_name = "otolith-server";
  participant_ = std::make_unique<DdsParticipant>(dds);
  participant_->advertise_platform_command(config_.dds.platform_command_topic);
  participant_->advertise_cueing_status(config_.dds.cueing_status_topic);
  participant_->subscribe_vehicle_state(
      config_.dds.vehicle_state_topic,
      [this](const VehicleMessage& m, PublicationId p) { on_vehicle_sample(m, p); });
  io_thread_ = std::thread([this] { io_loop(); });
  loop_thread_ = std::thread([this] { control_loop(); });
}

void CueingServer::wait() {
  if (loop_thread_.joinable()) loop_thread_.join();
  io_done_.store(true);
  commands_.wake();
  if (io_thread_.joinable()) io_thread_.join();
}

void CueingServer::on_vehicle_sample(const VehicleMessage& message, PublicationId publication) {
  if (implausibility(message.sample) != nullptr) {
    counters_.rejected_samples.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  if (have_sequence_ && publication == last_publication_ && message.sequence_number <= last_sequence_ &&
      last_sequence_ - message.sequence_number < kReorderWindow) {
    counters_.stale_sequence.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  have_sequence_ = true;
  last_publication_ = publication;
  last_sequence_ = message.sequence_number;
  counters_.accepted_samples.fetch_add(1, std::memory_order_relaxed);
  input_.write(ReceivedSample{message, monotonic_ns()});
}

void CueingServer::control_loop() {
  if (config_.loop.realtime_priority > 0) {
    sched_param p{};
    p.sched_priority = config_.loop.realtime_priority;
    if (pthread_setschedparam(pthread_self(), SCHED_FIFO, &p) != 0)
      log("warning: cannot set SCHED_FIFO priority %d (needs CAP_SYS_NICE); running unprivileged",
          config_.loop.realtime_priority);
  }
  const double dt = config_.context.sample_time_s;
  const auto period_ns = static_cast<std::int64_t>(std::llround(dt * 1e9));
  const auto timeout_ns = static_cast<std::int64_t>(config_.loop.input_timeout_s * 1e9);
  const std::int64_t park_timeout_ns = static_cast<std::int64_t>(config_.loop.park_timeout_s * 1e9);

  ReceivedSample latest;
  bool have_input = false;
  std::uint64_t sequence = 0;
  cueing::CueingMode previous_mode = engine_->mode();
  std::int64_t shutdown_started = -1;
  std::int64_t next = monotonic_ns() + period_ns;
  std::int64_t previous_start = -1;
  const auto& algorithm_name = engine_->algorithm().name();
  log("control loop: %.0f Hz, algorithm %.*s, mode %s", 1.0 / dt, static_cast<int>(algorithm_name.size()),
      algorithm_name.data(), cueing::mode_name(previous_mode));

  while (true) {
    sleep_until_ns(next);
    const std::int64_t start = monotonic_ns();
    if (previous_start >= 0) {
      const double period_us = static_cast<double>(start - previous_start) * 1e-3;
      period_us_.record(period_us);
    }
    previous_start = start;
    next += period_ns;
    if (start - next > period_ns) {  // fell a whole period behind: do not try to catch up
      counters_.overruns.fetch_add(1, std::memory_order_relaxed);
      next = start + period_ns;
    }

    if (engage_requested_.exchange(false)) engine_->request_engage();
    if (park_requested_.exchange(false)) engine_->request_park();
    const bool shutting_down = shutdown_requested_.load();
    if (shutting_down && shutdown_started < 0) {
      shutdown_started = start;
      engine_->request_park();
      log("shutdown requested: parking");
    }

    if (input_.read(latest)) have_input = true;
    const std::int64_t age_ns = have_input ? start - latest.receive_ns : -1;
    const bool fresh = have_input && age_ns <= timeout_ns && !shutting_down;

    const cueing::EngineOutput& out = engine_->step(have_input ? &latest.message.sample : nullptr, fresh);
    const evaluation::Felt& felt = perception_->step(out.vehicle_at_head, out.command);

    CommandMessage command;
    command.sequence_number = ++sequence;
    command.stamp_ns = monotonic_ns();
    command.source_stamp_ns = have_input ? latest.message.stamp_ns : 0;
    command.mode = out.mode;
    command.state = out.command;
    if (!commands_.push(command)) counters_.commands_dropped.fetch_add(1, std::memory_order_relaxed);
    if (out.limiter_active) counters_.limiter_active_ticks.fetch_add(1, std::memory_order_relaxed);

    const double step_us = static_cast<double>(monotonic_ns() - start) * 1e-3;
    step_us_.record(step_us);
    const std::uint64_t tick = counters_.ticks.fetch_add(1, std::memory_order_relaxed) + 1;

    if (out.mode != previous_mode) {
      if (out.mode == cueing::CueingMode::kFault)
        log("mode %s -> %s: %s", cueing::mode_name(previous_mode), cueing::mode_name(out.mode),
            engine_->fault_reason());
      else
        log("mode %s -> %s", cueing::mode_name(previous_mode), cueing::mode_name(out.mode));
      previous_mode = out.mode;
    }

    if (tick % static_cast<std::uint64_t>(config_.loop.status_divider) == 0) {
      StatusMessage s;
      s.sequence_number = tick;
      s.stamp_ns = command.stamp_ns;
      s.mode = out.mode;
      const auto name = engine_->algorithm().name();
      std::memcpy(s.algorithm.data(), name.data(), std::min(name.size(), s.algorithm.size() - 1));
      s.felt_vehicle_specific_force = felt.vehicle.specific_force;
      s.felt_vehicle_angular_velocity = felt.vehicle.angular_velocity;
      s.felt_platform_specific_force = felt.platform.specific_force;
      s.felt_platform_angular_velocity = felt.platform.angular_velocity;
      const platform::Usage u = platform::usage(out.command, config_.context.limits);
      s.position_usage = u.position;
      s.input_age_s = age_ns >= 0 ? static_cast<double>(age_ns) * 1e-9 : -1.0;
      s.rejected_samples = counters_.rejected_samples.load(std::memory_order_relaxed);
      s.step_time_us = step_us;
      s.period_jitter_us = std::abs(static_cast<double>(start - (next - period_ns)) * 1e-3);
      s.limiter_active = out.limiter_active;
      status_.push(s);
    }

    if (shutting_down) {
      const bool parked = out.mode == cueing::CueingMode::kParked ||
                          (out.mode == cueing::CueingMode::kFault && platform::is_neutral(out.command));
      if (parked || start - shutdown_started > park_timeout_ns) {
        if (!parked) log("park timeout: exiting before neutral was reached");
        break;
      }
    }
  }
  loop_done_.store(true);
  commands_.wake();
}

void CueingServer::io_loop() {
  CommandMessage command;
  StatusMessage status;
  LogLine line;
  while (true) {
    commands_.wait(std::chrono::milliseconds(50));
    while (log_lines_.pop(line)) {
      std::fprintf(stderr, "otolith: %s\n", line.text.data());
    }
    while (commands_.pop(command)) participant_->write(command);
    while (status_.pop(status)) participant_->write(status);
    if (io_done_.load() && loop_done_.load()) {
      while (log_lines_.pop(line)) std::fprintf(stderr, "otolith: %s\n", line.text.data());
      while (commands_.pop(command)) participant_->write(command);
      break;
    }
  }
}

}  // namespace otolith::server

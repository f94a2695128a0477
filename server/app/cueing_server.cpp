#include "server/app/cueing_server.hpp"

#include <pthread.h>
#include <sched.h>

#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <algorithm>
#include <filesystem>

#include "controllers/core/vehicle_sample_check.hpp"
#include "server/app/clock.hpp"

namespace otolith::server {
namespace {
// Older sequence numbers within this window are duplicates or reordering; further back is a
// publisher that restarted its count, which is accepted.
constexpr std::uint64_t kReorderWindow = 1000;
}  // namespace

struct CueingServer::OpenSession {
  SessionInfo info;
  std::FILE* file = nullptr;
  std::size_t bytes = 0, max_bytes = 0;
  std::array<std::vector<double>, 12> felt;  // for the metrics at the end
  double felt_start_s = 0.0;
};

CueingServer::CueingServer(ServerConfig config) : config_(std::move(config)) {
  names_ = cueing::algorithm_names();
  const std::string& first = config_.active_algorithm;
  std::memcpy(telemetry_.algorithm.data(), first.data(), std::min(first.size(), telemetry_.algorithm.size() - 1));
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
  delete pending_algorithm_.exchange(nullptr);
  cueing::MotionCueingAlgorithm* retired = nullptr;
  while (retired_.pop(retired)) delete retired;
}

bool CueingServer::switch_algorithm(std::unique_ptr<cueing::MotionCueingAlgorithm> configured, double timeout_s) {
  const std::uint64_t before = switches_done_.load();
  // A switch not yet taken by the loop is replaced by the newer one.
  delete pending_algorithm_.exchange(configured.release());
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (switches_done_.load() == before && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  return switches_done_.load() != before;
}

const Telemetry& CueingServer::telemetry() {
  telemetry_buffer_.read(telemetry_);
  return telemetry_;
}

std::vector<CueingServer::SessionInfo> CueingServer::sessions() const {
  std::lock_guard<std::mutex> lock(sessions_mutex_);
  return sessions_;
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
  start_without_dds();
}

void CueingServer::start_without_dds() {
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
  const std::int64_t loop_start = monotonic_ns();
  cueing::MotionCueingAlgorithm* retired_waiting = nullptr;
  platform::Usage peak;
  bool was_running = false;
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

    if (cueing::MotionCueingAlgorithm* incoming = pending_algorithm_.exchange(nullptr)) {
      engine_->switch_algorithm(std::unique_ptr<cueing::MotionCueingAlgorithm>(incoming), config_.switch_blend_s);
      switches_done_.fetch_add(1);
      const auto n = engine_->algorithm().name();
      log("algorithm switched to %.*s (blend %.1f s)", static_cast<int>(n.size()), n.data(), config_.switch_blend_s);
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

    // Retired algorithms are destroyed on the I/O thread, never here.
    if (retired_waiting == nullptr) retired_waiting = engine_->take_retired().release();
    if (retired_waiting != nullptr && retired_.push(retired_waiting)) retired_waiting = nullptr;

    const platform::Usage usage = platform::usage(out.command, config_.context.limits);
    const bool running = out.mode == cueing::CueingMode::kEngaging || out.mode == cueing::CueingMode::kActive;
    if (running && !was_running) peak = platform::Usage{};
    was_running = running;
    for (std::size_t i = 0; i < kDofCount; ++i) {
      peak.position[i] = std::max(peak.position[i], usage.position[i]);
      peak.velocity[i] = std::max(peak.velocity[i], usage.velocity[i]);
      peak.acceleration[i] = std::max(peak.acceleration[i], usage.acceleration[i]);
    }
    const auto active_name = engine_->algorithm().name();
    std::uint8_t active_index = 0;
    for (std::size_t i = 0; i < names_.size(); ++i)
      if (names_[i] == active_name) active_index = static_cast<std::uint8_t>(i);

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

    {
      Telemetry t;
      t.tick = tick;
      t.t_s = static_cast<double>(start - loop_start) * 1e-9;
      t.mode = out.mode;
      std::memcpy(t.algorithm.data(), active_name.data(), std::min(active_name.size(), t.algorithm.size() - 1));
      t.fault = engine_->fault_reason();
      t.felt_vehicle_f = felt.vehicle.specific_force;
      t.felt_vehicle_w = felt.vehicle.angular_velocity;
      t.felt_platform_f = felt.platform.specific_force;
      t.felt_platform_w = felt.platform.angular_velocity;
      t.command = out.command;
      t.usage = usage;
      t.peak_usage = peak;
      t.limiter_active = out.limiter_active;
      t.input_age_s = age_ns >= 0 ? static_cast<double>(age_ns) * 1e-9 : -1.0;
      t.step_us = step_us;
      t.blending = engine_->blending();
      telemetry_buffer_.write(t);
      SessionSample r;
      r.t_s = t.t_s;
      r.mode = out.mode;
      r.algorithm_index = active_index;
      r.felt << felt.vehicle.specific_force, felt.vehicle.angular_velocity, felt.platform.specific_force,
          felt.platform.angular_velocity;
      r.command = out.command;
      r.limiter_active = out.limiter_active;
      session_samples_.push(r);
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
      s.position_usage = usage.position;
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
    while (commands_.pop(command)) if (participant_) participant_->write(command);
    while (status_.pop(status)) if (participant_) participant_->write(status);
    cueing::MotionCueingAlgorithm* retired = nullptr;
    while (retired_.pop(retired)) delete retired;
    SessionSample sample;
    while (session_samples_.pop(sample)) record(sample);
    if (io_done_.load() && loop_done_.load()) {
      while (session_samples_.pop(sample)) record(sample);
      close_session();
      while (log_lines_.pop(line)) std::fprintf(stderr, "otolith: %s\n", line.text.data());
      while (commands_.pop(command)) if (participant_) participant_->write(command);
      break;
    }
  }
}

void CueingServer::record(const SessionSample& sample) {
  using cueing::CueingMode;
  const bool running = sample.mode == CueingMode::kEngaging || sample.mode == CueingMode::kActive;
  if (!open_session_) {
    if (!running) return;
    open_session_ = std::make_unique<OpenSession>();
    OpenSession& s = *open_session_;
    const std::time_t now = std::time(nullptr);
    std::tm utc{};
    gmtime_r(&now, &utc);
    char id[32], iso[32];
    std::strftime(id, sizeof id, "%Y%m%d-%H%M%S", &utc);
    std::strftime(iso, sizeof iso, "%Y-%m-%dT%H:%M:%SZ", &utc);
    s.info.id = id;
    s.info.start_utc = iso;
    s.info.open = true;
    {
      std::lock_guard<std::mutex> lock(sessions_mutex_);
      for (const auto& other : sessions_)
        if (other.id == s.info.id) s.info.id += "-" + std::to_string(sessions_.size());
    }
    std::error_code ec;
    std::filesystem::create_directories(config_.http.sessions_dir, ec);
    s.info.csv_path = config_.http.sessions_dir + "/" + s.info.id + ".csv";
    s.file = std::fopen(s.info.csv_path.c_str(), "w");
    if (s.file == nullptr) std::fprintf(stderr, "otolith: cannot write session file %s\n", s.info.csv_path.c_str());
    s.max_bytes = static_cast<std::size_t>(config_.http.max_session_mb * 1e6);
    if (s.file != nullptr)
      s.bytes += static_cast<std::size_t>(std::fprintf(
          s.file,
          "t,mode,algorithm,fv_x,fv_y,fv_z,wv_x,wv_y,wv_z,fp_x,fp_y,fp_z,wp_x,wp_y,wp_z,x,y,z,roll,pitch,yaw,"
          "vx,vy,vz,droll,dpitch,dyaw,ax,ay,az,ddroll,ddpitch,ddyaw,limiter_active\n"));
  }
  OpenSession& s = *open_session_;
  const std::string& name = sample.algorithm_index < names_.size() ? names_[sample.algorithm_index] : names_.front();
  if (std::find(s.info.algorithms.begin(), s.info.algorithms.end(), name) == s.info.algorithms.end())
    s.info.algorithms.push_back(name);
  ++s.info.samples;
  // The metrics cover the cueing itself (ENGAGING and ACTIVE), not the return to neutral.
  if (running && s.felt[0].size() < 720000)  // two hours at 100 Hz
    for (int c = 0; c < 12; ++c) s.felt[static_cast<std::size_t>(c)].push_back(sample.felt(c));
  if (s.file != nullptr && s.bytes < s.max_bytes) {
    int n = std::fprintf(s.file, "%.3f,%s,%s", sample.t_s, cueing::mode_name(sample.mode), name.c_str());
    for (int c = 0; c < 12; ++c) n += std::fprintf(s.file, ",%.6g", sample.felt(c));
    for (int i = 0; i < 6; ++i) n += std::fprintf(s.file, ",%.6g", sample.command.pose(i));
    for (int i = 0; i < 6; ++i) n += std::fprintf(s.file, ",%.6g", sample.command.velocity(i));
    for (int i = 0; i < 6; ++i) n += std::fprintf(s.file, ",%.6g", sample.command.acceleration(i));
    n += std::fprintf(s.file, ",%d\n", sample.limiter_active ? 1 : 0);
    s.bytes += static_cast<std::size_t>(std::max(n, 0));
  } else if (s.file != nullptr) {
    s.info.truncated = true;
  }
  if (s.info.samples == 1) s.felt_start_s = sample.t_s;
  s.info.duration_s = sample.t_s - s.felt_start_s;
  {
    std::lock_guard<std::mutex> lock(sessions_mutex_);
    bool listed = false;
    for (auto& other : sessions_)
      if (other.id == s.info.id) {
        other = s.info;
        listed = true;
      }
    if (!listed) sessions_.push_back(s.info);
  }
  if (sample.mode == cueing::CueingMode::kParked) close_session();
}

void CueingServer::close_session() {
  if (!open_session_) return;
  OpenSession& s = *open_session_;
  if (s.file != nullptr) std::fclose(s.file);
  s.info.open = false;
  for (std::size_t c = 0; c < 6; ++c)
    s.info.metrics[c] = evaluation::channel_metrics(s.felt[c], s.felt[c + 6], config_.context.sample_time_s);
  {
    std::lock_guard<std::mutex> lock(sessions_mutex_);
    for (auto& other : sessions_)
      if (other.id == s.info.id) other = s.info;
  }
  open_session_.reset();
}

}  // namespace otolith::server

#include "server/serve/cueing_server.hpp"

#include <pthread.h>
#include <sched.h>

#include <cmath>
#include <cstdarg>
#include <cstdlib>
#include <stdexcept>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <algorithm>

#include "controllers/registry/algorithm_registry.hpp"
#include "server/realtime/clock.hpp"

namespace otolith::server {
namespace {
// What OTOLITH_FAILPOINT=step: throws in the control step (cueing_server.hpp).
struct FailpointStep {};

InputGateSettings gate_settings(const ServerConfig& c) {
  InputGateSettings s;
  s.publisher_timeout_ns = static_cast<std::int64_t>(c.loop.input_timeout_s * 1e9);
  return s;
}

SessionRecorderSettings recorder_settings(const ServerConfig& c) {
  SessionRecorderSettings s;
  s.dir = c.http.sessions_dir;
  s.max_session_bytes = static_cast<std::uint64_t>(c.http.max_session_mb * 1e6);
  s.max_mcap_bytes = static_cast<std::uint64_t>(c.http.max_session_mcap_mb * 1e6);
  s.max_total_bytes = static_cast<std::uint64_t>(c.http.max_sessions_total_mb * 1e6);
  s.sample_time_s = c.context.sample_time_s;
  s.vestibular = c.context.vestibular;
  return s;
}

void print_log_line(const LogLine& line) { std::fprintf(stderr, "otolith: %s\n", line.text.data()); }

ros2::ImuConversionSettings imu_settings(const ServerConfig& c) {
  ros2::ImuConversionSettings s;
  s.angular_acceleration_filter_s = c.dds.ros2.angular_acceleration_filter_s;
  s.max_gap_s = c.loop.input_timeout_s;
  return s;
}

otolith_wire::RosOutputTopics ros2_output_topics(const ServerConfig& c) {
  otolith_wire::RosOutputTopics t;
  t.pose = ros2_dds_topic(c.dds.ros2.pose_topic);
  t.twist = ros2_dds_topic(c.dds.ros2.twist_topic);
  t.joint_state = ros2_dds_topic(c.dds.ros2.joint_state_topic);
  t.frame_id = c.dds.ros2.frame_id;
  for (std::size_t i = 0; i < t.joint_names.size(); ++i) t.joint_names[i] = "leg" + std::to_string(i + 1);
  return t;
}
}  // namespace

CueingServer::CueingServer(ServerConfig config)
    : config_(std::move(config)),
      gate_(gate_settings(config_)),
      imu_converter_(imu_settings(config_)),
      odometry_gate_(gate_settings(config_)) {
  try {
    recorder_ = std::make_unique<SessionRecorder>(recorder_settings(config_), cueing::algorithm_names());
  } catch (const SessionsDirError& e) {
    throw ConfigError(config_.source_file, 0, 0, "http.sessions_dir", e.what());
  }
  for (const auto& line : recorder_->take_log()) std::fprintf(stderr, "otolith: %s\n", line.c_str());
  if (const char* failpoint = std::getenv("OTOLITH_FAILPOINT"); failpoint != nullptr) {
    if (std::strncmp(failpoint, "io_thread:", 10) == 0)
      failpoint_io_ns_ = monotonic_ns() + static_cast<std::int64_t>(std::atof(failpoint + 10) * 1e9);
    else if (std::strncmp(failpoint, "step:", 5) == 0)
      failpoint_step_ns_ = monotonic_ns() + static_cast<std::int64_t>(std::atof(failpoint + 5) * 1e9);
  }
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

CueingServer::SwitchOutcome CueingServer::switch_algorithm(std::unique_ptr<cueing::MotionCueingAlgorithm> configured,
                                                           double timeout_s) {
  const auto now = std::chrono::steady_clock::now();
  const bool cooling = last_switch_.time_since_epoch().count() != 0 &&
                       now - last_switch_ < std::chrono::duration<double>(min_switch_interval_s());
  if (cooling || blending_.load() || pending_algorithm_.load() != nullptr) return SwitchOutcome::kBusy;
  const std::uint64_t answers = switches_done_.load() + switches_refused_.load();
  const std::uint64_t refused = switches_refused_.load();
  pending_algorithm_.store(configured.release());
  const auto deadline = now + std::chrono::duration<double>(timeout_s);
  while (switches_done_.load() + switches_refused_.load() == answers && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  if (switches_done_.load() + switches_refused_.load() == answers) {
    // No answer in time (the loop is stalled): take the request back if it is still waiting.
    delete pending_algorithm_.exchange(nullptr);
    return SwitchOutcome::kTimeout;
  }
  if (switches_refused_.load() != refused) return SwitchOutcome::kBusy;
  last_switch_ = std::chrono::steady_clock::now();
  return SwitchOutcome::kSwitched;
}

const Telemetry& CueingServer::telemetry() {
  telemetry_buffer_.read(telemetry_);
  return telemetry_;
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

void CueingServer::input_log(const char* format, ...) {
  LogLine line;
  va_list args;
  va_start(args, format);
  std::vsnprintf(line.text.data(), line.text.size(), format, args);  // no allocation
  va_end(args);
  input_log_lines_.push(line);  // printed by the I/O thread within 50 ms
}

void CueingServer::start() {
  participant_ = std::make_unique<DdsParticipant>(endpoint_settings(config_.dds, "otolith-server"));
  participant_->advertise_platform_command(config_.dds.platform_command_topic);
  participant_->advertise_cueing_status(config_.dds.cueing_status_topic);
  participant_->advertise_actuator_command(config_.dds.actuator_command_topic);
  if (config_.dds.ros2.publish) participant_->advertise_ros2_outputs(ros2_output_topics(config_));
  if (config_.dds.input == InputSource::kRos2Imu) {
    // Odometry first: its velocity is there before the first Imu sample is converted.
    if (!config_.dds.ros2.odometry_topic.empty())
      participant_->subscribe_ros2_odometry(
          ros2_dds_topic(config_.dds.ros2.odometry_topic),
          [this](const otolith_wire::RosOdometry& m, const otolith_wire::RosSampleOrigin& o) { on_ros2_odometry(m, o); });
    participant_->subscribe_ros2_imu(
        ros2_dds_topic(config_.dds.ros2.imu_topic),
        [this](const otolith_wire::RosImu& m, const otolith_wire::RosSampleOrigin& o) { on_ros2_imu(m, o); });
  } else {
    participant_->subscribe_vehicle_state(
        config_.dds.vehicle_state_topic,
        [this](const VehicleMessage& m, PublicationId p) { on_vehicle_sample(m, p); });
  }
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

// DDS listener thread: wait-free, no allocation (the gate is plain state; the log line is a
// fixed-size buffer in a queue of its own).
void CueingServer::on_vehicle_sample(const VehicleMessage& message, PublicationId publication) {
  gate_sample(message, publication);
}

// The Imu listener thread (dds.input: ros2_imu): convert (ros2_input.hpp), then the same gate as
// VehicleState; only an accepted sample becomes the base of the next derived ω̇.
void CueingServer::on_ros2_imu(const otolith_wire::RosImu& imu, const otolith_wire::RosSampleOrigin& origin) {
  OdometryVelocity odometry;
  if (odometry_.read(odometry)) imu_converter_.set_odometry(odometry.velocity, odometry.stamp_ns);
  const VehicleMessage message = imu_converter_.convert(imu, origin);
  if (gate_sample(message, origin.publication) != GateVerdict::kAccepted) return;
  imu_converter_.commit(message, origin.publication);
  if (!config_.dds.ros2.odometry_topic.empty() && imu_converter_.odometry_stale_for(message.stamp_ns))
    counters_.imu_without_odometry.fetch_add(1, std::memory_order_relaxed);
}

// The Odometry listener thread: a gate of its own (one writer followed, order by header.stamp and
// the writer's sequence number, plausibility), then the velocity to the Imu thread.
void CueingServer::on_ros2_odometry(const otolith_wire::RosOdometry& odometry,
                                    const otolith_wire::RosSampleOrigin& origin) {
  bool stamp_ok = false;
  const VehicleMessage message = ros2::odometry_message(odometry, origin, stamp_ok);
  if (odometry_gate_.check(message, origin.publication, monotonic_ns()) != GateVerdict::kAccepted) {
    counters_.odometry_refused.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  counters_.odometry_accepted.fetch_add(1, std::memory_order_relaxed);
  odometry_.write(OdometryVelocity{message.sample.velocity, message.stamp_ns});
}

GateVerdict CueingServer::gate_sample(const VehicleMessage& message, PublicationId publication) {
  // With a real-time loop, the middleware's thread that delivers the input runs just below the I/O
  // thread (Fast DDS 2.9 has no setting for it): a busy machine would otherwise age every sample.
  thread_local bool prioritised = false;
  if (!prioritised) {
    prioritised = true;
    if (config_.loop.realtime_priority > 2) {
      sched_param p{};
      p.sched_priority = config_.loop.realtime_priority - 2;
      if (pthread_setschedparam(pthread_self(), SCHED_FIFO, &p) != 0)
        input_log("warning: cannot set SCHED_FIFO priority %d for the DDS input thread", p.sched_priority);
    }
  }
  const std::int64_t now = monotonic_ns();
  const std::uint64_t takeovers = gate_.takeovers();
  const GateVerdict verdict = gate_.check(message, publication, now);
  if (gate_.takeovers() != takeovers) {
    const std::uint64_t previous = counters_.followed_publication.exchange(publication, std::memory_order_relaxed);
    counters_.publisher_takeovers.store(gate_.takeovers(), std::memory_order_relaxed);
    if (takeovers == 0)
      input_log("input: following publisher %016llx", static_cast<unsigned long long>(publication));
    else
      input_log("input: following publisher %016llx (%016llx was silent for the input timeout)",
                static_cast<unsigned long long>(publication), static_cast<unsigned long long>(previous));
  }
  switch (verdict) {
    case GateVerdict::kAccepted:
      counters_.accepted_samples.fetch_add(1, std::memory_order_relaxed);
      input_.write(ReceivedSample{message, now});
      return verdict;
    case GateVerdict::kImplausible: counters_.rejected_samples.fetch_add(1, std::memory_order_relaxed); return verdict;
    case GateVerdict::kStaleSequence: counters_.stale_sequence.fetch_add(1, std::memory_order_relaxed); return verdict;
    case GateVerdict::kStaleStamp: counters_.stale_stamp.fetch_add(1, std::memory_order_relaxed); return verdict;
    case GateVerdict::kSequenceJump: counters_.sequence_jumps.fetch_add(1, std::memory_order_relaxed); return verdict;
    case GateVerdict::kForeignPublisher: {
      const std::int64_t previous = counters_.foreign_heard_ns.load(std::memory_order_relaxed);
      counters_.foreign_samples.fetch_add(1, std::memory_order_relaxed);
      counters_.foreign_publication.store(publication, std::memory_order_relaxed);
      counters_.foreign_publishers.store(gate_.live_foreign_publishers(now), std::memory_order_relaxed);
      counters_.foreign_heard_ns.store(now, std::memory_order_relaxed);
      if (previous == 0 || now - previous > gate_.settings().publisher_timeout_ns)
        input_log("input: another publisher, %016llx, is live: ignored while %016llx is followed",
                  static_cast<unsigned long long>(publication), static_cast<unsigned long long>(gate_.followed()));
      return verdict;
    }
  }
  return verdict;
}

void CueingServer::control_loop() {
  if (config_.loop.realtime_priority > 0) {
    sched_param p{};
    p.sched_priority = config_.loop.realtime_priority;
    if (pthread_setschedparam(pthread_self(), SCHED_FIFO, &p) != 0)
      log("warning: cannot set SCHED_FIFO priority %d (needs CAP_SYS_NICE); running unprivileged",
          config_.loop.realtime_priority);
  }
  if (config_.loop.cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(static_cast<std::size_t>(config_.loop.cpu), &set);
    if (pthread_setaffinity_np(pthread_self(), sizeof set, &set) != 0)
      log("warning: cannot pin the control loop to CPU %d; running unpinned", config_.loop.cpu);
  }
  const double dt = config_.context.sample_time_s;
  const auto period_ns = static_cast<std::int64_t>(std::llround(dt * 1e9));
  const auto timeout_ns = static_cast<std::int64_t>(config_.loop.input_timeout_s * 1e9);
  const std::int64_t park_timeout_ns = static_cast<std::int64_t>(config_.loop.park_timeout_s * 1e9);
  const bool phase_lock = config_.loop.phase_lock_to_input;
  constexpr std::int64_t kPhaseTarget_ns = 100'000;  // wake 0.1 ms after the sample arrived

  ReceivedSample latest;
  bool have_input = false;
  std::uint64_t sequence = 0;
  cueing::CueingMode previous_mode = engine_->mode();
  std::int64_t shutdown_started = -1;
  std::int64_t next = monotonic_ns() + period_ns;
  std::int64_t previous_start = -1;
  const std::int64_t loop_start = monotonic_ns();
  cueing::MotionCueingAlgorithm* retired_waiting = nullptr;
  cueing::MotionCueingAlgorithm* refused_waiting = nullptr;
  platform::Usage peak;
  kinematics::LegUsage peak_legs;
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

    // A switch is confirmed to switch_algorithm() only after this tick's telemetry names the new
    // algorithm: an HTTP client told "switched" must not read the old one from /api/algorithms
    // (seen: Http.StateChangesNeedTheBearerTokenWhenOneIsConfigured, once in CI).
    bool switched = false;
    if (refused_waiting == nullptr) {
      if (cueing::MotionCueingAlgorithm* incoming = pending_algorithm_.exchange(nullptr)) {
        refused_waiting =
            engine_->switch_algorithm(std::unique_ptr<cueing::MotionCueingAlgorithm>(incoming), config_.switch_blend_s)
                .release();
        if (refused_waiting != nullptr) {
          switches_refused_.fetch_add(1);
        } else {
          switched = true;
          const auto n = engine_->algorithm().name();
          log("algorithm switched to %.*s (blend %.1f s)", static_cast<int>(n.size()), n.data(), config_.switch_blend_s);
        }
      }
    }
    // A refused instance is destroyed on the I/O thread, like a retired one.
    if (refused_waiting != nullptr && retired_.push(refused_waiting)) refused_waiting = nullptr;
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
    if (phase_lock && have_input && age_ns >= 0 && age_ns <= timeout_ns) {
      // Phase lock to the input: move the next deadline a little towards `kPhaseTarget` after the
      // newest sample's arrival, so the loop computes right after fresh input arrives instead of up
      // to one input period later. Bounded slew: the period changes by at most 2 % per tick.
      const std::int64_t error = age_ns - kPhaseTarget_ns;
      next -= std::clamp(error / 8, -period_ns / 50, period_ns / 50);
    }
    const bool fresh = have_input && age_ns <= timeout_ns && !shutting_down;

    const cueing::EngineOutput* stepped = nullptr;
    try {
      if (failpoint_step_ns_ > 0 && start >= failpoint_step_ns_ && engine_->mode() == cueing::CueingMode::kActive) {
        failpoint_step_ns_ = 0;
        throw FailpointStep{};
      }
      stepped = &engine_->step(have_input ? &latest.message.sample : nullptr, fresh);
    } catch (...) {  // nothing in the step throws; if it ever does, park instead of terminating
      stepped = &engine_->fail_safe("the control step threw an exception");
    }
    const cueing::EngineOutput& out = *stepped;
    blending_.store(engine_->blending(), std::memory_order_relaxed);
    const evaluation::Felt& felt = perception_->step(out.vehicle_at_head, out.command);

    CommandMessage command;
    command.sequence_number = ++sequence;
    command.stamp_ns = monotonic_ns();
    command.source_stamp_ns = have_input ? latest.message.stamp_ns : 0;
    command.mode = out.mode;
    command.state = out.command;
    command.legs = out.legs;
    if (!commands_.push(command)) counters_.commands_dropped.fetch_add(1, std::memory_order_relaxed);
    if (out.limiter_active) counters_.limiter_active_ticks.fetch_add(1, std::memory_order_relaxed);

    // Retired algorithms are destroyed on the I/O thread, never here.
    if (retired_waiting == nullptr) retired_waiting = engine_->take_retired().release();
    if (retired_waiting != nullptr && retired_.push(retired_waiting)) retired_waiting = nullptr;

    const platform::Usage usage = platform::usage(out.command, config_.context.limits);
    const bool running = out.mode == cueing::CueingMode::kEngaging || out.mode == cueing::CueingMode::kActive;
    const kinematics::LegUsage leg_usage = kinematics::leg_usage(out.legs, config_.context.hexapod.actuator);
    if (running && !was_running) peak = platform::Usage{}, peak_legs = kinematics::LegUsage{};
    for (std::size_t i = 0; i < kinematics::kLegCount; ++i) {
      peak_legs.length[i] = std::max(peak_legs.length[i], leg_usage.length[i]);
      peak_legs.velocity[i] = std::max(peak_legs.velocity[i], leg_usage.velocity[i]);
      peak_legs.acceleration[i] = std::max(peak_legs.acceleration[i], leg_usage.acceleration[i]);
    }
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
      t.legs = out.legs;
      t.leg_usage = leg_usage;
      t.peak_leg_usage = peak_legs;
      t.limiter_active = out.limiter_active;
      t.input_age_s = age_ns >= 0 ? static_cast<double>(age_ns) * 1e-9 : -1.0;
      if (have_input) t.input = latest.message.sample;
      t.step_us = step_us;
      t.blending = engine_->blending();
      telemetry_buffer_.write(t);
      if (switched) switches_done_.fetch_add(1);
      SessionSample r;
      r.t_s = t.t_s;
      r.mode = out.mode;
      r.algorithm_index = active_index;
      r.felt << felt.vehicle.specific_force, felt.vehicle.angular_velocity, felt.platform.specific_force,
          felt.platform.angular_velocity;
      r.command = out.command;
      r.limiter_active = out.limiter_active;
      r.legs = out.legs;
      if (have_input) r.input = latest.message.sample;
      r.input_fresh = fresh;
      r.stopping = shutting_down;
      r.input_age_s = t.input_age_s;
      r.fault = t.fault;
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
  // The loop has ended: nothing real-time is left to protect.
  delete retired_waiting;
  delete refused_waiting;
  loop_done_.store(true);
  commands_.wake();
}

void CueingServer::io_loop() {
  // Nothing in the I/O work should throw (DDS writes, prints, session files); if something does,
  // the commands must keep flowing while the platform parks: report it and carry on.
  for (int failures = 0;; ++failures) {
    try {
      io_loop_once();
      return;
    } catch (const std::exception& e) {
      if (failures < 10) std::fprintf(stderr, "otolith: I/O thread: %s; parking\n", e.what());
    } catch (...) {
      if (failures < 10) std::fprintf(stderr, "otolith: I/O thread: unknown exception; parking\n");
    }
    report_failure("the I/O thread");
  }
}

void CueingServer::io_loop_once() {
  // The I/O thread does the DDS writes of every command: with a real-time loop it runs just below
  // it, or a busy machine would delay the commands the loop computed on time.
  if (config_.loop.realtime_priority > 1) {
    sched_param p{};
    p.sched_priority = config_.loop.realtime_priority - 1;
    if (pthread_setschedparam(pthread_self(), SCHED_FIFO, &p) != 0)
      log("warning: cannot set SCHED_FIFO priority %d for the I/O thread", p.sched_priority);
  }
  CommandMessage command;
  StatusMessage status;
  LogLine line;
  while (true) {
    commands_.wait(std::chrono::milliseconds(50));
    if (failpoint_io_ns_ > 0 && monotonic_ns() >= failpoint_io_ns_) {
      failpoint_io_ns_ = 0;
      throw std::runtime_error("failpoint io_thread");
    }
    while (log_lines_.pop(line)) print_log_line(line);
    while (input_log_lines_.pop(line)) print_log_line(line);
    while (commands_.pop(command)) if (participant_) participant_->write(command);
    while (status_.pop(status)) if (participant_) participant_->write(status);
    cueing::MotionCueingAlgorithm* retired = nullptr;
    while (retired_.pop(retired)) delete retired;
    SessionSample sample;
    while (session_samples_.pop(sample)) recorder_->record(sample, monotonic_ns());
    recorder_->tick(monotonic_ns());
    for (const auto& text : recorder_->take_log()) std::fprintf(stderr, "otolith: %s\n", text.c_str());
    if (io_done_.load() && loop_done_.load()) {
      while (commands_.pop(command)) if (participant_) participant_->write(command);  // the final neutral one first
      while (session_samples_.pop(sample)) recorder_->record(sample, monotonic_ns());
      recorder_->close();
      recorder_->wait_idle();
      for (const auto& text : recorder_->take_log()) std::fprintf(stderr, "otolith: %s\n", text.c_str());
      while (log_lines_.pop(line)) print_log_line(line);
      while (input_log_lines_.pop(line)) print_log_line(line);
      break;
    }
  }
}

}  // namespace otolith::server

// The control loop of `otolith serve` (docs/design/server.md): one tick per loop period on its own
// thread, absolute deadlines. Each tick takes a pending algorithm switch and the operator's
// requests, reads the newest input, steps the cueing engine, and hands the command, the telemetry,
// the session row and (every status_divider ticks) the status to the I/O thread through lock-free
// queues. Nothing here allocates, locks, logs synchronously or calls DDS.
#include <pthread.h>
#include <sched.h>

#include <algorithm>
#include <cstring>

#include "server/realtime/clock.hpp"
#include "server/serve/cueing_server.hpp"

namespace otolith::server {
namespace {}  // namespace

void CueingServer::apply_loop_thread_policy() {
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
}

void CueingServer::control_loop() {
  apply_loop_thread_policy();
  LoopState s;
  s.period_ns = static_cast<std::int64_t>(std::llround(config_.context.sample_time_s * 1e9));
  s.timeout_ns = static_cast<std::int64_t>(config_.loop.input_timeout_s * 1e9);
  s.phase_offset_ns = static_cast<std::int64_t>(std::llround(config_.loop.phase_offset_s * 1e9));
  s.park_timeout_ns = static_cast<std::int64_t>(config_.loop.park_timeout_s * 1e9);
  s.previous_mode = engine_->mode();
  s.loop_start = monotonic_ns();
  s.next = s.loop_start + s.period_ns;
  const auto& algorithm_name = engine_->algorithm().name();
  log("control loop: %.0f Hz, algorithm %.*s, mode %s", 1.0 / config_.context.sample_time_s,
      static_cast<int>(algorithm_name.size()), algorithm_name.data(), cueing::mode_name(s.previous_mode));

  while (true) {
    const std::int64_t start = wait_for_tick(s);
    const bool switched = take_pending_switch(s);
    take_requests(s, start);
    read_input(s, start);
    const cueing::EngineOutput& out = step_engine(s, start);
    publish(s, out, start, switched);
    if (s.shutting_down && finished_parking(out, s, start)) break;
  }
  // The loop has ended: nothing real-time is left to protect.
  delete s.retired_waiting;
  delete s.refused_waiting;
  loop_done_.store(true);
  commands_.wake();
  session_samples_.wake();
}

// Sleeps until the tick's deadline; records the period; a whole period behind, it does not try to
// catch up.
std::int64_t CueingServer::wait_for_tick(LoopState& s) {
  sleep_until_ns(s.next);
  const std::int64_t start = monotonic_ns();
  if (s.previous_start >= 0) period_us_.record(static_cast<double>(start - s.previous_start) * 1e-3);
  s.previous_start = start;
  s.next += s.period_ns;
  if (start - s.next > s.period_ns) {
    counters_.overruns.fetch_add(1, std::memory_order_relaxed);
    s.next = start + s.period_ns;
  }
  return start;
}

// A switch is confirmed to switch_algorithm() only after this tick's telemetry names the new
// algorithm: an HTTP client told "switched" must not read the old one from /api/algorithms (seen:
// Http.StateChangesNeedTheBearerTokenWhenOneIsConfigured, once in CI). A refused instance is
// destroyed on the I/O thread, like a retired one.
bool CueingServer::take_pending_switch(LoopState& s) {
  bool switched = false;
  if (s.refused_waiting == nullptr) {
    if (cueing::MotionCueingAlgorithm* incoming = pending_algorithm_.exchange(nullptr)) {
      s.refused_waiting =
          engine_->switch_algorithm(std::unique_ptr<cueing::MotionCueingAlgorithm>(incoming), config_.switch_blend_s)
              .release();
      if (s.refused_waiting != nullptr) {
        switches_refused_.fetch_add(1);
      } else {
        switched = true;
        const auto n = engine_->algorithm().name();
        log("algorithm switched to %.*s (blend %.1f s)", static_cast<int>(n.size()), n.data(), config_.switch_blend_s);
      }
    }
  }
  if (s.refused_waiting != nullptr && retired_.push(s.refused_waiting)) s.refused_waiting = nullptr;
  return switched;
}

void CueingServer::take_requests(LoopState& s, std::int64_t start) {
  if (engage_requested_.exchange(false)) engine_->request_engage();
  if (park_requested_.exchange(false)) engine_->request_park();
  s.shutting_down = shutdown_requested_.load();
  if (s.shutting_down && s.shutdown_started < 0) {
    s.shutdown_started = start;
    engine_->request_park();
    log("shutdown requested: parking");
  }
}

// The newest sample, its age and freshness; with loop.phase_lock_to_input the next deadline moves a
// little towards loop.phase_offset_ms after the sample's arrival, so the loop computes right after
// fresh input arrives instead of up to one input period later (bounded slew: at most 2 % of the
// period per tick). A sample that arrives later than the offset waits one whole period: the offset
// is the margin for the input's delivery jitter (0.1 ms missed 1 % of the ticks at 1 kHz on the
// quiet test VM, 0.3 ms almost none: docs/results/benchmarks.md).
void CueingServer::read_input(LoopState& s, std::int64_t start) {
  if (input_.read(s.latest)) s.have_input = true;
  s.age_ns = s.have_input ? start - s.latest.receive_ns : -1;
  if (config_.loop.phase_lock_to_input && s.have_input && s.age_ns >= 0 && s.age_ns <= s.timeout_ns) {
    const std::int64_t error = s.age_ns - s.phase_offset_ns;
    s.next -= std::clamp(error / 8, -s.period_ns / 50, s.period_ns / 50);
  }
  s.fresh = s.have_input && s.age_ns <= s.timeout_ns && !s.shutting_down;
  // The prediction inputs: the driver's join the sample while they are fresh (loop.input_timeout_ms);
  // the preview is judged against the sample in use by the algorithm (controllers/prediction/car_future.hpp).
  if (preview_.read(s.preview_latest)) s.have_preview = true;
  if (driver_input_.read(s.driver_latest)) s.have_driver = true;
  if (s.have_input) {
    s.input_now = s.latest.message.sample;
    s.input_now.driver = s.have_driver && start - s.driver_latest.receive_ns <= s.timeout_ns
                             ? s.driver_latest.message.controls
                             : DriverControls{};
  }
  s.future.preview = s.have_preview ? &s.preview_latest.message : nullptr;
  s.future.state_sequence = s.have_input ? s.latest.message.sequence_number : 0;
  s.future.state_stamp_ns = s.have_input ? s.latest.message.stamp_ns : 0;
}

// Nothing in the step throws; if it ever does, the engine parks instead of the process terminating.
const cueing::EngineOutput& CueingServer::step_engine(LoopState& s, std::int64_t start) {
  const cueing::EngineOutput* stepped = nullptr;
  try {
    if (failpoint_step_ns_ > 0 && start >= failpoint_step_ns_ && engine_->mode() == cueing::CueingMode::kActive) {
      failpoint_step_ns_ = 0;
      throw FailpointStep{};
    }
    stepped = &engine_->step(s.have_input ? &s.input_now : nullptr, s.fresh, &s.future);
  } catch (...) {
    stepped = &engine_->fail_safe("the control step threw an exception");
  }
  blending_.store(engine_->blending(), std::memory_order_relaxed);
  mode_.store(static_cast<std::uint8_t>(stepped->mode), std::memory_order_relaxed);
  // Retired algorithms are destroyed on the I/O thread, never here.
  if (s.retired_waiting == nullptr) s.retired_waiting = engine_->take_retired().release();
  if (s.retired_waiting != nullptr && retired_.push(s.retired_waiting)) s.retired_waiting = nullptr;
  return *stepped;
}

// The tick's results to the I/O thread: the command first, then the telemetry and the session row,
// then (every status_divider ticks) the status.
void CueingServer::publish(LoopState& s, const cueing::EngineOutput& out, std::int64_t start, bool switched) {
  const evaluation::Felt& felt = perception_->step(out.vehicle_at_head, out.command);
  CommandMessage command;
  command.sequence_number = ++s.sequence;
  command.stamp_ns = monotonic_ns();
  command.source_stamp_ns = s.have_input ? s.latest.message.stamp_ns : 0;
  command.mode = out.mode;
  command.state = out.command;
  command.legs = out.legs;
  if (!commands_.push(command)) counters_.commands_dropped.fetch_add(1, std::memory_order_relaxed);
  if (out.limiter_active) counters_.limiter_active_ticks.fetch_add(1, std::memory_order_relaxed);

  // Usage now and its peak since ENGAGING began.
  const platform::Usage usage = platform::usage(out.command, config_.context.limits);
  const bool running = out.mode == cueing::CueingMode::kEngaging || out.mode == cueing::CueingMode::kActive;
  const kinematics::LegUsage leg_usage = kinematics::leg_usage(out.legs, config_.context.hexapod.actuator);
  if (running && !s.was_running) s.peak = platform::Usage{}, s.peak_legs = kinematics::LegUsage{};
  for (std::size_t i = 0; i < kinematics::kLegCount; ++i) {
    s.peak_legs.length[i] = std::max(s.peak_legs.length[i], leg_usage.length[i]);
    s.peak_legs.velocity[i] = std::max(s.peak_legs.velocity[i], leg_usage.velocity[i]);
    s.peak_legs.acceleration[i] = std::max(s.peak_legs.acceleration[i], leg_usage.acceleration[i]);
  }
  s.was_running = running;
  for (std::size_t i = 0; i < kDofCount; ++i) {
    s.peak.position[i] = std::max(s.peak.position[i], usage.position[i]);
    s.peak.velocity[i] = std::max(s.peak.velocity[i], usage.velocity[i]);
    s.peak.acceleration[i] = std::max(s.peak.acceleration[i], usage.acceleration[i]);
  }
  const auto active_name = engine_->algorithm().name();
  std::uint8_t active_index = 0;
  for (std::size_t i = 0; i < names_.size(); ++i)
    if (names_[i] == active_name) active_index = static_cast<std::uint8_t>(i);

  const double step_us = static_cast<double>(monotonic_ns() - start) * 1e-3;
  step_us_.record(step_us);
  const std::uint64_t tick = counters_.ticks.fetch_add(1, std::memory_order_relaxed) + 1;

  if (out.mode != s.previous_mode) {
    if (out.mode == cueing::CueingMode::kFault)
      log("mode %s -> %s: %s", cueing::mode_name(s.previous_mode), cueing::mode_name(out.mode),
          engine_->fault_reason());
    else
      log("mode %s -> %s", cueing::mode_name(s.previous_mode), cueing::mode_name(out.mode));
    s.previous_mode = out.mode;
  }

  const double input_age_s = s.age_ns >= 0 ? static_cast<double>(s.age_ns) * 1e-9 : -1.0;
  {
    Telemetry t;
    t.tick = tick;
    t.t_s = static_cast<double>(start - s.loop_start) * 1e-9;
    t.mode = out.mode;
    std::memcpy(t.algorithm.data(), active_name.data(), std::min(active_name.size(), t.algorithm.size() - 1));
    t.fault = engine_->fault_reason();
    t.felt_vehicle_f = felt.vehicle.specific_force;
    t.felt_vehicle_w = felt.vehicle.angular_velocity;
    t.felt_platform_f = felt.platform.specific_force;
    t.felt_platform_w = felt.platform.angular_velocity;
    t.command = out.command;
    t.usage = usage;
    t.peak_usage = s.peak;
    t.legs = out.legs;
    t.leg_usage = leg_usage;
    t.peak_leg_usage = s.peak_legs;
    t.limiter_active = out.limiter_active;
    t.input_age_s = input_age_s;
    if (s.have_input) t.input = s.latest.message.sample;
    t.step_us = step_us;
    t.blending = engine_->blending();
    if (const prediction::PredictionStatus* ps = engine_->algorithm().prediction_status(); ps != nullptr) {
      t.predicts = true;
      t.predictor = ps->predictor;
      t.preview_weight = ps->preview_weight;
      t.route_weight = ps->route_weight;
      t.pedal_weight = ps->pedal_weight;
      t.route_confidence = ps->route_confidence;
      t.preview = ps->preview;
    }
    t.driver_input_fresh = s.have_input && s.input_now.driver.valid;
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
    if (s.have_input) r.input = s.latest.message.sample;
    r.input_fresh = s.fresh;
    r.stopping = s.shutting_down;
    r.input_age_s = input_age_s;
    r.fault = t.fault;
    r.predictor = t.predictor;
    r.preview_weight = t.preview_weight;
    r.route_weight = t.route_weight;
    r.pedal_weight = t.pedal_weight;
    session_samples_.push(r);
  }

  if (tick % static_cast<std::uint64_t>(config_.loop.status_divider) == 0) {
    StatusMessage m;
    m.sequence_number = tick;
    m.stamp_ns = command.stamp_ns;
    m.mode = out.mode;
    std::memcpy(m.algorithm.data(), active_name.data(), std::min(active_name.size(), m.algorithm.size() - 1));
    m.felt_vehicle_specific_force = felt.vehicle.specific_force;
    m.felt_vehicle_angular_velocity = felt.vehicle.angular_velocity;
    m.felt_platform_specific_force = felt.platform.specific_force;
    m.felt_platform_angular_velocity = felt.platform.angular_velocity;
    m.position_usage = usage.position;
    m.input_age_s = input_age_s;
    m.rejected_samples = counters_.rejected_samples.load(std::memory_order_relaxed);
    m.step_time_us = step_us;
    m.period_jitter_us = std::abs(static_cast<double>(start - (s.next - s.period_ns)) * 1e-3);
    m.limiter_active = out.limiter_active;
    status_.push(m);
  }
}

// Shutting down: the loop ends once parked (or in FAULT at neutral), or after loop.park_timeout_s.
bool CueingServer::finished_parking(const cueing::EngineOutput& out, const LoopState& s, std::int64_t start) {
  const bool parked = out.mode == cueing::CueingMode::kParked ||
                      (out.mode == cueing::CueingMode::kFault && platform::is_neutral(out.command));
  if (parked || start - s.shutdown_started > s.park_timeout_ns) {
    if (!parked) log("park timeout: exiting before neutral was reached");
    return true;
  }
  return false;
}

}  // namespace otolith::server

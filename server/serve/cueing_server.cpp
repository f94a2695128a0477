#include "server/serve/cueing_server.hpp"

#include <pthread.h>
#include <sched.h>

#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <stdexcept>

#include "controllers/core/vehicle_sample_check.hpp"
#include "controllers/registry/algorithm_registry.hpp"
#include "server/realtime/clock.hpp"

namespace otolith::server {
namespace {

InputGateSettings gate_settings(const ServerConfig& c) {
  InputGateSettings s;
  s.publisher_timeout_ns = static_cast<std::int64_t>(c.loop.input_timeout_s * 1e9);
  switch (c.dds.publisher_takeover) {
    case PublisherTakeover::kWhenParked:
      s.takeover = TakeoverPolicy::kWhenParked;
      break;
    case PublisherTakeover::kOperator:
      s.takeover = TakeoverPolicy::kOperator;
      break;
    case PublisherTakeover::kAfterSilence:
      s.takeover = TakeoverPolicy::kAfterSilence;
      break;
  }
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

void print_log_line(const LogLine& line) {
  std::fprintf(stderr, "otolith: %s\n", line.text.data());
}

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
    else if (std::strncmp(failpoint, "io_stall:", 9) == 0)
      failpoint_io_stall_ns_ = monotonic_ns() + static_cast<std::int64_t>(std::atof(failpoint + 9) * 1e9);
    else if (std::strncmp(failpoint, "step:", 5) == 0)
      failpoint_step_ns_ = monotonic_ns() + static_cast<std::int64_t>(std::atof(failpoint + 5) * 1e9);
  }
  names_ = cueing::algorithm_names();
  const std::string& first = config_.active_algorithm;
  std::memcpy(telemetry_.algorithm.data(), first.data(), std::min(first.size(), telemetry_.algorithm.size() - 1));
  engine_ = std::make_unique<cueing::CueingEngine>(config_.context, config_.engine,
                                                   make_configured_algorithm(config_, config_.active_algorithm));
  perception_ = std::make_unique<evaluation::PerceptionMonitor>(
      config_.context.vestibular, config_.context.sample_time_s, config_.simulator_head_offset_m);
}

CueingServer::~CueingServer() {
  request_shutdown();
  if (loop_thread_.joinable()) loop_thread_.join();
  join_output_threads();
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

bool CueingServer::choose_publisher(std::uint64_t publication, std::string& why) {
  const std::int64_t now = monotonic_ns();
  const auto timeout_ns = static_cast<std::int64_t>(config_.loop.input_timeout_s * 1e9);
  const bool followed_live = now - counters_.followed_heard_ns.load() <= timeout_ns;
  const auto m = mode();
  const bool parked = m == cueing::CueingMode::kParked || m == cueing::CueingMode::kFault;
  if (counters_.publisher_takeovers.load() > 0 && publication == counters_.followed_publication.load()) {
    why = "that publisher is the one followed already";
    return false;
  }
  if (followed_live && !parked) {
    why = std::string("the followed publisher is live and the platform is ") + cueing::mode_name(m) +
          ": park first (POST /api/park), then choose";
    return false;
  }
  chosen_publication_.store(publication);
  chosen_until_ns_.store(now + 2'000'000'000);
  return true;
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
  session_samples_.wake();  // the I/O thread prints it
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
  // `otolith drive`'s state, for /api/status and the dashboard (docs/guide/drive.md).
  participant_->subscribe_drive_status(config_.dds.drive_status_topic, [this](const DriveStatusMessage& m) {
    const std::int64_t now = monotonic_ns();
    const std::string key = std::string(m.protocol.data(), strnlen(m.protocol.data(), m.protocol.size())) + " " +
                            std::string(m.port.data(), strnlen(m.port.data(), m.port.size()));
    std::lock_guard<std::mutex> lock(drive_mutex_);
    drives_[key] = {m, now};
  });
  if (config_.dds.input == InputSource::kRos2Imu) {
    // Odometry first: its velocity is there before the first Imu sample is converted.
    if (!config_.dds.ros2.odometry_topic.empty())
      participant_->subscribe_ros2_odometry(ros2_dds_topic(config_.dds.ros2.odometry_topic),
                                            [this](const otolith_wire::RosOdometry& m,
                                                   const otolith_wire::RosSampleOrigin& o) { on_ros2_odometry(m, o); });
    participant_->subscribe_ros2_imu(
        ros2_dds_topic(config_.dds.ros2.imu_topic),
        [this](const otolith_wire::RosImu& m, const otolith_wire::RosSampleOrigin& o) { on_ros2_imu(m, o); });
  } else {
    participant_->subscribe_vehicle_state(
        config_.dds.vehicle_state_topic, [this](const VehicleMessage& m, PublicationId p) { on_vehicle_sample(m, p); });
  }
  // Prediction inputs, whatever the vehicle input (a simulator may send them with either).
  participant_->subscribe_vehicle_preview(config_.dds.vehicle_preview_topic,
                                          [this](const PreviewMessage& m, PublicationId) { on_vehicle_preview(m); });
  participant_->subscribe_driver_input(config_.dds.driver_input_topic,
                                       [this](const DriverMessage& m, PublicationId) { on_driver_input(m); });
  start_without_dds();
}

void CueingServer::start_without_dds() {
  command_thread_ = std::thread([this] { command_loop(); });
  io_thread_ = std::thread([this] { io_loop(); });
  loop_thread_ = std::thread([this] { control_loop(); });
}

void CueingServer::wait() {
  if (loop_thread_.joinable()) loop_thread_.join();
  join_output_threads();
}

// DDS listener thread: wait-free, no allocation (the gate is plain state; the log line is a
// fixed-size buffer in a queue of its own).
void CueingServer::on_vehicle_sample(const VehicleMessage& message, PublicationId publication) {
  gate_sample(message, publication);
}

// The VehiclePreview listener thread: an implausible preview (count beyond 80, non-finite, times not
// increasing, beyond a VehicleState's bounds) or one not newer than the last never reaches the loop;
// the MPC judges the rest against the state in use (controllers/prediction/car_future.hpp).
void CueingServer::on_vehicle_preview(const PreviewMessage& message) {
  if (prediction::preview_implausibility(message) != nullptr || message.stamp_ns < last_preview_stamp_ns_) {
    counters_.previews_refused.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  last_preview_stamp_ns_ = message.stamp_ns;
  counters_.previews_accepted.fetch_add(1, std::memory_order_relaxed);
  preview_.write(ReceivedPreview{message, monotonic_ns()});
}

// The DriverInput listener thread: pedals within 0..1, finite, bounded (vehicle_sample_check.hpp),
// newer than the last.
void CueingServer::on_driver_input(const DriverMessage& message) {
  VehicleSample check;
  check.driver = message.controls;
  if (implausibility(check) != nullptr || message.stamp_ns <= last_driver_stamp_ns_) {
    counters_.driver_inputs_refused.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  last_driver_stamp_ns_ = message.stamp_ns;
  counters_.driver_inputs_accepted.fetch_add(1, std::memory_order_relaxed);
  driver_input_.write(ReceivedDriverInput{message, monotonic_ns()});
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
  GateContext context;
  const auto mode = this->mode();
  context.parked = mode == cueing::CueingMode::kParked || mode == cueing::CueingMode::kFault;
  if (odometry_gate_.check(message, origin.publication, monotonic_ns(), context) != GateVerdict::kAccepted) {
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
  GateContext context;
  const auto mode = this->mode();
  context.parked = mode == cueing::CueingMode::kParked || mode == cueing::CueingMode::kFault;
  if (now <= chosen_until_ns_.load(std::memory_order_relaxed))
    context.chosen = chosen_publication_.load(std::memory_order_relaxed);
  const bool was_live = gate_.followed_live(now);
  const GateVerdict verdict = gate_.check(message, publication, now, context);
  if (gate_.takeovers() != takeovers) {
    const std::uint64_t previous = counters_.followed_publication.exchange(publication, std::memory_order_relaxed);
    counters_.publisher_takeovers.store(gate_.takeovers(), std::memory_order_relaxed);
    if (takeovers == 0) {
      input_log("input: following publisher %016llx", static_cast<unsigned long long>(publication));
    } else {
      counters_.takeover_from.store(previous, std::memory_order_relaxed);
      counters_.takeover_by_operator.store(gate_.taken_by_operator(), std::memory_order_relaxed);
      counters_.takeover_ns.store(now, std::memory_order_relaxed);
      if (gate_.taken_by_operator()) {
        chosen_until_ns_.store(0, std::memory_order_relaxed);
        input_log("input: following publisher %016llx, chosen by the operator (%016llx was followed)",
                  static_cast<unsigned long long>(publication), static_cast<unsigned long long>(previous));
      } else {
        input_log(
            "input: following publisher %016llx by the takeover policy %s (%016llx was silent for the input timeout)",
            static_cast<unsigned long long>(publication), publisher_takeover_name(config_.dds.publisher_takeover),
            static_cast<unsigned long long>(previous));
      }
    }
    blocked_takeover_logged_ = false;
  }
  if (publication == gate_.followed()) {
    counters_.followed_heard_ns.store(now, std::memory_order_relaxed);
    blocked_takeover_logged_ = false;
  } else if (!was_live && !blocked_takeover_logged_) {
    blocked_takeover_logged_ = true;
    input_log(
        "input: %016llx is silent and %016llx is live: not followed by itself (dds.publisher_takeover: %s); "
        "the operator may choose it",
        static_cast<unsigned long long>(gate_.followed()), static_cast<unsigned long long>(publication),
        publisher_takeover_name(config_.dds.publisher_takeover));
  }
  switch (verdict) {
    case GateVerdict::kAccepted:
      counters_.accepted_samples.fetch_add(1, std::memory_order_relaxed);
      input_.write(ReceivedSample{message, now});
      return verdict;
    case GateVerdict::kImplausible:
      counters_.rejected_samples.fetch_add(1, std::memory_order_relaxed);
      return verdict;
    case GateVerdict::kStaleSequence:
      counters_.stale_sequence.fetch_add(1, std::memory_order_relaxed);
      return verdict;
    case GateVerdict::kStaleStamp:
      counters_.stale_stamp.fetch_add(1, std::memory_order_relaxed);
      return verdict;
    case GateVerdict::kSequenceJump:
      counters_.sequence_jumps.fetch_add(1, std::memory_order_relaxed);
      return verdict;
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

void CueingServer::join_output_threads() {
  io_done_.store(true);
  commands_.wake();
  session_samples_.wake();
  if (command_thread_.joinable()) command_thread_.join();
  if (io_thread_.joinable()) io_thread_.join();
}

// With a real-time loop, the output threads run below it: a busy machine would otherwise delay
// what the loop computed on time. The command thread at P - 1, the I/O thread at P - 3, below the
// DDS thread that delivers the input (P - 2).
void CueingServer::set_output_priority(int below_loop, const char* thread) {
  if (config_.loop.realtime_priority <= below_loop) return;
  sched_param p{};
  p.sched_priority = config_.loop.realtime_priority - below_loop;
  if (pthread_setschedparam(pthread_self(), SCHED_FIFO, &p) != 0)
    log("warning: cannot set SCHED_FIFO priority %d for the %s", p.sched_priority, thread);
}

// The command thread does nothing but the DDS writes of the loop's commands, so that a command
// never waits behind session recording, status or log lines (on the I/O thread): with the
// recorder on the same thread, input-to-command p99 at 1 kHz was 1.1-1.5 ms, without it 0.5 ms
// (docs/results/benchmarks.md). It ends once the loop has ended and its last (neutral) command is
// written.
void CueingServer::command_loop() {
  set_output_priority(1, "command thread");
  for (int failures = 0;; ++failures) {
    try {
      CommandMessage command;
      while (true) {
        commands_.wait(std::chrono::milliseconds(50));
        const bool last = loop_done_.load();
        while (commands_.pop(command))
          if (participant_) participant_->write(command);
        if (last) return;
      }
    } catch (const std::exception& e) {
      if (failures < 10) std::fprintf(stderr, "otolith: command thread: %s; parking\n", e.what());
    } catch (...) {
      if (failures < 10) std::fprintf(stderr, "otolith: command thread: unknown exception; parking\n");
    }
    report_failure("the command thread");
  }
}

void CueingServer::io_loop() {
  // Nothing in the I/O work should throw (DDS status writes, prints, session files); if something
  // does, the platform parks (the commands flow on their own thread): report it and carry on.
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

// Status, log lines, retired algorithms and session recording; woken by each session sample (one
// per tick) or a log line.
void CueingServer::io_loop_once() {
  set_output_priority(3, "I/O thread");  // below the DDS input thread (P - 2)
  StatusMessage status;
  LogLine line;
  while (true) {
    session_samples_.wait(std::chrono::milliseconds(50));
    if (failpoint_io_ns_ > 0 && monotonic_ns() >= failpoint_io_ns_) {
      failpoint_io_ns_ = 0;
      throw std::runtime_error("failpoint io_thread");
    }
    if (failpoint_io_stall_ns_ > 0 && monotonic_ns() >= failpoint_io_stall_ns_) {
      failpoint_io_stall_ns_ = 0;
      std::this_thread::sleep_for(std::chrono::seconds(2));
    }
    while (log_lines_.pop(line)) print_log_line(line);
    while (input_log_lines_.pop(line)) print_log_line(line);
    while (status_.pop(status))
      if (participant_) participant_->write(status);
    cueing::MotionCueingAlgorithm* retired = nullptr;
    while (retired_.pop(retired)) delete retired;
    SessionSample sample;
    while (session_samples_.pop(sample)) recorder_->record(sample, monotonic_ns());
    recorder_->tick(monotonic_ns());
    for (const auto& text : recorder_->take_log()) std::fprintf(stderr, "otolith: %s\n", text.c_str());
    if (io_done_.load() && loop_done_.load()) {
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

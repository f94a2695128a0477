#include "controllers/supervisor/cueing_engine.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "controllers/frames/frames.hpp"

namespace otolith::cueing {

const char* mode_name(CueingMode mode) {
  switch (mode) {
    case CueingMode::kParked:
      return "PARKED";
    case CueingMode::kEngaging:
      return "ENGAGING";
    case CueingMode::kActive:
      return "ACTIVE";
    case CueingMode::kParking:
      return "PARKING";
    case CueingMode::kFault:
      return "FAULT";
  }
  return "?";
}

CueingEngine::CueingEngine(const CueingContext& context, const EngineSettings& settings,
                           std::unique_ptr<MotionCueingAlgorithm> configured_algorithm)
    : context_(context),
      settings_(settings),
      algorithm_(std::move(configured_algorithm)),
      limiter_(context.limits, context.sample_time_s, context.limiter, context.workspace, context.hexapod) {
  if (!algorithm_) throw std::invalid_argument("cueing engine: no algorithm");
  if (!(settings_.engage_time_s >= 0.0)) throw std::invalid_argument("cueing engine: engage time must be >= 0");
  const OscillationWatchdogSettings& w = settings_.watchdog;
  if (!(w.reversals >= 2 && w.reversals <= OscillationWatchdogSettings::kMaxReversals) ||
      !(w.window_s > 0.0 && std::isfinite(w.window_s)) ||
      !(w.acceleration_fraction > 0.0 && w.acceleration_fraction <= 1.0) ||
      !(w.velocity_fraction > 0.0 && w.velocity_fraction <= 1.0) ||
      !(w.energy_fraction > 0.0 && w.energy_fraction <= 1.0) ||
      !(w.energy_window_s >= context_.sample_time_s && w.energy_window_s <= 60.0))
    throw std::invalid_argument("cueing engine: watchdog settings out of range");
  watchdog_window_ticks_ = static_cast<long>(std::lround(w.window_s / context_.sample_time_s));
  energy_ring_.assign(static_cast<std::size_t>(std::max(1L, std::lround(w.energy_window_s / context_.sample_time_s))),
                      std::array<float, kDofCount>{});
  output_.command = limiter_.state();
  output_.legs = kinematics::legs(context_.hexapod, output_.command);
}

namespace {
// Fault reasons are static strings (the loop thread must not format text).
constexpr std::array<const char*, kDofCount> kAccelerationOscillation = {
    "oscillation watchdog: full-authority acceleration reversals on x",
    "oscillation watchdog: full-authority acceleration reversals on y",
    "oscillation watchdog: full-authority acceleration reversals on z",
    "oscillation watchdog: full-authority acceleration reversals on roll",
    "oscillation watchdog: full-authority acceleration reversals on pitch",
    "oscillation watchdog: full-authority acceleration reversals on yaw"};
constexpr std::array<const char*, kDofCount> kVelocityOscillation = {
    "oscillation watchdog: full-speed velocity reversals on x",
    "oscillation watchdog: full-speed velocity reversals on y",
    "oscillation watchdog: full-speed velocity reversals on z",
    "oscillation watchdog: full-speed velocity reversals on roll",
    "oscillation watchdog: full-speed velocity reversals on pitch",
    "oscillation watchdog: full-speed velocity reversals on yaw"};
constexpr std::array<const char*, kDofCount> kEnergyOscillation = {
    "oscillation watchdog: sustained full-authority motion on x (its mean kinetic energy over the energy window)",
    "oscillation watchdog: sustained full-authority motion on y (its mean kinetic energy over the energy window)",
    "oscillation watchdog: sustained full-authority motion on z (its mean kinetic energy over the energy window)",
    "oscillation watchdog: sustained full-authority motion on roll (its mean kinetic energy over the energy window)",
    "oscillation watchdog: sustained full-authority motion on pitch (its mean kinetic energy over the energy window)",
    "oscillation watchdog: sustained full-authority motion on yaw (its mean kinetic energy over the energy window)"};
int sign_of(double x) {
  return x > 0.0 ? 1 : -1;
}
}  // namespace

bool CueingEngine::ReversalCounter::add(int sign, long tick, int needed, long window_ticks) {
  const bool reversal = last_sign != 0 && sign != last_sign;
  last_sign = sign;
  if (!reversal) return false;
  ticks[static_cast<std::size_t>(next)] = tick;
  next = (next + 1) % OscillationWatchdogSettings::kMaxReversals;
  count = std::min(count + 1, OscillationWatchdogSettings::kMaxReversals);
  if (count < needed) return false;
  // The reversal `needed − 1` before this one: all `needed` within the window?
  const int k = OscillationWatchdogSettings::kMaxReversals;
  const long first = ticks[static_cast<std::size_t>(((next - needed) % k + k) % k)];
  return tick - first <= window_ticks;
}

void CueingEngine::reset_watchdog() {
  for (auto& c : acceleration_reversals_) c = ReversalCounter{};
  for (auto& c : velocity_reversals_) c = ReversalCounter{};
  for (auto& slot : energy_ring_) slot.fill(0.0f);
  energy_sum_.fill(0.0);
  energy_next_ = 0;
}

std::array<double, kDofCount> CueingEngine::kinetic_energy() const {
  std::array<double, kDofCount> out{};
  const double n = static_cast<double>(energy_ring_.size());
  for (std::size_t i = 0; i < kDofCount; ++i) out[i] = std::max(0.0, energy_sum_[i]) / n;
  return out;
}

const char* CueingEngine::watch_oscillation(const PlatformState& command) {
  const OscillationWatchdogSettings& w = settings_.watchdog;
  const long tick = ++watchdog_tick_;
  const char* reason = nullptr;
  for (std::size_t i = 0; i < kDofCount; ++i) {
    const auto e = static_cast<Eigen::Index>(i);
    const platform::DofLimits& l = context_.limits.dof[i];
    const double a = command.acceleration(e), v = command.velocity(e);
    if (std::abs(a) >= w.acceleration_fraction * l.acceleration &&
        acceleration_reversals_[i].add(sign_of(a), tick, w.reversals, watchdog_window_ticks_) && !reason)
      reason = kAccelerationOscillation[i];
    if (std::abs(v) >= w.velocity_fraction * l.velocity &&
        velocity_reversals_[i].add(sign_of(v), tick, w.reversals, watchdog_window_ticks_) && !reason)
      reason = kVelocityOscillation[i];
  }
  // The energy: the window's mean of (v/v_max)², the slot leaving the window subtracted (a window
  // not yet full counts its empty slots as rest).
  auto& slot = energy_ring_[energy_next_];
  const double n = static_cast<double>(energy_ring_.size());
  for (std::size_t i = 0; i < kDofCount; ++i) {
    const double u = command.velocity(static_cast<Eigen::Index>(i)) / context_.limits.dof[i].velocity;
    const auto e = static_cast<float>(std::min(u * u, 1e6));
    energy_sum_[i] += static_cast<double>(e) - static_cast<double>(slot[i]);
    slot[i] = e;
    if (i >= OscillationWatchdogSettings::kFirstEnergyBoundedDof && energy_sum_[i] >= w.energy_fraction * n && !reason)
      reason = kEnergyOscillation[i];
  }
  // (Each value leaves the sum as the same double it entered with: the rounding left over is of
  // the order of 1e-16 of the sum per tick, nothing against a bound of a quarter of it.)
  energy_next_ = (energy_next_ + 1) % energy_ring_.size();
  return reason;
}

CueInput vehicle_at_head(const VehicleSample& sample, const Vec3& head_offset_m) {
  CueInput in = sample;
  in.specific_force = frames::transfer_specific_force(sample.specific_force, sample.angular_velocity,
                                                      sample.angular_acceleration, head_offset_m);
  return in;
}

CueInput CueingEngine::faded(const CueInput& at_head, double fade) {
  CueInput in = at_head;
  if (fade < 1.0) {
    // Fade the motion in from rest, (0, 0, −g) and no rotation, with a smoothstep weight so that
    // the input's rate of change is continuous too.
    const double w = prediction::fade_weight(fade);
    const Vec3 rest(0.0, 0.0, -kGravity);
    in.specific_force = rest + w * (in.specific_force - rest);
    in.angular_velocity *= w;
    in.angular_acceleration *= w;
    in.euler *= w;
  }
  return in;
}

const prediction::FutureView& CueingEngine::future_at_head(const prediction::FutureView* future, double fade) {
  future_view_ = future != nullptr ? *future : prediction::FutureView{};
  future_view_.input_fade = fade;
  future_view_.fade_rate_per_s = fade < 1.0 && settings_.engage_time_s > 0.0 ? 1.0 / settings_.engage_time_s : 0.0;
  if (future == nullptr || future->preview == nullptr) {
    future_view_.preview = nullptr;
    return future_view_;
  }
  const prediction::VehiclePreview& p = *future->preview;
  if (!converted_ || p.sequence_number != converted_sequence_ || p.stamp_ns != converted_stamp_ ||
      fade != converted_fade_) {
    // Each sample as the present one will be at its time: its specific force at the head (with its
    // own rates), faded with the fade it will have then (the fade runs on in real time: τ ahead,
    // τ / engage_time_s further in).
    preview_at_head_.sequence_number = p.sequence_number;
    preview_at_head_.stamp_ns = p.stamp_ns;
    preview_at_head_.state_sequence_number = p.state_sequence_number;
    preview_at_head_.count =
        std::min<std::uint16_t>(p.count, static_cast<std::uint16_t>(prediction::kMaxPreviewSamples));
    for (std::size_t i = 0; i < preview_at_head_.count; ++i) {
      const prediction::PreviewPoint& from = p.samples[i];
      VehicleSample s;
      s.specific_force = from.specific_force;
      s.angular_velocity = from.angular_velocity;
      s.angular_acceleration = from.angular_acceleration;
      s.euler = from.euler;
      s.velocity = from.velocity;
      const double fade_then =
          fade < 1.0 && settings_.engage_time_s > 0.0 ? std::min(1.0, fade + from.dt_s / settings_.engage_time_s) : 1.0;
      const CueInput in = faded(vehicle_at_head(s, settings_.vehicle_head_offset_m), fade_then);
      prediction::PreviewPoint& to = preview_at_head_.samples[i];
      to.dt_s = from.dt_s;
      to.specific_force = in.specific_force;
      to.angular_velocity = in.angular_velocity;
      to.angular_acceleration = in.angular_acceleration;
      to.euler = in.euler;
      to.velocity = in.velocity;
    }
    converted_ = true;
    converted_sequence_ = p.sequence_number;
    converted_stamp_ = p.stamp_ns;
    converted_fade_ = fade;
  }
  future_view_.preview = &preview_at_head_;
  return future_view_;
}

void CueingEngine::enter(CueingMode mode) {
  output_.mode = mode;
}

void CueingEngine::fault(const char* reason) {
  fault_reason_ = reason;
  enter(CueingMode::kFault);
}

void CueingEngine::retire(std::unique_ptr<MotionCueingAlgorithm> algorithm) {
  for (auto& r : retired_)
    if (!r) {
      r = std::move(algorithm);
      return;
    }
  // All slots full (nobody takes them): keep the newest, the oldest goes here.
  retired_[0] = std::move(algorithm);
}

std::unique_ptr<MotionCueingAlgorithm> CueingEngine::switch_algorithm(std::unique_ptr<MotionCueingAlgorithm> next,
                                                                      double blend_time_s) {
  if (!next || previous_) return next;  // one switch at a time (see the header)
  next->activate(limiter_.state(), output_.algorithm_input);
  const bool running = output_.mode == CueingMode::kEngaging || output_.mode == CueingMode::kActive;
  if (running && blend_time_s > 0.0) {
    previous_ = std::move(algorithm_);
    blend_time_s_ = blend_time_s;
    blend_elapsed_s_ = 0.0;
  } else {
    retire(std::move(algorithm_));
  }
  algorithm_ = std::move(next);
  return nullptr;
}

const EngineOutput& CueingEngine::step(const VehicleSample* input, bool input_fresh,
                                       const prediction::FutureView* future) {
  const double dt = context_.sample_time_s;
  const bool fresh = input != nullptr && input_fresh;
  const bool engage = engage_requested_;
  const bool park = park_requested_;
  engage_requested_ = park_requested_ = false;
  if (engage) hold_parked_ = false;
  if (park) hold_parked_ = true;

  // Transitions at the cycle boundary.
  if (input != nullptr) output_.vehicle_at_head = vehicle_at_head(*input, settings_.vehicle_head_offset_m);
  const bool may_engage = fresh && !hold_parked_ && (settings_.auto_engage || engage);
  switch (output_.mode) {
    case CueingMode::kParked:
    case CueingMode::kParking:
      if (may_engage) {
        fade_progress_s_ = 0.0;
        output_.algorithm_input = faded(output_.vehicle_at_head, 0.0);
        algorithm_->activate(limiter_.state(), output_.algorithm_input);
        reset_watchdog();
        enter(CueingMode::kEngaging);
      }
      break;
    case CueingMode::kEngaging:
    case CueingMode::kActive:
      if (park || !fresh) enter(CueingMode::kParking);
      break;
    case CueingMode::kFault:
      if (engage && fresh) {
        fade_progress_s_ = 0.0;
        output_.algorithm_input = faded(output_.vehicle_at_head, 0.0);
        algorithm_->activate(limiter_.state(), output_.algorithm_input);
        fault_reason_ = "";
        reset_watchdog();
        enter(CueingMode::kEngaging);
      }
      break;
  }

  PlatformState request;
  switch (output_.mode) {
    case CueingMode::kEngaging:
    case CueingMode::kActive: {
      fade_progress_s_ += dt;
      const double fade =
          settings_.engage_time_s > 0.0 ? std::min(1.0, fade_progress_s_ / settings_.engage_time_s) : 1.0;
      output_.input_fade = fade;
      output_.algorithm_input = faded(output_.vehicle_at_head, fade);
      const prediction::FutureView& view = future_at_head(future, fade);
      algorithm_->observe_future(view);
      bool ok = algorithm_->update(output_.algorithm_input, dt, request) == StepResult::kOk && request.all_finite();
      if (ok && previous_) {
        // Blend from the previous algorithm's request to the new one's.
        PlatformState old_request;
        blend_elapsed_s_ += dt;
        const double x = std::min(1.0, blend_elapsed_s_ / blend_time_s_);
        const double w = x * x * (3.0 - 2.0 * x);
        previous_->observe_future(view);
        if (previous_->update(output_.algorithm_input, dt, old_request) == StepResult::kOk &&
            old_request.all_finite()) {
          request.pose = (1.0 - w) * old_request.pose + w * request.pose;
          request.velocity = (1.0 - w) * old_request.velocity + w * request.velocity;
          request.acceleration = (1.0 - w) * old_request.acceleration + w * request.acceleration;
        }
        if (x >= 1.0) retire(std::move(previous_));
      }
      if (!ok) {
        fault("the algorithm gave no valid command");
        request = platform::neutral_return_step(limiter_.state(), dt, settings_.neutral_return);
      } else if (output_.mode == CueingMode::kEngaging && fade >= 1.0) {
        enter(CueingMode::kActive);
      }
      break;
    }
    case CueingMode::kParking:
    case CueingMode::kFault:
      if (previous_) retire(std::move(previous_));
      output_.input_fade = 0.0;
      request = platform::neutral_return_step(limiter_.state(), dt, settings_.neutral_return);
      break;
    case CueingMode::kParked:
      output_.input_fade = 0.0;
      request = PlatformState{};
      break;
  }

  // The limiter's output is checked, not trusted: finite, inside the limits, velocity-continuous.
  const PlatformState last_valid = limiter_.state();
  output_.command = limiter_.step(request);
  output_.limiter_active = limiter_.acting();
  if (command_invalid(output_.command, last_valid)) {
    fault("safety limiter output invalid");
    limiter_.reset(last_valid);
    output_.command = limiter_.step(platform::neutral_return_step(last_valid, dt, settings_.neutral_return));
    if (command_invalid(output_.command, last_valid)) {
      limiter_.reset(last_valid);  // hold the last valid command rather than publish a bad one
      output_.command = limiter_.state();
    }
    output_.limiter_active = true;
  } else if (settings_.watchdog.enabled &&
             (output_.mode == CueingMode::kEngaging || output_.mode == CueingMode::kActive)) {
    if (const char* reason = watch_oscillation(output_.command)) fault(reason);
  }
  if ((output_.mode == CueingMode::kParking || output_.mode == CueingMode::kFault) &&
      platform::is_neutral(output_.command)) {
    // Within 0.1 mm and 0.1 mm/s of neutral: settle exactly there.
    limiter_.reset(PlatformState{});
    output_.command = limiter_.state();
    if (output_.mode == CueingMode::kParking) enter(CueingMode::kParked);
  }
  output_.legs = kinematics::legs(context_.hexapod, output_.command);
  return output_;
}

bool CueingEngine::command_invalid(const PlatformState& command, const PlatformState& previous) const {
  const double dt = context_.sample_time_s;
  if (platform::enforces_box(context_.workspace) && platform::check_command(command, previous, context_.limits, dt))
    return true;
  return platform::enforces_legs(context_.workspace) &&
         platform::check_leg_command(command, previous, context_.hexapod, dt).has_value();
}

const EngineOutput& CueingEngine::fail_safe(const char* reason) noexcept {
  if (previous_) retire(std::move(previous_));
  fault(reason);
  output_.input_fade = 0.0;
  output_.command =
      limiter_.step(platform::neutral_return_step(limiter_.state(), context_.sample_time_s, settings_.neutral_return));
  output_.limiter_active = limiter_.acting();
  output_.legs = kinematics::legs(context_.hexapod, output_.command);
  return output_;
}

}  // namespace otolith::cueing

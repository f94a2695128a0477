#include "server/drive/safety.hpp"

#include <algorithm>
#include <cmath>

namespace otolith::server::drive {
namespace {

constexpr double kRangeTolerance = 1e-6;  // [m or rad]: rounding of a command that sits on a bound

double sign_of(double v) {
  return v > 0 ? 1.0 : (v < 0 ? -1.0 : 0.0);
}

}  // namespace

const char* drive_state_name(DriveState state) {
  switch (state) {
    case DriveState::kIdle:
      return "IDLE";
    case DriveState::kRampIn:
      return "RAMP_IN";
    case DriveState::kJoin:
      return "JOIN";
    case DriveState::kFollow:
      return "FOLLOW";
    case DriveState::kHold:
      return "HOLD";
    case DriveState::kPark:
      return "PARK";
    case DriveState::kParked:
      return "PARKED";
    case DriveState::kExit:
      return "EXIT";
    case DriveState::kDone:
      return "DONE";
  }
  return "?";
}

const char* hold_reason_name(HoldReason reason) {
  switch (reason) {
    case HoldReason::kNone:
      return "none";
    case HoldReason::kStale:
      return "stale command stream";
    case HoldReason::kNonFinite:
      return "non-finite command";
    case HoldReason::kOutOfRange:
      return "command out of range";
    case HoldReason::kLegs:
      return "pose outside the legs' stroke";
    case HoldReason::kJump:
      return "jump beyond the limits";
    case HoldReason::kSequence:
      return "sequence number went back";
    case HoldReason::kLink:
      return "output link lost";
    case HoldReason::kJoinTimeout:
      return "could not catch the command";
  }
  return "?";
}

double approach_speed(double d, double acceleration, double dt) {
  // Braking at a from v = k·a·dt, semi-implicit Euler, covers a·dt²·k(k+1)/2 for whole k and up to
  // a·dt²/8 more in between: the largest speed that still stops within d, taking that margin off.
  const double adt = acceleration * dt;
  const double margin = 0.125 * adt * dt;
  const double v_stop = adt * (std::sqrt(0.25 + 2.0 * std::max(d - margin, 0.0) / (adt * dt)) - 0.5);
  // Never more than lands on the target in this step; close to it, that one step.
  return std::min(std::max(v_stop, std::min(d / dt, adt)), d / dt);
}

void step_toward(double& x, double& v, double target, double velocity, double acceleration, double dt) {
  const double e = target - x;
  const double d = std::abs(e);
  if (d <= 1e-12 && std::abs(v) <= acceleration * dt) {  // arrived: at rest on the target
    x = target;
    v = 0.0;
    return;
  }
  const double adt = acceleration * dt;
  const double desired = sign_of(e) * std::min(velocity, approach_speed(d, acceleration, dt));
  const double next = std::clamp(desired, v - adt, v + adt);
  x += next * dt;
  v = next;
}

SafetyMachine::SafetyMachine(const SafetySettings& settings) : s_(settings), dt_(1.0 / settings.output_rate_hz) {
  x_ = home();
}

Values SafetyMachine::neutral() const {
  Values n{};
  for (std::size_t i = 0; i < kChannels; ++i) n[i] = s_.limits[i].neutral;
  return n;
}

Values SafetyMachine::home() const {
  Values h{};
  for (std::size_t i = 0; i < kChannels; ++i) h[i] = s_.limits[i].home;
  return h;
}

bool SafetyMachine::engaged() const {
  return have_command_ && (last_.mode == kModeEngaging || last_.mode == kModeActive);
}

bool SafetyMachine::fresh(std::int64_t now_ns) const {
  return have_command_ && static_cast<double>(now_ns - last_.receive_ns) * 1e-9 <= s_.stale_s;
}

bool SafetyMachine::held_for_fault_or_stale(std::int64_t now_ns) {
  if (fault_ != HoldReason::kNone) {
    hold(fault_, fault_channel_, fault_value_, fault_limit_);
  } else if (!fresh(now_ns)) {
    hold(HoldReason::kStale, -1, static_cast<double>(now_ns - last_.receive_ns) * 1e-9, s_.stale_s);
  } else {
    return false;
  }
  brake();
  return true;
}

bool SafetyMachine::clean_for(std::int64_t now_ns, double seconds) const {
  return clean_since_ns_ >= 0 && fresh(now_ns) && static_cast<double>(now_ns - clean_since_ns_) * 1e-9 >= seconds;
}

void SafetyMachine::check(const CommandSample& c) {
  auto fault = [&](HoldReason r, int channel, double value, double limit) {
    if (fault_ == HoldReason::kNone) {
      fault_ = r;
      fault_channel_ = channel;
      fault_value_ = value;
      fault_limit_ = limit;
    }
  };
  for (std::size_t i = 0; i < kChannels; ++i) {
    const double x = c.position[i];
    const ChannelLimits& l = s_.limits[i];
    if (!std::isfinite(x))
      fault(HoldReason::kNonFinite, static_cast<int>(i), x, 0.0);
    else if (x < l.min - kRangeTolerance)
      fault(HoldReason::kOutOfRange, static_cast<int>(i), x, l.min);
    else if (x > l.max + kRangeTolerance)
      fault(HoldReason::kOutOfRange, static_cast<int>(i), x, l.max);
  }
  if (!c.legs_inside) fault(HoldReason::kLegs, -1, 0.0, 0.0);
  if (fault_ != HoldReason::kNone) {
    // Not a reference for the next one (a NaN has no distance): the next command is compared with
    // the last good one, over the longer interval.
    clean_since_ns_ = -1;
    return;
  }
  const bool back = have_command_ && c.sequence < last_.sequence;
  if (back) fault(HoldReason::kSequence, -1, static_cast<double>(c.sequence), static_cast<double>(last_.sequence));
  // Consecutive: the same stream, its previous command recent (after a gap the stream starts anew,
  // and a gap in FOLLOW has already held as stale).
  const bool consecutive =
      have_command_ && !back && static_cast<double>(c.receive_ns - last_.receive_ns) * 1e-9 <= s_.stale_s;
  // A sequence number far ahead of the time that passed is not the same stream either (a corrupted
  // number, another server): over it, any distance would look slow.
  if (consecutive && static_cast<double>(c.sequence - last_.sequence - 1) * s_.command_period_s > s_.stale_s)
    fault(HoldReason::kSequence, -1, static_cast<double>(c.sequence), static_cast<double>(last_.sequence));
  Values velocity{};
  double interval = 0.0;
  if (consecutive && fault_ == HoldReason::kNone) {
    interval = static_cast<double>(c.sequence - last_.sequence) * s_.command_period_s;
    const double margin = 1.0 + s_.jump_margin;
    for (std::size_t i = 0; i < kChannels; ++i) {
      const ChannelLimits& l = s_.limits[i];
      const double dx = c.position[i] - last_.position[i];
      velocity[i] = dx / interval;
      if (std::abs(dx) > l.velocity * margin * interval + kRangeTolerance) {
        fault(HoldReason::kJump, static_cast<int>(i), std::abs(velocity[i]), l.velocity);
      } else if (have_velocity_) {
        // Mean velocities over adjacent intervals differ by at most a·(Δt₁ + Δt₂)/2.
        const double span = 0.5 * (interval + last_interval_s_);
        const double dv = velocity[i] - command_velocity_[i];
        if (std::abs(dv) > l.acceleration * margin * span + 2.0 * kRangeTolerance / interval)
          fault(HoldReason::kJump, static_cast<int>(i), std::abs(dv) / span, l.acceleration);
      }
    }
  }
  // The command is the new reference either way: after a jump or a restarted server the stream
  // that follows is compared with this one, and its clean run starts anew.
  last_ = c;
  have_command_ = true;
  if (fault_ != HoldReason::kNone) {
    have_velocity_ = false;
    clean_since_ns_ = -1;
    return;
  }
  accepted_this_tick_ = true;
  have_velocity_ = consecutive;
  if (consecutive) {
    command_velocity_ = velocity;
    last_interval_s_ = interval;
  } else {
    command_velocity_ = Values{};
  }
  if (clean_since_ns_ < 0) clean_since_ns_ = c.receive_ns;
}

void SafetyMachine::enter(DriveState state, HoldReason reason, int channel, double value, double limit) {
  state_ = state;
  state_since_ns_ = now_ns_;
  ++event_.serial;
  event_.state = state;
  event_.reason = reason;
  event_.channel = channel;
  event_.value = value;
  event_.limit = limit;
}

void SafetyMachine::hold(HoldReason reason, int channel, double value, double limit) {
  ++holds_;
  last_hold_ = reason;
  enter(DriveState::kHold, reason, channel, value, limit);
}

void SafetyMachine::link_lost() {
  if (state_ == DriveState::kRampIn || state_ == DriveState::kJoin || state_ == DriveState::kFollow)
    hold(HoldReason::kLink);
}

void SafetyMachine::resync(const std::array<bool, kChannels>& mask, const Values& positions) {
  for (std::size_t i = 0; i < kChannels; ++i)
    if (mask[i] && std::isfinite(positions[i])) {
      x_[i] = std::clamp(positions[i], s_.limits[i].min, s_.limits[i].max);
      v_[i] = 0.0;
    }
  switch (state_) {
    case DriveState::kIdle:
    case DriveState::kDone:
      break;
    case DriveState::kExit:
      exit_braking_ = true;
      break;  // brake, then go home from here
    default:
      hold(HoldReason::kLink);
      break;
  }
}

void SafetyMachine::start_move(const Values& target) {
  move_from_ = x_;
  path_ = 0.0;
  path_rate_ = 0.0;
  path_rate_max_ = path_acceleration_max_ = 1e300;
  bool any = false;
  for (std::size_t i = 0; i < kChannels; ++i) {
    move_delta_[i] = target[i] - x_[i];
    v_[i] = 0.0;
    const double d = std::abs(move_delta_[i]);
    if (d <= 1e-12) continue;
    any = true;
    path_rate_max_ = std::min(path_rate_max_, s_.ramp_fraction * s_.limits[i].velocity / d);
    path_acceleration_max_ = std::min(path_acceleration_max_, s_.ramp_fraction * s_.limits[i].acceleration / d);
  }
  if (!any) path_ = 1.0;
}

bool SafetyMachine::advance_move() {
  if (path_ < 1.0 || path_rate_ != 0.0)
    step_toward(path_, path_rate_, 1.0, path_rate_max_, path_acceleration_max_, dt_);
  for (std::size_t i = 0; i < kChannels; ++i) {
    x_[i] = path_ >= 1.0 ? move_from_[i] + move_delta_[i] : move_from_[i] + move_delta_[i] * path_;
    v_[i] = move_delta_[i] * path_rate_;
  }
  return path_ >= 1.0 && path_rate_ == 0.0;
}

bool SafetyMachine::brake() {
  bool rest = true;
  for (std::size_t i = 0; i < kChannels; ++i) {
    const double dv = s_.brake_fraction * s_.limits[i].acceleration * dt_;
    v_[i] = std::abs(v_[i]) <= dv ? 0.0 : v_[i] - sign_of(v_[i]) * dv;
    x_[i] += v_[i] * dt_;
    rest = rest && v_[i] == 0.0;
  }
  return rest;
}

Values SafetyMachine::follow_target() const {
  // The newest command, carried on at its own velocity for at most one command period (so a drive
  // faster than the server does not send a staircase, and one tick without a command is not a stop).
  Values target = last_.position;
  if (!have_velocity_) return target;
  const double ahead = std::min(static_cast<double>(ticks_since_command_) * dt_, s_.command_period_s);
  for (std::size_t i = 0; i < kChannels; ++i)
    target[i] = std::clamp(target[i] + command_velocity_[i] * ahead, s_.limits[i].min, s_.limits[i].max);
  return target;
}

bool SafetyMachine::step_within_limits(const Values& target) const {
  for (std::size_t i = 0; i < kChannels; ++i) {
    const ChannelLimits& l = s_.limits[i];
    const double v = (target[i] - x_[i]) / dt_;
    if (std::abs(v) > l.velocity + kRangeTolerance / dt_) return false;
    if (std::abs(v - v_[i]) > l.acceleration * dt_ + kRangeTolerance / dt_) return false;
  }
  return true;
}

void SafetyMachine::track_command() {
  // The target is what FOLLOW would send (follow_target); it moved by (c_k − c_k−1) this tick.
  // Moving with it plus a correction r of the previous error e = c_k−1 − x_k−1 leaves the error
  // e − r·dt: r brakes onto zero error at ramp_fraction of the acceleration, then the whole is
  // clipped to the channel's velocity and acceleration.
  const Values targets = follow_target();
  for (std::size_t i = 0; i < kChannels; ++i) {
    const ChannelLimits& l = s_.limits[i];
    const double target = targets[i];
    const double target_velocity = (target - join_target_[i]) / dt_;
    const double e = join_target_[i] - x_[i];
    const double relative = sign_of(e) * approach_speed(std::abs(e), s_.ramp_fraction * l.acceleration, dt_);
    const double desired = std::clamp(target_velocity + relative, -l.velocity, l.velocity);
    const double next = std::clamp(desired, v_[i] - l.acceleration * dt_, v_[i] + l.acceleration * dt_);
    x_[i] += next * dt_;
    v_[i] = next;
    join_velocity_[i] = target_velocity;
    join_target_[i] = target;
  }
}

bool SafetyMachine::caught_command() const {
  // Sending the command itself from now on is a step within the limits: within a millionth of the
  // range of it, and moving as it does to within one tick's acceleration.
  for (std::size_t i = 0; i < kChannels; ++i) {
    const ChannelLimits& l = s_.limits[i];
    const double tolerance = std::max(1e-6 * (l.max - l.min), 1e-9);
    if (std::abs(join_target_[i] - x_[i]) > tolerance) return false;
    if (std::abs(v_[i] - join_velocity_[i]) > l.acceleration * dt_) return false;
  }
  return true;
}

void SafetyMachine::clamp_to_range() {
  for (std::size_t i = 0; i < kChannels; ++i) {
    const ChannelLimits& l = s_.limits[i];
    if (!std::isfinite(x_[i])) x_[i] = l.neutral, v_[i] = 0.0;  // cannot happen; never send it
    if (x_[i] < l.min) x_[i] = l.min, v_[i] = std::max(v_[i], 0.0);
    if (x_[i] > l.max) x_[i] = l.max, v_[i] = std::min(v_[i], 0.0);
  }
}

void SafetyMachine::step(std::int64_t now_ns, const CommandSample* command) {
  now_ns_ = now_ns;
  fault_ = HoldReason::kNone;
  fault_channel_ = -1;
  accepted_this_tick_ = false;
  if (command != nullptr && !(have_command_ && command->sequence == last_.sequence)) check(*command);
  ticks_since_command_ = accepted_this_tick_ ? 0 : ticks_since_command_ + 1;

  if (state_ == DriveState::kIdle) {
    if (exit_requested_) {
      enter(DriveState::kDone);
    } else if (engaged() && clean_for(now_ns, s_.rearm_s)) {
      x_ = home();
      v_ = Values{};
      start_move(neutral());
      moved_ = true;
      enter(DriveState::kRampIn);
    }
    return;
  }
  if (exit_requested_ && state_ != DriveState::kExit && state_ != DriveState::kDone) {
    enter(DriveState::kExit);
    exit_braking_ = true;
  }
  switch (state_) {
    case DriveState::kRampIn:
    case DriveState::kPark:
      if (advance_move()) enter(DriveState::kParked);
      break;
    case DriveState::kParked:
      v_ = Values{};
      if (engaged() && clean_for(now_ns, s_.rearm_s)) {
        enter(DriveState::kJoin);
        join_target_ = follow_target();
        join_velocity_ = Values{};
      }
      break;
    case DriveState::kJoin:
      if (held_for_fault_or_stale(now_ns)) break;
      if (static_cast<double>(now_ns - state_since_ns_) * 1e-9 > s_.join_timeout_s) {
        hold(HoldReason::kJoinTimeout, -1, s_.join_timeout_s, s_.join_timeout_s);
        brake();
      } else {
        track_command();
        if (caught_command()) {
          x_ = join_target_;  // a correction of at most a millionth of the range
          enter(DriveState::kFollow);
        }
      }
      break;
    case DriveState::kFollow: {
      if (held_for_fault_or_stale(now_ns)) break;
      const Values target = follow_target();
      if (step_within_limits(target)) {
        for (std::size_t i = 0; i < kChannels; ++i) v_[i] = (target[i] - x_[i]) / dt_;
        x_ = target;
      } else {
        // The command ran ahead of what the legs may do in one tick (it came late, or stopped
        // dead): brake this tick, then catch it again within the limits.
        brake();
        join_target_ = target;
        join_velocity_ = v_;
        enter(DriveState::kJoin);
      }
      break;
    }
    case DriveState::kHold: {
      const bool rest = brake();
      if (rest && static_cast<double>(now_ns - state_since_ns_) * 1e-9 >= s_.hold_s) {
        ++parks_;
        start_move(neutral());
        enter(DriveState::kPark, last_hold_);
      }
      break;
    }
    case DriveState::kExit:
      if (exit_braking_) {
        if (brake()) {
          exit_braking_ = false;
          start_move(s_.exit_to_home ? home() : neutral());
        }
      } else if (advance_move()) {
        enter(DriveState::kDone);
      }
      break;
    case DriveState::kIdle:
    case DriveState::kDone:
      break;
  }
  clamp_to_range();
}

}  // namespace otolith::server::drive

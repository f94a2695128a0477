#include "server/drive/output_loop.hpp"

#include <pthread.h>
#include <sched.h>

#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstdio>

#include "server/realtime/clock.hpp"

namespace otolith::server::drive {
namespace {

const char* const kChannelNames[2][kChannels] = {{"leg 1", "leg 2", "leg 3", "leg 4", "leg 5", "leg 6"},
                                                 {"x", "y", "z", "roll", "pitch", "yaw"}};

bool integer_protocol(const DriveConfig& c) {
  return c.protocol == Protocol::kMotion4SimDirect || c.protocol == Protocol::kTemplate ||
         (c.protocol == Protocol::kOdrive && c.odrive_counts);
}

}  // namespace

void FrameEncoder::encode(std::size_t output, const Values& values, const Values& rates, Frame& out) const {
  switch (c_.protocol) {
    case Protocol::kMotion4SimPosition:
      // The page's order: sway (y), surge (x), heave (z), yaw, roll, pitch; ours: x y z roll pitch yaw.
      encode_motion4sim_position({values[1], values[0], values[2], values[5], values[3], values[4]}, out);
      return;
    case Protocol::kMotion4SimDirect: {
      std::array<std::uint32_t, 6> axes{};
      for (std::size_t i = 0; i < kChannels; ++i) axes[i] = static_cast<std::uint32_t>(values[i]);
      encode_motion4sim_direct(axes, out);
      return;
    }
    case Protocol::kTemplate: {
      std::array<std::uint32_t, 6> legs{};
      for (std::size_t i = 0; i < kChannels; ++i) legs[i] = static_cast<std::uint32_t>(values[i]);
      c_.frame->encode(legs, out);
      return;
    }
    case Protocol::kOdrive: {
      out.size = 0;
      const int decimals = c_.odrive_counts ? 0 : 6;
      for (std::size_t i = 0; i < kChannels; ++i) {
        if (static_cast<std::size_t>(c_.odrive_axes[i][0]) != output) continue;
        const ChannelScaling& s = c_.scaling[i];
        // p: the velocity feed-forward; q: the velocity limit, the leg's own in controller units.
        const double limit = s.scale * c_.safety.limits[i].velocity;
        const double second = c_.odrive_command == OdriveCommand::kP ? std::clamp(rates[i], -limit, limit) : limit;
        append_odrive_line(c_.odrive_command, c_.odrive_axes[i][1], values[i], second, decimals, c_.odrive_checksum,
                           out);
      }
      return;
    }
  }
}

OutputLoop::OutputLoop(const DriveConfig& config, std::vector<std::unique_ptr<OutputWriter>>& writers,
                       realtime::TripleBuffer<CommandSample>& input)
    : c_(config), writers_(writers), input_(input), safety_(config.safety), encoder_(config) {
  acked_epoch_.assign(writers.size(), 0);
  was_up_.assign(writers.size(), false);
  Values home{};
  for (std::size_t i = 0; i < kChannels; ++i) {
    home[i] = config.safety.limits[i].home;
    sent_[i] = config.scaling[i].clamped(home[i], config.scaling[i].range_min);
    if (integer_protocol(config)) sent_[i] = std::round(sent_[i]);
  }
  // Before anything was written the controller is where the drive assumes it starts: home.
  last_written_.assign(writers.size(), home);
  for (std::size_t i = 0; i < kChannels; ++i) counters_.values[i].store(sent_[i]);
}

void OutputLoop::log(const char* format, ...) {
  DriveLogLine line;
  va_list args;
  va_start(args, format);
  std::vsnprintf(line.text.data(), line.text.size(), format, args);  // no allocation
  va_end(args);
  log_.push(line);
}

void OutputLoop::log_event() {
  const SafetyEvent& e = safety_.last_event();
  // A late command re-caught (FOLLOW → JOIN → FOLLOW) is counted, not logged: on a loaded machine
  // it can happen every second.
  const DriveState before = logged_state_;
  logged_state_ = e.state;
  if (e.state == DriveState::kJoin && before == DriveState::kFollow) {
    counters_.rejoins.fetch_add(1, std::memory_order_relaxed);
    logged_state_ = DriveState::kFollow;  // so that the FOLLOW that ends it is not logged either
    return;
  }
  if (e.state == DriveState::kFollow && before == DriveState::kFollow) return;
  const char* const* names = kChannelNames[c_.space == ChannelSpace::kPose ? 1 : 0];
  switch (e.state) {
    case DriveState::kHold:
      if (e.channel >= 0)
        log("otolith drive: HOLD: %s on %s (%.6g, limit %.6g); parking after %.2f s", hold_reason_name(e.reason),
            names[e.channel], e.value, e.limit, c_.safety.hold_s);
      else
        log("otolith drive: HOLD: %s; parking after %.2f s", hold_reason_name(e.reason), c_.safety.hold_s);
      break;
    case DriveState::kRampIn:
      log("otolith drive: engage seen: ramping from home to neutral");
      break;
    case DriveState::kJoin:
      log("otolith drive: JOIN: catching the server's command");
      break;
    case DriveState::kFollow:
      log("otolith drive: FOLLOW: sending the server's command");
      break;
    case DriveState::kPark:
      log("otolith drive: PARK: to neutral");
      break;
    case DriveState::kParked:
      log("otolith drive: PARKED at neutral: moving again after an engage and %.1f s of clean commands",
          c_.safety.rearm_s);
      break;
    case DriveState::kExit:
      log("otolith drive: EXIT: stopping, then to %s", c_.safety.exit_to_home ? "home" : "neutral");
      break;
    case DriveState::kDone:
      log("otolith drive: DONE");
      break;
    case DriveState::kIdle:
      break;
  }
}

void OutputLoop::tick(std::int64_t now_ns) {
  CommandSample c;
  const bool new_command = input_.read(c);
  consumed_receive_ns_ = new_command ? c.receive_ns : 0;
  for (std::size_t k = 0; k < writers_.size(); ++k) {
    OutputWriter& w = *writers_[k];
    WrittenFrame written;
    if (w.read_written(written)) last_written_[k] = written.values;
    const bool up = w.up();
    if (was_up_[k] && !up) safety_.link_lost();
    was_up_[k] = up;
    const std::uint32_t epoch = w.epoch();
    if (epoch != acked_epoch_[k]) {
      // (Re)opened: the controller is at the last frame it was sent (home before the first); that
      // is the state now, and what follows is planned from there.
      safety_.resync(c_.output_channels[k], last_written_[k]);
      acked_epoch_[k] = epoch;
    }
  }
  if (exit_requested_.load(std::memory_order_acquire)) safety_.request_exit();
  safety_.step(now_ns, new_command ? &c : nullptr);
  if (safety_.last_event().serial != event_serial_) {
    event_serial_ = safety_.last_event().serial;
    log_event();
  }
  counters_.ticks.fetch_add(1, std::memory_order_relaxed);
  counters_.state.store(static_cast<std::uint8_t>(safety_.state()), std::memory_order_relaxed);
  counters_.holds.store(safety_.holds(), std::memory_order_relaxed);
  counters_.parks.store(safety_.parks(), std::memory_order_relaxed);
  counters_.last_hold.store(static_cast<std::uint8_t>(safety_.last_hold_reason()), std::memory_order_relaxed);

  if (safety_.sending()) {
    const Values& x = safety_.position();
    const Values& v = safety_.velocity();
    Values rates{};
    const bool integer = integer_protocol(c_);
    for (std::size_t i = 0; i < kChannels; ++i) {
      const ChannelScaling& s = c_.scaling[i];
      double value = s.clamped(x[i], sent_[i]);
      if (integer) value = std::clamp(std::round(value), std::ceil(s.range_min), std::floor(s.range_max));
      sent_[i] = value;
      rates[i] = std::isfinite(v[i]) ? s.sign * s.scale * v[i] : 0.0;
      counters_.values[i].store(value, std::memory_order_relaxed);
    }
    ++frame_id_;
    frame_.id = frame_id_;
    frame_.values = x;
    const bool following = safety_.state() == DriveState::kFollow;
    const CommandSample& last = safety_.last_command();
    frame_.command_sequence = following ? last.sequence : 0;
    frame_.command_stamp_ns = following ? last.stamp_ns : 0;
    frame_.command_receive_ns = following ? last.receive_ns : 0;
    for (std::size_t k = 0; k < writers_.size(); ++k) {
      encoder_.encode(k, sent_, rates, frame_.frame);
      frame_.epoch = acked_epoch_[k];
      writers_[k]->submit(frame_);
    }
    counters_.frames.fetch_add(1, std::memory_order_relaxed);
  }
  if (safety_.state() == DriveState::kDone) counters_.done.store(true, std::memory_order_release);
}

void OutputLoop::run() {
  if (c_.realtime_priority > 0) {
    sched_param p{};
    p.sched_priority = c_.realtime_priority;
    if (pthread_setschedparam(pthread_self(), SCHED_FIFO, &p) != 0)
      log("otolith drive: warning: cannot set SCHED_FIFO priority %d (needs CAP_SYS_NICE); running unprivileged",
          c_.realtime_priority);
  }
  const auto period_ns = static_cast<std::int64_t>(std::llround(1e9 / c_.rate_hz));
  const auto offset_ns = static_cast<std::int64_t>(std::llround(c_.phase_offset_s * 1e9));
  const std::int64_t max_slew_ns = period_ns / 50;
  std::int64_t next = monotonic_ns(), slew_ns = 0;
  while (!counters_.done.load(std::memory_order_acquire)) {
    next += period_ns + slew_ns;
    const std::int64_t now = monotonic_ns();
    if (now > next + period_ns) {  // a whole period late (the machine stalled): re-anchor, count
      counters_.overruns.fetch_add(1, std::memory_order_relaxed);
      next = now;
    } else {
      sleep_until_ns(next);
    }
    const std::int64_t at = monotonic_ns();
    tick(at);
    slew_ns = 0;
    if (c_.phase_lock && consumed_receive_ns_ > 0) {
      // How long after its command this tick came, against the offset wanted, wrapped into half a
      // period either way (a command that just missed the last tick means: come a little later).
      std::int64_t error = (at - consumed_receive_ns_) - offset_ns;
      error = ((error % period_ns) + period_ns + period_ns / 2) % period_ns - period_ns / 2;
      slew_ns = std::clamp<std::int64_t>(-error / 5, -max_slew_ns, max_slew_ns);
    }
  }
}

}  // namespace otolith::server::drive

// The drive's safety state machine: what the controller is sent, tick by tick, whatever arrives.
// Pure (no I/O, no clock of its own, no allocation): the output loop calls step() once per frame.
//
//   IDLE ──engage seen, stream clean──▶ RAMP_IN (home → neutral) ──▶ JOIN (catch the command) ──▶ FOLLOW
//   FOLLOW/JOIN ──stale, non-finite, out of range, jump, sequence back, link lost──▶ HOLD (brake)
//   HOLD ──hold_s, at rest──▶ PARK (→ neutral) ──▶ PARKED ──engage seen, stream clean for rearm_s──▶ JOIN
//   any ──exit requested──▶ EXIT (brake, then → home) ──▶ DONE
//
// Every move between rest positions (RAMP_IN, PARK, EXIT) starts at rest and follows a straight
// line in channel space, so the six channels arrive together, with the path's speed and
// acceleration bounded so that no channel exceeds ramp_fraction of its own limits; HOLD brakes each
// channel at brake_fraction of its acceleration limit; JOIN tracks the moving command with each
// channel's velocity and acceleration clipped to its limits. In FOLLOW the output is the command
// itself (sample and hold at the output rate), after each new command was checked against the
// channel's range and against the speed and acceleration that its change since the previous one
// implies. Every output is clamped into [min, max].
#pragma once

#include <cstdint>

#include "server/drive/channels.hpp"

namespace otolith::server::drive {

enum class DriveState : std::uint8_t { kIdle, kRampIn, kJoin, kFollow, kHold, kPark, kParked, kExit, kDone };
const char* drive_state_name(DriveState state);

enum class HoldReason : std::uint8_t {
  kNone,
  kStale,        ///< no new command for stale_s
  kNonFinite,    ///< a NaN or infinity in the command
  kOutOfRange,   ///< a channel outside [min, max]
  kLegs,         ///< pose protocols: a leg of the pose outside the stroke
  kJump,         ///< a change faster than the channel's speed or acceleration allows
  kSequence,     ///< the sequence number went back (a restarted or a second server)
  kLink,         ///< an output port failed
  kJoinTimeout,  ///< JOIN did not catch the command within join_timeout_s
};
const char* hold_reason_name(HoldReason reason);

/// CueingMode values of the IDL (PARKED, ENGAGING, ACTIVE, PARKING, FAULT).
inline constexpr std::uint32_t kModeEngaging = 1, kModeActive = 2;

/// One command as the DDS listener hands it over.
struct CommandSample {
  std::uint64_t sequence = 0;
  std::int64_t stamp_ns = 0;    ///< the server's clock when computed (CLOCK_MONOTONIC)
  std::int64_t receive_ns = 0;  ///< the drive's clock when received
  std::uint32_t mode = 0;
  Values position{};        ///< [m or rad]
  bool legs_inside = true;  ///< pose protocols: every leg of the pose inside the stroke
};

struct SafetySettings {
  Limits limits{};
  double output_rate_hz = 100.0;
  double command_period_s = 0.01;  ///< the server's loop period (loop.rate_hz)
  double stale_s = 0.1;
  double hold_s = 0.25;
  double rearm_s = 1.0;         ///< a clean stream for this long before any motion starts
  double ramp_fraction = 0.1;   ///< RAMP_IN, PARK, EXIT: of each channel's velocity and acceleration
  double brake_fraction = 0.5;  ///< HOLD: of each channel's acceleration
  double jump_margin = 0.1;     ///< a command may change 10 % faster than the limits (rounding, jitter)
  double join_timeout_s = 10.0;
  bool exit_to_home = true;  ///< EXIT ends at home (where start assumes the actuators are), else neutral
};

/// What happened at the last transition, for the log (read by the loop after step()).
struct SafetyEvent {
  std::uint64_t serial = 0;  ///< grows with every event
  DriveState state = DriveState::kIdle;
  HoldReason reason = HoldReason::kNone;
  int channel = -1;                 ///< the channel that tripped the check, −1 for none
  double value = 0.0, limit = 0.0;  ///< what it showed, and what was allowed
};

class SafetyMachine {
 public:
  explicit SafetyMachine(const SafetySettings& settings);

  /// One output tick. `command`: the newest command if one arrived since the last tick, else nullptr.
  void step(std::int64_t now_ns, const CommandSample* command);
  /// SIGTERM: brake, go home (or neutral), then DONE. Nothing was sent yet (IDLE): DONE at once.
  void request_exit() { exit_requested_ = true; }
  /// An output failed: whatever moves holds and parks (the frames still computed go nowhere).
  void link_lost();
  /// An output is back: the controller's channels in `mask` are at `positions` (the last frame it
  /// received), at rest. They become the state; everything brakes, then parks from there.
  void resync(const std::array<bool, kChannels>& mask, const Values& positions);

  const Values& position() const { return x_; }
  const Values& velocity() const { return v_; }
  DriveState state() const { return state_; }
  /// False until the first move (RAMP_IN) began: nothing is sent before an engage.
  bool sending() const { return moved_; }
  const SafetyEvent& last_event() const { return event_; }
  std::uint64_t holds() const { return holds_; }
  std::uint64_t parks() const { return parks_; }
  HoldReason last_hold_reason() const { return last_hold_; }
  const SafetySettings& settings() const { return s_; }
  /// The newest accepted command (FOLLOW sends exactly its position).
  const CommandSample& last_command() const { return last_; }

 private:
  /// Checks a new command against the previous one; records a fault or extends the clean run.
  void check(const CommandSample& c);
  void hold(HoldReason reason, int channel = -1, double value = 0.0, double limit = 0.0);
  void start_move(const Values& target);  ///< from rest, straight line
  bool advance_move();                    ///< true when arrived
  bool brake();                           ///< true when every channel is at rest
  Values follow_target() const;           ///< what FOLLOW sends: the newest command, carried on ≤ 1 period
  bool step_within_limits(const Values& target) const;  ///< from the output, at the limits' speed and acceleration
  void track_command();                                 ///< JOIN
  bool caught_command() const;
  void enter(DriveState state, HoldReason reason = HoldReason::kNone, int channel = -1, double value = 0.0,
             double limit = 0.0);
  void clamp_to_range();
  Values neutral() const;
  Values home() const;
  bool engaged() const;
  bool fresh(std::int64_t now_ns) const;
  /// JOIN and FOLLOW: holds, braking this tick, on this tick's fault or a stale command stream
  /// (fault first); true when it held.
  bool held_for_fault_or_stale(std::int64_t now_ns);
  bool clean_for(std::int64_t now_ns, double seconds) const;

  SafetySettings s_;
  double dt_;
  Values x_{}, v_{};
  DriveState state_ = DriveState::kIdle;
  std::int64_t state_since_ns_ = 0, now_ns_ = 0;
  bool exit_requested_ = false, exit_braking_ = false, moved_ = false;

  // The command stream.
  bool have_command_ = false;
  CommandSample last_{};          ///< the newest accepted (checked) command
  Values command_velocity_{};     ///< its finite-difference velocity
  double last_interval_s_ = 0.0;  ///< the interval that velocity covers
  bool have_velocity_ = false;
  bool accepted_this_tick_ = false;
  int ticks_since_command_ = 0;           ///< output ticks since the newest accepted command
  std::int64_t clean_since_ns_ = -1;      ///< start of the current run of clean commands; −1: none
  HoldReason fault_ = HoldReason::kNone;  ///< set by check() for this tick
  int fault_channel_ = -1;
  double fault_value_ = 0.0, fault_limit_ = 0.0;

  // JOIN: the command as it was at the previous tick, and how fast it moved since.
  Values join_target_{}, join_velocity_{};

  // The straight-line move (RAMP_IN, PARK, EXIT).
  Values move_from_{}, move_delta_{};
  double path_ = 0.0, path_rate_ = 0.0, path_rate_max_ = 0.0, path_acceleration_max_ = 0.0;

  std::uint64_t holds_ = 0, parks_ = 0;
  HoldReason last_hold_ = HoldReason::kNone;
  SafetyEvent event_{};
};

/// The 1-D step toward `target` at rest used by every move: the velocity that can still stop at the
/// target braking at `acceleration` (semi-implicit Euler, so it never overshoots from a state on its
/// braking curve), bounded by `velocity`, then by `acceleration` from the current velocity.
void step_toward(double& x, double& v, double target, double velocity, double acceleration, double dt);
/// The speed toward a target `d` away from which braking at `acceleration` still stops on it.
double approach_speed(double d, double acceleration, double dt);

}  // namespace otolith::server::drive

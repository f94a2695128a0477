// The cueing engine: what the control loop runs every tick, and what `otolith eval` runs offline
// (the same code path). It owns the active algorithm, the mode machine
// (PARKED → ENGAGING → ACTIVE → PARKING → PARKED, and FAULT), the input fade-in, the neutral return
// and the final safety limiter. Real-time safe after construction.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <vector>

#include "controllers/algorithm/motion_cueing_algorithm.hpp"
#include "controllers/platform/safety_limiter.hpp"

namespace otolith::cueing {

/// Same order and meaning as the IDL's CueingMode.
enum class CueingMode : std::uint8_t { kParked = 0, kEngaging, kActive, kParking, kFault };
const char* mode_name(CueingMode mode);

/// Faults and parks on a full-authority oscillation of the command (any algorithm), by its
/// frequency and by its energy. Per DOF:
///  - the sign reversals of the commanded acceleration while |a| ≥ acceleration_fraction·a_max, and
///    of the velocity while |v| ≥ velocity_fraction·v_max, are counted; `reversals` of either
///    within `window_s` is a fault naming the DOF (a fast oscillation: 1.5 Hz and up);
///  - the rotations' mean kinetic energy over the last `energy_window_s`, as a fraction of the DOF's
///    at full speed, (1/T)∫(v/v_max)² dt, must stay below `energy_fraction`: within its position limits a
///    DOF can keep that much of its full speed only by swinging to and fro at full authority (a
///    0.5 Hz square wave of the input: 0.38 in roll with the classical washout), however slowly it
///    reverses. Every built-in drive with every algorithm stays under half of it (0.107 at most:
///    the classical washout's sway in the slalom; tests/unit/controllers/supervisor/).
/// Only while an algorithm drives (ENGAGING, ACTIVE).
struct OscillationWatchdogSettings {
  bool enabled = true;
  double acceleration_fraction = 0.8;
  double velocity_fraction = 0.8;
  int reversals = 6;  ///< 1..kMaxReversals
  double window_s = 2.0;
  double energy_fraction = 0.25;  ///< (0, 1]: RMS speed of half the full speed for the window
  double energy_window_s = 10.0;
  static constexpr int kMaxReversals = 16;
  /// The energy bound applies to roll, pitch and yaw only (kinetic_energy() reports all six): a
  /// translation legitimately keeps more than the bound on a real drive (the shipped MPC's sway on
  /// the slalom holds 0.59–0.65 of its full-speed energy over 10 s; with the bound on every DOF it
  /// faulted there at 6.9 s), while sustained full-speed rotation is what a hostile input makes and
  /// no built-in drive does (the MPC's rotations stay under 0.05 on the slalom).
  static constexpr std::size_t kFirstEnergyBoundedDof = 3;
};

struct EngineSettings {
  Vec3 vehicle_head_offset_m = Vec3::Zero();  ///< vehicle driver head vs reference point, body axes
  bool auto_engage = true;                    ///< engage by itself when fresh input arrives
  double engage_time_s = 2.0;                 ///< input fade-in while ENGAGING
  platform::NeutralReturnSettings neutral_return;
  OscillationWatchdogSettings watchdog;
};

struct EngineOutput {
  CueingMode mode = CueingMode::kParked;
  PlatformState command;        ///< after the safety limiter: always inside the limits
  kinematics::LegState legs;    ///< the command's leg lengths, rates, accelerations (exact IK)
  bool limiter_active = false;  ///< the limiter changed the request this tick
  double input_fade = 0.0;      ///< 0..1, how much of the vehicle's motion is fed in
  CueInput vehicle_at_head;     ///< the newest vehicle sample moved to the driver's head
  CueInput algorithm_input;     ///< what the algorithm was given (vehicle_at_head, faded)
};

/// The vehicle sample moved to the vehicle driver's head (what the engine gives its algorithm).
CueInput vehicle_at_head(const VehicleSample& sample, const Vec3& head_offset_m);

class CueingEngine {
 public:
  CueingEngine(const CueingContext& context, const EngineSettings& settings,
               std::unique_ptr<MotionCueingAlgorithm> configured_algorithm);

  /// Operator requests; take effect at the next step().
  void request_engage() { engage_requested_ = true; }
  void request_park() { park_requested_ = true; }

  /// One tick. `input` is the newest valid vehicle sample (nullptr if there is none yet) and
  /// `input_fresh` whether it is recent enough to drive the platform. `future` (or null): the newest
  /// preview received, at the vehicle's reference point as published, and the VehicleState in use;
  /// the engine moves the preview to the driver's head (and fades it in while ENGAGING, as the
  /// input) and hands it to the algorithm (observe_future).
  const EngineOutput& step(const VehicleSample* input, bool input_fresh,
                           const prediction::FutureView* future = nullptr);

  /// The last line of defence when step() threw (nothing in it should): FAULT, and this tick's
  /// command is the first step of the neutral return from the last valid command, through the
  /// limiter. The following step()s continue the return without calling any algorithm.
  const EngineOutput& fail_safe(const char* reason) noexcept;

  /// Switches to `next` at this cycle boundary: it is activated from the current platform state and
  /// input, and for `blend_time_s` both run and their requests are blended (smoothstep), so the
  /// command continues without a jump even where `next` cannot start exactly from that state. The
  /// previous algorithm is handed back through take_retired() once the blend is over, so that its
  /// destruction happens off the real-time thread. Real-time safe.
  ///
  /// One switch at a time: while a blend is in progress the request is refused and `next` is
  /// returned to the caller (to be destroyed off the loop). Restarting a blend from a half-blended
  /// state again and again would hand the platform to freshly activated algorithms faster than they
  /// can settle (a storm of such switches drove sway to its limits), so any sequence of switches
  /// now costs at most one blend at a time. Returns nullptr when the switch was taken.
  [[nodiscard]] std::unique_ptr<MotionCueingAlgorithm> switch_algorithm(std::unique_ptr<MotionCueingAlgorithm> next,
                                                                        double blend_time_s);
  /// An algorithm a finished switch no longer needs (nullptr if none); call every tick.
  std::unique_ptr<MotionCueingAlgorithm> take_retired() {
    for (auto& r : retired_)
      if (r) return std::move(r);
    return nullptr;
  }
  bool blending() const { return previous_ != nullptr; }

  CueingMode mode() const { return output_.mode; }
  const char* fault_reason() const { return fault_reason_; }
  const MotionCueingAlgorithm& algorithm() const { return *algorithm_; }
  const CueingContext& context() const { return context_; }
  const EngineOutput& output() const { return output_; }
  /// Per DOF, the watchdog's mean kinetic energy over its energy window so far (a fraction of the
  /// energy at full speed; see OscillationWatchdogSettings).
  std::array<double, kDofCount> kinetic_energy() const;

 private:
  static CueInput faded(const CueInput& at_head, double fade);
  /// The algorithms' view of the future this tick: the preview at the head, faded by `fade`.
  const prediction::FutureView& future_at_head(const prediction::FutureView* future, double fade);
  void enter(CueingMode mode);
  void fault(const char* reason);
  /// Counts full-authority reversals of `command`; the fault reason when the watchdog trips.
  const char* watch_oscillation(const PlatformState& command);
  void reset_watchdog();
  /// The hard checks of the workspace in force (box: per DOF; legs: per leg).
  bool command_invalid(const PlatformState& command, const PlatformState& previous) const;

  // One signal (acceleration or velocity) of one DOF: the sign of its last high sample and the
  // ticks of its last reversals (a ring, fixed size: no allocation).
  struct ReversalCounter {
    int last_sign = 0;
    int next = 0, count = 0;
    std::array<long, OscillationWatchdogSettings::kMaxReversals> ticks{};
    bool add(int sign, long tick, int needed, long window_ticks);
  };

  CueingContext context_;
  EngineSettings settings_;
  std::unique_ptr<MotionCueingAlgorithm> algorithm_;
  std::unique_ptr<MotionCueingAlgorithm> previous_;  // still running during a switch's blend
  // Done, waiting to be taken (a few slots: switches in quick succession must not destroy an
  // algorithm on the real-time thread).
  std::array<std::unique_ptr<MotionCueingAlgorithm>, 4> retired_;
  void retire(std::unique_ptr<MotionCueingAlgorithm> algorithm);
  double blend_time_s_ = 0.0, blend_elapsed_s_ = 0.0;
  platform::SafetyLimiter limiter_;
  EngineOutput output_;
  double fade_progress_s_ = 0.0;
  bool engage_requested_ = false;
  bool park_requested_ = false;
  bool hold_parked_ = false;  // an operator parked: do not engage by itself
  const char* fault_reason_ = "";
  std::array<ReversalCounter, kDofCount> acceleration_reversals_{}, velocity_reversals_{};
  // The preview moved to the head (converted again when a new one arrives or the fade changes).
  prediction::VehiclePreview preview_at_head_;
  prediction::FutureView future_view_;
  bool converted_ = false;
  std::uint64_t converted_sequence_ = 0;
  std::int64_t converted_stamp_ = 0;
  double converted_fade_ = -1.0;
  long watchdog_tick_ = 0, watchdog_window_ticks_ = 0;
  // The energy bound: (v/v_max)² of each DOF over the last energy window (a ring allocated at
  // construction, one slot per tick) and its running sum.
  std::vector<std::array<float, kDofCount>> energy_ring_;
  std::array<double, kDofCount> energy_sum_{};
  std::size_t energy_next_ = 0;
};

}  // namespace otolith::cueing

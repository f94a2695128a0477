// The interface every motion-cueing algorithm implements (classical, adaptive, optimal,
// nonlinear washout and MPC). Shaped after ros2_control's controller_interface: everything that
// allocates happens in configure(); activate() starts from the platform's current state (a bumpless
// start); update() is real-time safe (no allocation, no locks, no I/O).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "controllers/core/parameters.hpp"
#include "controllers/core/types.hpp"
#include "controllers/kinematics/hexapod.hpp"
#include "controllers/platform/safety_limiter.hpp"
#include "controllers/platform/workspace.hpp"
#include "controllers/prediction/car_future.hpp"
#include "controllers/vestibular/vestibular_model.hpp"

namespace otolith::cueing {

enum class StepResult : std::uint8_t { kOk, kError };

/// What every algorithm is configured against: the loop's sample time, the rig, the human.
struct CueingContext {
  double sample_time_s = 0.01;  ///< the platform command period [s]
  platform::WorkspaceLimits limits = platform::chalmers_workspace();
  vestibular::VestibularParameters vestibular = vestibular::reid_nahon_parameters();
  kinematics::HexapodGeometry hexapod = kinematics::default_hexapod();  ///< docs/reference/kinematics.md
  platform::WorkspaceMode workspace = platform::WorkspaceMode::kBoth;   ///< what the limiter enforces
  /// The safety limiter's settings (platform.safety_limiter), the one path they take: the engine's
  /// limiter runs with them, and an algorithm that plans ahead (the MPC, the oracle) keeps its
  /// stopping distances within the limiter's braking curve (braking_fraction).
  platform::SafetyLimiterSettings limiter;
  /// Earlier laps of the route being driven, at the vehicle driver's head (route memory,
  /// docs/design/prediction.md), or null. Shared, read-only.
  std::shared_ptr<const prediction::RouteLaps> route;
};

/// The vehicle's motion at the vehicle driver's head (VehicleSample with the specific force already
/// transferred to the head), the input of every algorithm.
using CueInput = VehicleSample;

class MotionCueingAlgorithm {
 public:
  virtual ~MotionCueingAlgorithm() = default;
  MotionCueingAlgorithm() = default;
  MotionCueingAlgorithm(const MotionCueingAlgorithm&) = delete;
  MotionCueingAlgorithm& operator=(const MotionCueingAlgorithm&) = delete;

  virtual std::string_view name() const = 0;
  /// The parameters this algorithm accepts, with defaults, bounds, units and descriptions.
  virtual const std::vector<ParameterSpec>& parameter_specs() const = 0;

  /// Allocates and precomputes (discretization, factorizations). Throws ParameterError naming the
  /// offending parameter, or std::invalid_argument; a failed configure leaves the object unusable
  /// until the next successful configure, and the caller keeps its previous instance.
  virtual void configure(const CueingContext& context, const ParameterValues& parameters) = 0;

  /// Starts from the platform's current state (pose, velocity, acceleration) and the current input,
  /// so that the first command continues the current motion without a jump.
  virtual void activate(const PlatformState& current, const CueInput& input) = 0;

  /// One step of dt seconds (the configured sample time): the requested platform state at the end
  /// of the step. Real-time safe. kError when no valid command can be given.
  virtual StepResult update(const CueInput& input, double dt, PlatformState& command) = 0;

  /// Offline evaluation only (`otolith eval`; `serve` never calls it): the whole drive known in
  /// advance, as the un-faded inputs at the vehicle driver's head, one per loop tick from the
  /// first tick of the run (drive[k] is what tick k is given once ACTIVE). Algorithms that plan
  /// with the future (the oracle; the MPC's `preview` reference) use it, the rest ignore it.
  /// Called after configure() and before the first activate().
  virtual void set_known_drive(std::shared_ptr<const std::vector<CueInput>> drive) { (void)drive; }

  /// What is known of the car's future this tick (the simulator's preview at the driver's head, the
  /// VehicleState in use): called by the engine before every update(), the same in `serve` and
  /// `eval`. The preview it points to lives until that update() returns. Real-time safe.
  virtual void observe_future(const prediction::FutureView& future) { (void)future; }
  /// What an algorithm that predicts the car (the MPC) predicted at its last planning step and from
  /// which source; null for those that do not. Read after update(), on the same thread.
  virtual const prediction::PredictionStatus* prediction_status() const { return nullptr; }
};

}  // namespace otolith::cueing

#include "controllers/supervisor/cueing_engine.hpp"

#include <algorithm>
#include <stdexcept>

#include "controllers/frames/frames.hpp"

namespace otolith::cueing {

const char* mode_name(CueingMode mode) {
  switch (mode) {
    case CueingMode::kParked: return "PARKED";
    case CueingMode::kEngaging: return "ENGAGING";
    case CueingMode::kActive: return "ACTIVE";
    case CueingMode::kParking: return "PARKING";
    case CueingMode::kFault: return "FAULT";
  }
  return "?";
}

CueingEngine::CueingEngine(const CueingContext& context, const EngineSettings& settings,
                           std::unique_ptr<MotionCueingAlgorithm> configured_algorithm)
    : context_(context),
      settings_(settings),
      algorithm_(std::move(configured_algorithm)),
      limiter_(context.limits, context.sample_time_s, settings.limiter) {
  if (!algorithm_) throw std::invalid_argument("cueing engine: no algorithm");
  if (!(settings_.engage_time_s >= 0.0))
    throw std::invalid_argument("cueing engine: engage time must be >= 0");
  output_.command = limiter_.state();
}

CueInput CueingEngine::at_head(const VehicleSample& sample) const {
  CueInput in = sample;
  in.specific_force =
      frames::transfer_specific_force(sample.specific_force, sample.angular_velocity,
                                      sample.angular_acceleration, settings_.vehicle_head_offset_m);
  return in;
}

CueInput CueingEngine::faded(const CueInput& at_head, double fade) {
  CueInput in = at_head;
  if (fade < 1.0) {
    // Fade the motion in from rest, (0, 0, −g) and no rotation, with a smoothstep weight so that
    // the input's rate of change is continuous too.
    const double w = fade * fade * (3.0 - 2.0 * fade);
    const Vec3 rest(0.0, 0.0, -kGravity);
    in.specific_force = rest + w * (in.specific_force - rest);
    in.angular_velocity *= w;
    in.angular_acceleration *= w;
    in.euler *= w;
  }
  return in;
}

void CueingEngine::enter(CueingMode mode) { output_.mode = mode; }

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

const EngineOutput& CueingEngine::step(const VehicleSample* input, bool input_fresh) {
  const double dt = context_.sample_time_s;
  const bool fresh = input != nullptr && input_fresh;
  const bool engage = engage_requested_;
  const bool park = park_requested_;
  engage_requested_ = park_requested_ = false;
  if (engage) hold_parked_ = false;
  if (park) hold_parked_ = true;

  // Transitions at the cycle boundary.
  if (input != nullptr) output_.vehicle_at_head = at_head(*input);
  const bool may_engage = fresh && !hold_parked_ && (settings_.auto_engage || engage);
  switch (output_.mode) {
    case CueingMode::kParked:
    case CueingMode::kParking:
      if (may_engage) {
        fade_progress_s_ = 0.0;
        output_.algorithm_input = faded(output_.vehicle_at_head, 0.0);
        algorithm_->activate(limiter_.state(), output_.algorithm_input);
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
      bool ok = algorithm_->update(output_.algorithm_input, dt, request) == StepResult::kOk && request.all_finite();
      if (ok && previous_) {
        // Blend from the previous algorithm's request to the new one's.
        PlatformState old_request;
        blend_elapsed_s_ += dt;
        const double x = std::min(1.0, blend_elapsed_s_ / blend_time_s_);
        const double w = x * x * (3.0 - 2.0 * x);
        if (previous_->update(output_.algorithm_input, dt, old_request) == StepResult::kOk && old_request.all_finite()) {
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

  output_.command = limiter_.step(request);
  output_.limiter_active = limiter_.acting();
  if ((output_.mode == CueingMode::kParking || output_.mode == CueingMode::kFault) &&
      platform::is_neutral(output_.command)) {
    // Within 0.1 mm and 0.1 mm/s of neutral: settle exactly there.
    limiter_.reset(PlatformState{});
    output_.command = limiter_.state();
    if (output_.mode == CueingMode::kParking) enter(CueingMode::kParked);
  }
  return output_;
}

const EngineOutput& CueingEngine::fail_safe(const char* reason) noexcept {
  if (previous_) retire(std::move(previous_));
  fault(reason);
  output_.input_fade = 0.0;
  output_.command = limiter_.step(
      platform::neutral_return_step(limiter_.state(), context_.sample_time_s, settings_.neutral_return));
  output_.limiter_active = limiter_.acting();
  return output_;
}

}  // namespace otolith::cueing

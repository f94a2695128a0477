// What the driver feels, in the car and on the platform
// (docs/design/evaluation.md#what-the-driver-feels): the vehicle's motion at the vehicle driver's
// head and the platform's commanded motion at the simulator driver's head, each through the same
// vestibular model.
#pragma once

#include "controllers/core/types.hpp"
#include "controllers/vestibular/vestibular_model.hpp"

namespace otolith::evaluation {

/// Specific force and angular velocity at the simulator driver's head, in head (platform body)
/// axes, from the commanded platform trajectory with the exact formula (docs/design/frames.md):
/// f_S = L(β)(a − g), ω = R(β)β̇, ω̇ = d/dt(Rβ̇), f_D = f_S + ω̇×r + ω×(ω×r).
struct HeadMotion {
  Vec3 specific_force;
  Vec3 angular_velocity;
};
HeadMotion platform_head_motion(const PlatformState& command, const Vec3& head_offset);

struct Felt {
  vestibular::Sensation vehicle;
  vestibular::Sensation platform;
};

class PerceptionMonitor {
 public:
  PerceptionMonitor(const vestibular::VestibularParameters& parameters, double sample_time_s,
                    const Vec3& simulator_head_offset, bool with_threshold = false);
  /// vehicle_at_head: the vehicle's motion at the vehicle driver's head; command: the platform.
  const Felt& step(const VehicleSample& vehicle_at_head, const PlatformState& command);
  const Felt& felt() const { return felt_; }
  void reset();

 private:
  vestibular::VestibularSystem vehicle_, platform_;
  Vec3 head_offset_;
  Felt felt_;
};

}  // namespace otolith::evaluation

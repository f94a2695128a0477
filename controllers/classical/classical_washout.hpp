// Classical washout filter, Reid & Nahon structure [T §3.1.2.1, Fig. 3.3],
// docs/design/classical.md.
//
//  translation: a = HP3(k_t·f) with HP3 = s²/(s² + 2ζω_n s + ω_n²) · s/(s + ω_b), integrated twice;
//  tilt:        θ = asin(LP2(k_tilt·f_x)/g), φ = −asin(LP2(k_tilt·f_y)/g), rate-limited below the
//               canal thresholds so the tilt is not felt as rotation, and slowed further where
//               the canals would feel it on top of the rest of the motion, in body rates (the
//               rotation channel, and the yaw felt in roll and pitch when tilted:
//               vestibular/canal_guard);
//  rotation:    Euler rates k_r·β̇ through s²/(s² + 2ζω s + ω²) and integrated, each rate kept
//               within the canal guard's bands that follow the car's felt rates (no rotation felt
//               the wrong way or beyond the car's, in body rates), what they take off returning
//               as a correction angle; the tilt is added.
// The translational channels work in body axes (small-angle form [T eq. 3.14]).
#pragma once

#include <array>

#include "controllers/algorithm/motion_cueing_algorithm.hpp"
#include "controllers/lti/kinematic_filter.hpp"
#include "controllers/vestibular/canal_guard.hpp"

namespace otolith::cueing {

class ClassicalWashout final : public MotionCueingAlgorithm {
 public:
  ClassicalWashout();
  std::string_view name() const override { return "classical"; }
  const std::vector<ParameterSpec>& parameter_specs() const override;
  void configure(const CueingContext& context, const ParameterValues& parameters) override;
  void activate(const PlatformState& current, const CueInput& input) override;
  StepResult update(const CueInput& input, double dt, PlatformState& command) override;

  static const std::vector<ParameterSpec>& specs();

 private:
  struct TiltChannel {
    lti::KinematicFilter<2> low_pass;  // specific force → low-passed specific force
    double angle = 0.0, rate = 0.0;    // rate-limited tilt angle and its rate
    double rate_limit = 0.0, acceleration_limit = 0.0, angle_min = 0.0, angle_max = 0.0, sign = 1.0;
  };

  struct Correction {                // what the canal guard took off the rotation channel
    double angle = 0.0, rate = 0.0;  // [rad], [rad/s]
  };

  void scaled_inputs(const CueInput& input, Eigen::Vector3d& translation, Eigen::Vector3d& euler_rate,
                     Eigen::Vector3d& euler_acceleration, Eigen::Vector2d& tilt_force) const;
  double step_tilt(TiltChannel& c, double force, const vestibular::CanalTiltGuard::Interval& felt, double dt);

  bool configured_ = false;
  double dt_ = 0.01;
  std::array<lti::KinematicFilter<3>, 3> translation_;
  std::array<lti::KinematicFilter<2>, 3> rotation_;
  std::array<Correction, 3> correction_{};
  std::array<double, 3> correction_acceleration_limit_{};  // [rad/s²] roll, pitch, yaw
  std::array<TiltChannel, 2> tilt_;                        // 0: roll (from f_y), 1: pitch (from f_x)
  vestibular::BodyRateTiltGuard guard_;                    // the canals on the platform's body rates
  Eigen::Vector3d translation_scale_, translation_limit_;
  Eigen::Vector3d rotation_scale_, rotation_limit_;
  Eigen::Vector2d tilt_scale_;
  double tilt_tracking_gain_ = 5.0;
  Eigen::Vector3d previous_rotation_output_rate_ = Eigen::Vector3d::Zero();
  std::array<double, 2> previous_tilt_rate_{};
};

}  // namespace otolith::cueing

// Coordinated adaptive washout (Parrish, Dieudonne & Martin 1975; Reid & Nahon 1985)
// [T §3.1.2.2, Fig. 3.4], docs/design/adaptive.md (standard form). Per coupled channel
// (surge/pitch; sway/roll alike with s = −1):
//
//   ẍ_s = p_x f − d ẋ_s − e x_s
//   θ̇_s = p_θ ω + s·p_xθ f − e_θ θ_s          (then rate-limited below the canal threshold)
//   f_s = ẍ_s + s·g θ_s
//   J   = ½(f − f_s)² + ½W_θ(ω − θ̇_s)² + ½b ẋ_s² + ½c x_s² + ½W_p Σ(p − p₀)²
//   ṗ   = −G ∂J/∂p,  p clamped to [p_min, p_max]
//
// with the gradients from sensitivity states σ_p = ∂(x_s, ẋ_s, θ_s)/∂p taken through the tilt-rate
// limiter: θ̇_s in J is the rate-limited rate the platform gets, and its sensitivity is the
// unlimited rate's where the limiter passes it, the previous rate's where only the tilt
// acceleration limit binds, and 0 where the rate or angle bound holds it (before, the gradient
// assumed the unlimited tilt, so adaptation raised J on the built-in drives). While the limiter
// holds a channel's tilt its gains are frozen (a saturated channel's local gradient does not say
// what a gain change does once it leaves saturation). The tilt gain p_xθ adapts only when asked
// (tilt_adaptation_rate, default 0): its instantaneous gradient ignores that a tilt outlasts the
// force (1/e_θ = 2 s) and raised the run's J by 1.4–7.7 % on two drives. e_θ (a first-order tilt
// washout, not in the standard form; e_θ = 0 gives it back) lets the tilt return to neutral when
// the force ends. Heave: z̈ = p_z f_z − d ż − e z; yaw: ψ̇ = p_ψ ω_z − e_ψ ψ.
// Discretization at the loop rate: translations by the platform's own constant-acceleration step
// (p⁺ = p + v·dt + ½a·dt², v⁺ = v + a·dt, stable iff e·dt/2 < d < 2/dt; configure() also rejects a
// pole below −½), their sensitivities by the derivative of that same recursion, and the adaptation
// semi-implicitly in its W_p term (configure() bounds G·dt against the input saturation).
#pragma once

#include <array>

#include "controllers/algorithm/motion_cueing_algorithm.hpp"
#include "controllers/vestibular/canal_guard.hpp"
#include "controllers/washout/input_scaling.hpp"

namespace otolith::cueing {

class AdaptiveWashout final : public MotionCueingAlgorithm {
 public:
  /// The adapted gains of every channel.
  struct Gains {
    Eigen::Vector3d translation = Eigen::Vector3d::Zero();  ///< p_x, p_y, p_z [-]
    Eigen::Vector3d rotation = Eigen::Vector3d::Zero();     ///< p_φ, p_θ, p_ψ [-]
    Eigen::Vector2d tilt = Eigen::Vector2d::Zero();         ///< p_xθ, p_yφ [rad/s per m/s²]
  };

  AdaptiveWashout();
  std::string_view name() const override { return "adaptive"; }
  const std::vector<ParameterSpec>& parameter_specs() const override;
  void configure(const CueingContext& context, const ParameterValues& parameters) override;
  void activate(const PlatformState& current, const CueInput& input) override;
  StepResult update(const CueInput& input, double dt, PlatformState& command) override;

  static const std::vector<ParameterSpec>& specs();

  const Gains& gains() const { return gains_; }
  const Gains& nominal_gains() const { return nominal_; }
  const Gains& gain_min() const { return gain_min_; }
  const Gains& gain_max() const { return gain_max_; }
  /// J of the last step summed over the channels (without the W_p term).
  double cost() const { return cost_; }

 private:
  struct Translation {  // one translational DOF and its sensitivity to p
    double x = 0.0, v = 0.0, sx = 0.0, sv = 0.0;
    double damping = 0.0, stiffness = 0.0;  // d [1/s], e [1/s²]
  };
  struct Tilt {  // one tilt DOF and its sensitivities to p_θ (rate gain) and p_xθ (tilt gain)
    double angle = 0.0, rate = 0.0, s_rotation = 0.0, s_tilt = 0.0;
    // Sensitivities of the rate-limited tilt rate the platform actually gets (0 while a rate or
    // angle bound holds it): the angle's sensitivities integrate these, as the angle does the rate.
    double s_rate_rotation = 0.0, s_rate_tilt = 0.0;
    double washout = 0.0, sign = 1.0;
    double rate_limit = 0.0, acceleration_limit = 0.0, angle_min = 0.0, angle_max = 0.0;
  };
  struct Weights {
    double rate_error = 0.0, velocity = 0.0, displacement = 0.0;
  };

  double adapt(double p, double gradient_without_return, double p0, double rate, double lo, double hi) const;

  bool configured_ = false;
  double dt_ = 0.01;
  washout::InputScaling scaling_;  // the car's specific force and body rates, scaled and saturated
  std::array<Translation, 3> translation_;
  std::array<Tilt, 2> tilt_;             // 0 pitch (with surge), 1 roll (with sway)
  vestibular::BodyRateTiltGuard guard_;  // the canals on the platform's body rates
  std::array<Weights, 3> weights_;       // per translational axis; rate_error of x, y for the tilt
  double yaw_angle_ = 0.0, yaw_rate_ = 0.0, yaw_sensitivity_ = 0.0;
  double yaw_washout_ = 0.0, yaw_angle_weight_ = 0.0, yaw_acceleration_limit_ = 0.0;
  double gain_return_weight_ = 0.0;
  Eigen::Vector3d translation_rate_, rotation_rate_;  // adaptation rates G
  Eigen::Vector2d tilt_rate_;
  Gains gains_, nominal_, gain_min_, gain_max_;
  double cost_ = 0.0;
};

}  // namespace otolith::cueing

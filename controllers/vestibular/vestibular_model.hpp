// Human vestibular system: semicircular canals and otoliths [T §2.1.7, §3.2.4, Tables 3.1, 3.2],
// docs/design/vestibular.md. Linear models for the MPC plant and the signal metrics; nonlinear ones
// (a dead zone of the perception threshold between the mechanical and the neural stage) for false
// cues.
#pragma once

#include <array>

#include "controllers/core/types.hpp"
#include "controllers/lti/discrete_system.hpp"

namespace otolith::vestibular {

/// Semicircular canal of one axis: ω̂/ω = T_L·T_A·s² / ((T_A s + 1)(T_L s + 1)(T_S s + 1)).
struct CanalParameters {
  double t_long_s;         ///< T_L, cupula long time constant [s]
  double t_short_s;        ///< T_S, cupula short time constant [s]
  double t_adapt_s;        ///< T_A, neural adaptation time constant [s]
  double threshold_rad_s;  ///< perception threshold [rad/s]
};

/// Otolith of one axis: f̂/f = K (τ_A s + 1) / ((τ_L s + 1)(τ_S s + 1)).
struct OtolithParameters {
  double tau_long_s;      ///< τ_L [s]
  double tau_short_s;     ///< τ_S [s]
  double tau_adapt_s;     ///< τ_A, neural lead [s]
  double gain;            ///< K [-]
  double threshold_m_s2;  ///< perception threshold [m/s^2]
};

/// Parameters of the whole vestibular system, per axis x (roll), y (pitch), z (yaw).
struct VestibularParameters {
  std::array<CanalParameters, 3> canal;
  std::array<OtolithParameters, 3> otolith;
};

/// Reid & Nahon (1985) values of [T Tables 3.1, 3.2].
VestibularParameters reid_nahon_parameters();

/// Linear transfer functions as (numerator, denominator), highest power first.
std::pair<std::vector<double>, std::vector<double>> canal_transfer_function(const CanalParameters& p);
std::pair<std::vector<double>, std::vector<double>> otolith_transfer_function(const OtolithParameters& p);

/// Continuous state-space realizations used by the MPC plant (canal: 3 states, otolith: 2).
lti::StateSpaceMatrices canal_state_space(const CanalParameters& p);
lti::StateSpaceMatrices otolith_state_space(const OtolithParameters& p);

/// Dead zone of half-width `threshold`: 0 inside, shifted towards zero outside.
double dead_zone(double value, double threshold);

/// One canal, linear or with the perception dead zone, exact ZOH at any sample time.
class SemicircularCanal {
 public:
  SemicircularCanal() = default;
  SemicircularCanal(const CanalParameters& p, double sample_time_s, bool with_threshold);
  /// Felt angular velocity [rad/s] for the angular velocity ω [rad/s] held over the next step.
  double step(double angular_velocity);
  void reset();
  /// With the threshold: how far the cupula's (mechanical) response exceeds the perception
  /// threshold at the last step, signed; 0 when the rotation is not perceived.
  double excess() const { return excess_; }

 private:
  bool with_threshold_ = false;
  double threshold_ = 0.0;
  double excess_ = 0.0;
  lti::DiscreteSystem<3> linear_;
  lti::DiscreteSystem<2> mechanical_;  // T_L s / ((T_L s+1)(T_S s+1))
  lti::DiscreteSystem<1> adaptation_;  // T_A s / (T_A s + 1)
};

/// One otolith, linear or with the perception dead zone.
class Otolith {
 public:
  Otolith() = default;
  Otolith(const OtolithParameters& p, double sample_time_s, bool with_threshold);
  /// Felt specific force [m/s^2] for the specific force f (deviation from rest) held over the step.
  double step(double specific_force);
  void reset();
  /// With the threshold: how far the mechanical response exceeds the threshold, signed; 0 below.
  double excess() const { return excess_; }

 private:
  bool with_threshold_ = false;
  double threshold_ = 0.0;
  double excess_ = 0.0;
  double gain_ = 0.0, tau_adapt_ = 0.0;
  lti::DiscreteSystem<2> linear_;
  lti::DiscreteSystem<2> mechanical_;   // 1 / ((τ_L s+1)(τ_S s+1))
  Eigen::RowVector2d mechanical_rate_;  // d/dt of its output = C·A_c·x (relative degree 2)
};

/// What a person feels: canals and otoliths on all three axes.
struct Sensation {
  Vec3 specific_force = Vec3::Zero();    ///< felt specific force, deviation from rest [m/s^2]
  Vec3 angular_velocity = Vec3::Zero();  ///< felt angular velocity [rad/s]
  /// Thresholded models only: the signed excess of the mechanical response over the perception
  /// threshold (0: below it, not perceived). What decides whether a cue is perceived at all.
  Vec3 specific_force_excess = Vec3::Zero();
  Vec3 angular_velocity_excess = Vec3::Zero();
};

class VestibularSystem {
 public:
  VestibularSystem() = default;
  VestibularSystem(const VestibularParameters& p, double sample_time_s, bool with_threshold);

  /// specific_force is the absolute specific force in the head's axes (at rest (0,0,−g)); the z
  /// otolith models the deviation from the 1 g rest [T §3.2.4.2].
  Sensation step(const Vec3& specific_force, const Vec3& angular_velocity);
  void reset();
  const VestibularParameters& parameters() const { return parameters_; }

 private:
  VestibularParameters parameters_{};
  std::array<SemicircularCanal, 3> canals_;
  std::array<Otolith, 3> otoliths_;
};

}  // namespace otolith::vestibular

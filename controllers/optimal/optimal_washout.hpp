// Optimal washout filter (Sivan, Ish-Shalom & Huang 1982; Telban & Cardullo 2005) [T §3.1.2.3],
// docs/design/optimal.md (standard form).
//
// Per channel — surge/pitch and sway/roll (translation coupled with tilt), heave, yaw — an LQ
// problem on x = (x_e, x_d, x_n): the linear vestibular model driven by the platform-minus-vehicle
// motion (x_e), the platform states (x_d: ∫x, x, ẋ and the tilt θ; for yaw ∫ψ, ψ) and the vehicle
// input as first-order filtered white noise (x_n, ẋ_n = −γ x_n + γ w). The cost
//   J = ∫ eᵀQe + x_dᵀR_d x_d + u_sᵀR u_s dt,   u_s = (ẍ_s, θ̇_s) (heave: z̈_s; yaw: ψ̇_s)
// is sampled exactly at the loop rate (Van Loan), which gives the discrete Q̄, R̄ and cross term
// N; the gain comes from the discrete Riccati equation (SLICOT SB02OD), checked by its residual.
// The filter then runs u_s = −K₁ x₁ − K_n u_a with the real (scaled) vehicle signal u_a in place of
// the noise state. The tilt rate is limited below the canal thresholds, its angle to 13°; the
// model states follow what was actually commanded, so the loop stays consistent.
#pragma once

#include <array>

#include "controllers/algorithm/motion_cueing_algorithm.hpp"
#include "controllers/riccati/riccati.hpp"
#include "controllers/vestibular/canal_guard.hpp"
#include "controllers/washout/input_scaling.hpp"
#include "controllers/washout/tilt_block.hpp"

namespace otolith::cueing {

namespace lq {

enum class ChannelKind : std::uint8_t { kSurgePitch, kSwayRoll, kHeave, kYaw };

/// Continuous weights of one channel (diagonal Q, R_d, R), in SI.
struct ChannelWeights {
  std::vector<double> sensation;              ///< Q: felt specific force [1/(m/s²)²], felt rate [1/(rad/s)²]
  std::vector<double> platform;               ///< R_d, per platform state (∫q, q, q̇, θ …)
  std::vector<double> input;                  ///< R, per input (ẍ [1/(m/s²)²], θ̇ [1/(rad/s)²])
  std::vector<double> noise_bandwidth_rad_s;  ///< γ per vehicle input
};

/// One channel at the loop rate. Sizes: N states (x_e, x_d, x_n), M inputs, V vehicle inputs.
struct ChannelDesign {
  Eigen::MatrixXd a, b;                                   ///< augmented model for the Riccati equation
  Eigen::MatrixXd q_sensation, r_sensation, s_sensation;  ///< sampled cost without R_d
  Eigen::MatrixXd q_platform, r_platform, s_platform;     ///< the sampled R_d part alone
  Eigen::MatrixXd phi, gamma_input, gamma_vehicle;        ///< plant (x_e, x_d) with u_a exogenous
  int error_states = 0, platform_states = 0, vehicle_inputs = 0;
};

/// Builds the channel from the linear vestibular model of `p` (exact ZOH and exact sampled cost).
ChannelDesign design_channel(ChannelKind kind, const ChannelWeights& weights, const vestibular::VestibularParameters& p,
                             double sample_time_s);

/// The gain of a design with the platform weight scaled by (1 + alpha): SLICOT, residual checked;
/// throws riccati::RiccatiError.
riccati::RiccatiSolution solve_channel(const ChannelDesign& design, double alpha, double residual_tolerance);

/// Run-time state of one channel, fixed sizes: no allocation in step().
template <int N, int M, int V>
struct ChannelState {
  static constexpr int kPlant = N - V;
  Eigen::Matrix<double, kPlant, kPlant> phi;
  Eigen::Matrix<double, kPlant, M> gamma_input;
  Eigen::Matrix<double, kPlant, V> gamma_vehicle;
  Eigen::Matrix<double, M, N> k;
  Eigen::Matrix<double, kPlant, 1> z = Eigen::Matrix<double, kPlant, 1>::Zero();

  void assign(const ChannelDesign& d, const Eigen::MatrixXd& gain) {
    phi = d.phi;
    gamma_input = d.gamma_input;
    gamma_vehicle = d.gamma_vehicle;
    k = gain;
    z.setZero();
  }
  /// u = −K (z, u_a): the unconstrained optimal input.
  Eigen::Matrix<double, M, 1> control(const Eigen::Matrix<double, V, 1>& vehicle) const {
    return -(k.template leftCols<kPlant>() * z + k.template rightCols<V>() * vehicle);
  }
  /// Advances with the input actually applied and the vehicle signal held over the step.
  void advance(const Eigen::Matrix<double, M, 1>& u, const Eigen::Matrix<double, V, 1>& vehicle) {
    z = (phi * z + gamma_input * u + gamma_vehicle * vehicle).eval();
  }
};

}  // namespace lq

/// The per-channel filters shared by `optimal` and `nonlinear`: parameters, limits, stepping.
class OptimalWashout : public MotionCueingAlgorithm {
 public:
  OptimalWashout();
  std::string_view name() const override { return "optimal"; }
  const std::vector<ParameterSpec>& parameter_specs() const override;
  void configure(const CueingContext& context, const ParameterValues& parameters) override;
  void activate(const PlatformState& current, const CueInput& input) override;
  StepResult update(const CueInput& input, double dt, PlatformState& command) override;

  static const std::vector<ParameterSpec>& specs();

  /// Closed-loop eigenvalues of each channel's design (surge/pitch, sway/roll, heave, yaw) and the
  /// relative residuals of their Riccati solutions: for tests and `otolith eval` reports.
  const std::array<Eigen::VectorXcd, 4>& closed_loop_eigenvalues() const { return eigenvalues_; }
  const std::array<double, 4>& riccati_residuals() const { return residuals_; }

 protected:
  using Coupled = lq::ChannelState<11, 2, 2>;  // x_e 5 (otolith 2, canal 3), x_d 4, x_n 2
  using Single = lq::ChannelState<6, 1, 1>;    // heave: otolith 2, x_d 3, x_n 1; yaw: canal 3, 2, 1

  /// The part of configure() shared with the nonlinear filter; `alpha` scales R_d at design.
  void configure_channels(const CueingContext& context, const ParameterValues& p, double alpha);
  /// Called once per tick before the channels step (the nonlinear filter updates its gains).
  virtual void update_gains() {}

  bool configured_ = false;
  double dt_ = 0.01;
  CueingContext context_;
  std::array<lq::ChannelDesign, 4> designs_;
  std::array<Coupled, 2> coupled_;  // 0 surge/pitch, 1 sway/roll
  Single heave_, yaw_;
  std::array<Eigen::VectorXcd, 4> eigenvalues_;
  std::array<double, 4> residuals_{};

 private:
  double limit_tilt_rate(std::size_t c, double rate, double angle, double previous_rate,
                         const vestibular::CanalTiltGuard::Interval& felt) const;

  washout::InputScaling scaling_;                  // the car's specific force and body rates, scaled and saturated
  std::array<washout::TiltAxisLimits, 2> tilt_{};  // 0 pitch (surge channel), 1 roll (sway channel)
  vestibular::BodyRateTiltGuard guard_;            // the canals on the platform's body rates
  double yaw_acceleration_limit_ = 0.0;
  // What was commanded at the end of the previous step: tilt and yaw angles and rates (the rates
  // are the inputs θ̇, ψ̇; their angles are integrated by the trapezoid, as the limiter does).
  std::array<double, 2> tilt_angle_{}, tilt_rate_{};
  double yaw_angle_ = 0.0, yaw_rate_ = 0.0;
};

}  // namespace otolith::cueing

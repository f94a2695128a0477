// Nonlinear optimal washout (Telban & Cardullo 2005) [T §3.1.2.4, Fig. 3.6],
// docs/design/nonlinear.md (standard form): the optimal filter of docs/design/optimal.md with a
// time-varying platform weight
//   R_d(t) = R_d0 · (1 + α(t)),  α = α_max · tanh(k · Σ (q_i / q_i,max)² / α_max)
// per channel, q the channel's displacement (surge, sway, heave; yaw angle) normalized by its
// workspace limit: bounded by α_max, increasing, slope k at neutral. Small displacements keep the
// light weight R_d0 (cues sustained longer than with `optimal`); large ones wash out harder.
//
// On-line re-solution, real-time safe: when a channel's α has moved by more than
// `alpha_tolerance` since its gain was last solved, up to `newton_iterations_per_tick`
// Newton–Hewer steps (riccati::DiscreteRiccatiRefiner, fixed sizes, no allocation) refine the
// previous solution for the new weight. Bounded work per tick; the design at α = 0 and α = α_max is
// solved by SLICOT at configure, so both ends of the range are known to have a solution.
#pragma once

#include "controllers/optimal/optimal_washout.hpp"

namespace otolith::cueing {

class NonlinearWashout final : public OptimalWashout {
 public:
  NonlinearWashout();
  std::string_view name() const override { return "nonlinear"; }
  const std::vector<ParameterSpec>& parameter_specs() const override;
  void configure(const CueingContext& context, const ParameterValues& parameters) override;
  void activate(const PlatformState& current, const CueInput& input) override;

  static const std::vector<ParameterSpec>& specs();

  /// The present α of each channel (surge/pitch, sway/roll, heave, yaw) and the residual of the
  /// Riccati solution its gain came from.
  const std::array<double, 4>& alpha() const { return alpha_; }
  const std::array<double, 4>& online_residuals() const { return online_residual_; }
  /// Newton steps taken since configure (all channels): how much re-solving happened.
  long newton_steps() const { return newton_steps_; }

 protected:
  void update_gains() override;

 private:
  template <int N, int M>
  struct Scheduler {
    riccati::DiscreteRiccatiRefiner<N, M> refiner;
    Eigen::Matrix<double, N, N> q_sensation, q_platform;
    Eigen::Matrix<double, M, M> r_sensation, r_platform;
    Eigen::Matrix<double, N, M> s_sensation, s_platform;
    double alpha_solved = 0.0;

    void setup(const lq::ChannelDesign& d, const Eigen::MatrixXd& x);
    /// Refines the gain for `alpha`; returns the Newton steps taken.
    int retune(double alpha, int iterations, double& residual);
  };

  double alpha_of(double normalized_square_sum) const;
  double normalized(double q, Dof dof) const;

  Scheduler<11, 2> coupled_scheduler_[2];
  Scheduler<6, 1> heave_scheduler_, yaw_scheduler_;
  double alpha_gain_ = 0.0, alpha_max_ = 0.0, alpha_tolerance_ = 0.0;
  int newton_iterations_ = 1;
  std::array<double, 4> alpha_{}, online_residual_{};
  long newton_steps_ = 0;
};

}  // namespace otolith::cueing

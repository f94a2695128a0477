// Continuous LTI systems and their exact zero-order-hold discretization
// (docs/design/vestibular.md#discretization: the thesis' Appendix A shows forward Euler is only
// conditionally stable).
#pragma once

#include <Eigen/Core>
#include <vector>

namespace otolith::lti {

/// ẋ = A x + B u, y = C x + D u (continuous) or x⁺ = A x + B u (discrete).
struct StateSpaceMatrices {
  Eigen::MatrixXd a, b, c, d;
};

/// Exact ZOH: A_d = e^{A·Ts}, B_d = ∫₀^Ts e^{Aτ}dτ·B, from one exponential of the block matrix
/// [[A, B], [0, 0]]·Ts (Van Loan). C and D are unchanged.
StateSpaceMatrices discretize_zoh(const StateSpaceMatrices& continuous, double sample_time_s);

/// Matrix exponential (Padé with scaling and squaring).
Eigen::MatrixXd matrix_exponential(const Eigen::MatrixXd& m);

/// A SISO transfer function num(s)/den(s), coefficients highest power first, as a state space
/// in controllable canonical form. Requires deg num ≤ deg den and den[0] ≠ 0.
StateSpaceMatrices transfer_function(const std::vector<double>& numerator, const std::vector<double>& denominator);

/// Stability of a discrete recursion x⁺ = A x at the loop rate, for configure() checks.
struct DiscreteStability {
  double spectral_radius = 0.0;  ///< max |z|: ≥ 1 is unstable
  double nyquist_ringing = 0.0;  ///< max |z| over eigenvalues with Re z < 0 (0 if none)
  /// ρ < 1 and no eigenvalue left of the imaginary axis with |z| > ½: a mode that alternates
  /// sign every tick (5 Hz at a 10 Hz loop) must at least halve per tick. Continuous filters
  /// discretized exactly never fail this below their own Nyquist frequency; explicit steps do
  /// when the rate is too slow for their gains.
  bool acceptable() const { return spectral_radius < 1.0 && nyquist_ringing <= 0.5; }
};
DiscreteStability discrete_stability(const Eigen::MatrixXd& a);

/// Multiplies polynomials (highest power first).
std::vector<double> poly_multiply(const std::vector<double>& a, const std::vector<double>& b);

}  // namespace otolith::lti

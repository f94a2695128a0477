#include "controllers/lti/discretize.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <unsupported/Eigen/MatrixFunctions>

namespace otolith::lti {

Eigen::MatrixXd matrix_exponential(const Eigen::MatrixXd& m) {
  return m.exp();
}

StateSpaceMatrices discretize_zoh(const StateSpaceMatrices& continuous, double sample_time_s) {
  if (!(sample_time_s > 0.0)) throw std::invalid_argument("discretize_zoh: sample time must be > 0");
  const Eigen::Index n = continuous.a.rows();
  const Eigen::Index m = continuous.b.cols();
  Eigen::MatrixXd block = Eigen::MatrixXd::Zero(n + m, n + m);
  block.topLeftCorner(n, n) = continuous.a * sample_time_s;
  block.topRightCorner(n, m) = continuous.b * sample_time_s;
  const Eigen::MatrixXd e = matrix_exponential(block);
  return {e.topLeftCorner(n, n), e.topRightCorner(n, m), continuous.c, continuous.d};
}

DiscreteStability discrete_stability(const Eigen::MatrixXd& a) {
  DiscreteStability s;
  if (!a.allFinite()) {
    s.spectral_radius = s.nyquist_ringing = std::numeric_limits<double>::infinity();
    return s;
  }
  const Eigen::VectorXcd z = Eigen::EigenSolver<Eigen::MatrixXd>(a, false).eigenvalues();
  for (Eigen::Index i = 0; i < z.size(); ++i) {
    const double m = std::abs(z(i));
    s.spectral_radius = std::max(s.spectral_radius, m);
    if (z(i).real() < 0.0) s.nyquist_ringing = std::max(s.nyquist_ringing, m);
  }
  return s;
}

std::vector<double> poly_multiply(const std::vector<double>& a, const std::vector<double>& b) {
  std::vector<double> out(a.size() + b.size() - 1, 0.0);
  for (std::size_t i = 0; i < a.size(); ++i)
    for (std::size_t j = 0; j < b.size(); ++j) out[i + j] += a[i] * b[j];
  return out;
}

StateSpaceMatrices transfer_function(const std::vector<double>& numerator, const std::vector<double>& denominator) {
  if (denominator.empty() || denominator.front() == 0.0)
    throw std::invalid_argument("transfer_function: leading denominator coefficient is zero");
  if (numerator.size() > denominator.size())
    throw std::invalid_argument("transfer_function: improper (deg num > deg den)");
  const auto n = static_cast<Eigen::Index>(denominator.size() - 1);
  // Normalize to a monic denominator and pad the numerator to the same length.
  const double lead = denominator.front();
  std::vector<double> den(denominator.size()), num(denominator.size(), 0.0);
  for (std::size_t i = 0; i < den.size(); ++i) den[i] = denominator[i] / lead;
  const std::size_t pad = denominator.size() - numerator.size();
  for (std::size_t i = 0; i < numerator.size(); ++i) num[pad + i] = numerator[i] / lead;

  StateSpaceMatrices ss;
  ss.a = Eigen::MatrixXd::Zero(n, n);
  ss.b = Eigen::MatrixXd::Zero(n, 1);
  ss.c = Eigen::MatrixXd::Zero(1, n);
  ss.d = Eigen::MatrixXd::Constant(1, 1, num[0]);
  if (n == 0) return ss;
  // Controllable canonical form: x_{i+1}' = x_{i+2}, x_n' = -Σ a_k x + u, states x_1 = lowest.
  for (Eigen::Index i = 0; i + 1 < n; ++i) ss.a(i, i + 1) = 1.0;
  for (Eigen::Index k = 0; k < n; ++k) ss.a(n - 1, k) = -den[static_cast<std::size_t>(n - k)];
  ss.b(n - 1, 0) = 1.0;
  // y = Σ (b_k − b_0 a_k) x_k, with the direct term b_0 split off.
  for (Eigen::Index k = 0; k < n; ++k) {
    const auto idx = static_cast<std::size_t>(n - k);
    ss.c(0, k) = num[idx] - num[0] * den[idx];
  }
  return ss;
}

}  // namespace otolith::lti

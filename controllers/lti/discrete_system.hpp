// A fixed-size discrete-time state-space system, stepped without allocation.
#pragma once

#include <Eigen/Core>
#include <stdexcept>

#include "controllers/lti/discretize.hpp"

namespace otolith::lti {

/// x⁺ = A x + B u, y = C x + D u with compile-time sizes, so that step() never allocates.
template <int N, int M = 1, int P = 1>
class DiscreteSystem {
 public:
  using State = Eigen::Matrix<double, N, 1>;
  using Input = Eigen::Matrix<double, M, 1>;
  using Output = Eigen::Matrix<double, P, 1>;

  DiscreteSystem() = default;
  explicit DiscreteSystem(const StateSpaceMatrices& discrete) { assign(discrete); }

  /// Takes already-discretized matrices (sizes checked).
  void assign(const StateSpaceMatrices& discrete) {
    if (discrete.a.rows() != N || discrete.a.cols() != N || discrete.b.cols() != M || discrete.c.rows() != P)
      throw std::invalid_argument("DiscreteSystem: matrix sizes do not match the template");
    a_ = discrete.a;
    b_ = discrete.b;
    c_ = discrete.c;
    d_ = discrete.d;
    x_.setZero();
  }

  /// Output for input u at the current state, then advances the state.
  Output step(const Input& u) {
    const Output y = c_ * x_ + d_ * u;
    x_ = (a_ * x_ + b_ * u).eval();
    return y;
  }
  /// Output for input u at the current state, without advancing.
  Output output(const Input& u) const { return c_ * x_ + d_ * u; }

  /// Sets the state to the equilibrium for a constant input u: x = (I − A)⁻¹ B u.
  void set_steady_state(const Input& u) {
    x_ = (Eigen::Matrix<double, N, N>::Identity() - a_).fullPivLu().solve(b_ * u);
  }
  void reset() { x_.setZero(); }
  State& state() { return x_; }
  const State& state() const { return x_; }
  const Eigen::Matrix<double, N, N>& a() const { return a_; }
  const Eigen::Matrix<double, N, M>& b() const { return b_; }
  const Eigen::Matrix<double, P, N>& c() const { return c_; }
  const Eigen::Matrix<double, P, M>& d() const { return d_; }

 private:
  Eigen::Matrix<double, N, N> a_ = Eigen::Matrix<double, N, N>::Zero();
  Eigen::Matrix<double, N, M> b_ = Eigen::Matrix<double, N, M>::Zero();
  Eigen::Matrix<double, P, N> c_ = Eigen::Matrix<double, P, N>::Zero();
  Eigen::Matrix<double, P, M> d_ = Eigen::Matrix<double, P, M>::Zero();
  State x_ = State::Zero();
};

/// SISO transfer function num/den discretized by ZOH at sample_time_s into a DiscreteSystem<N>.
template <int N>
DiscreteSystem<N> discrete_transfer_function(const std::vector<double>& numerator,
                                             const std::vector<double>& denominator, double sample_time_s) {
  return DiscreteSystem<N>(discretize_zoh(transfer_function(numerator, denominator), sample_time_s));
}

}  // namespace otolith::lti

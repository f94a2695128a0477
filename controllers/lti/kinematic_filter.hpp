// A linear filter whose output is a position, with its velocity and acceleration: the building
// block of the washout channels. Position(s)/input(s) = num(s)/den(s) with relative degree ≥ 1;
// realized in controllable canonical form and discretized by exact ZOH.
#pragma once

#include <Eigen/Dense>
#include <vector>

#include "controllers/lti/discretize.hpp"

namespace otolith::lti {

struct Kinematics {
  double position = 0.0, velocity = 0.0, acceleration = 0.0;
};

template <int N>
class KinematicFilter {
 public:
  KinematicFilter() = default;
  KinematicFilter(const std::vector<double>& numerator, const std::vector<double>& denominator, double sample_time_s) {
    if (numerator.size() >= denominator.size())
      throw std::invalid_argument("KinematicFilter: position must have relative degree >= 1");
    const StateSpaceMatrices c = transfer_function(numerator, denominator);
    if (c.a.rows() != N) throw std::invalid_argument("KinematicFilter: order mismatch");
    a_c_ = c.a;
    const Eigen::Matrix<double, N, 1> b = c.b;
    const Eigen::Matrix<double, 1, N> cp = c.c;
    const StateSpaceMatrices d = discretize_zoh(c, sample_time_s);
    a_d_ = d.a;
    b_d_ = d.b;
    c_p_ = cp;
    c_v_ = cp * a_c_;
    c_a_ = cp * a_c_ * a_c_;
    d_v_ = (cp * b)(0);  // 0 for relative degree ≥ 2
    d_a_ = (cp * a_c_ * b)(0);
    d_a_rate_ = d_v_;  // weight of the input's derivative in the acceleration
    x_.setZero();
  }

  /// Advances one sample with input u held (ZOH), then returns the kinematics at the end of the
  /// step (input u and its derivative u_rate still applied).
  Kinematics step(double u, double u_rate = 0.0) {
    x_ = (a_d_ * x_ + b_d_ * u).eval();
    return output(u, u_rate);
  }

  Kinematics output(double u, double u_rate = 0.0) const {
    Kinematics k;
    k.position = (c_p_ * x_)(0);
    k.velocity = (c_v_ * x_)(0) + d_v_ * u;
    k.acceleration = (c_a_ * x_)(0) + d_a_ * u + d_a_rate_ * u_rate;
    return k;
  }

  /// Chooses the state (least-norm where under-determined) whose outputs are `target` for input u.
  void set_kinematics(const Kinematics& target, double u, double u_rate = 0.0) {
    Eigen::Matrix<double, 3, N> o;
    o.row(0) = c_p_;
    o.row(1) = c_v_;
    o.row(2) = c_a_;
    Eigen::Vector3d y(target.position, target.velocity - d_v_ * u, target.acceleration - d_a_ * u - d_a_rate_ * u_rate);
    constexpr int kRows = N < 3 ? N : 3;  // fit as many derivatives as the state can hold
    const Eigen::Matrix<double, kRows, N> rows = o.template topRows<kRows>();
    const Eigen::Matrix<double, kRows, 1> rhs = y.template head<kRows>();
    x_ = rows.completeOrthogonalDecomposition().solve(rhs);
  }

  void reset() { x_.setZero(); }
  /// The discrete state matrix (for stability checks at configure).
  const Eigen::Matrix<double, N, N>& discrete_a() const { return a_d_; }

 private:
  Eigen::Matrix<double, N, N> a_c_, a_d_;
  Eigen::Matrix<double, N, 1> b_d_;
  Eigen::Matrix<double, 1, N> c_p_, c_v_, c_a_;
  double d_v_ = 0.0, d_a_ = 0.0, d_a_rate_ = 0.0;
  Eigen::Matrix<double, N, 1> x_ = Eigen::Matrix<double, N, 1>::Zero();
};

}  // namespace otolith::lti

// Algebraic Riccati equations for the optimal and nonlinear washout filters
// (docs/design/optimal.md, §5.4). The design-time solver wraps SLICOT SB02OD (deflating subspaces
// of the extended pencil, Van Dooren 1981); every solution is checked by its residual, computed
// here independently. The run-time refiner (Newton–Hewer iteration, Stein equations by Smith
// doubling) has fixed sizes and never allocates, so the nonlinear filter can re-solve on line from
// the last solution.
//
//   discrete:   AᵀXA − X − (AᵀXB + S)(R + BᵀXB)⁻¹(BᵀXA + Sᵀ) + Q = 0,  K = (R + BᵀXB)⁻¹(BᵀXA + Sᵀ)
//   continuous: AᵀX + XA − (XB + S)R⁻¹(BᵀX + Sᵀ) + Q = 0,            K = R⁻¹(BᵀX + Sᵀ)
// The optimal control is u = −K x in both cases.
#pragma once

#include <Eigen/Dense>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>

namespace otolith::riccati {

enum class RiccatiStatus : std::uint8_t {
  kOk = 0,
  kInvalidDimensions,  ///< A not square, B/Q/R/S sizes do not agree
  kNotFinite,          ///< a NaN or Inf in the data
  kSolverFailed,       ///< SLICOT returned INFO ≠ 0 (singular pencil, QZ or reordering failure)
  kNotStabilizing,     ///< A − BK has an eigenvalue on or outside the stability boundary:
                       ///< (A, B) not stabilizable or (Q, A) not detectable
  kResidualTooLarge,   ///< the solution does not satisfy the equation to the requested accuracy
};
const char* status_message(RiccatiStatus status);

/// Thrown by the solvers; what() names the status, the SLICOT INFO and the residual.
class RiccatiError : public std::runtime_error {
 public:
  RiccatiError(RiccatiStatus status, const std::string& detail)
      : std::runtime_error(std::string("Riccati equation: ") + status_message(status) +
                           (detail.empty() ? "" : " (" + detail + ")")),
        status_(status) {}
  RiccatiStatus status() const { return status_; }

 private:
  RiccatiStatus status_;
};

struct RiccatiSolution {
  Eigen::MatrixXd x;                         ///< the stabilizing solution, symmetric
  Eigen::MatrixXd k;                         ///< the optimal gain, u = −K x
  Eigen::VectorXcd closed_loop_eigenvalues;  ///< eigenvalues of A − BK (Eigen, not SLICOT's)
  double relative_residual = 0.0;            ///< see discrete_residual / continuous_residual
  double rcond = 0.0;                        ///< SLICOT's reciprocal condition estimate
};

/// Solves the discrete-time equation. S may be an empty matrix (no cross term). Throws
/// RiccatiError when SLICOT fails, the result is not stabilizing or its relative residual exceeds
/// `residual_tolerance`.
RiccatiSolution solve_discrete(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b, const Eigen::MatrixXd& q,
                               const Eigen::MatrixXd& r, const Eigen::MatrixXd& s = Eigen::MatrixXd(),
                               double residual_tolerance = 1e-8);

/// Solves the continuous-time equation (SB02OD with DICO = 'C'); same contract.
RiccatiSolution solve_continuous(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b, const Eigen::MatrixXd& q,
                                 const Eigen::MatrixXd& r, const Eigen::MatrixXd& s = Eigen::MatrixXd(),
                                 double residual_tolerance = 1e-8);

/// ‖residual‖_F / (‖Q‖_F + ‖X‖_F + ‖AᵀXA‖_F + ‖(AᵀXB+S)K‖_F): 0 for an exact solution, about
/// machine precision for a good one, independent of the scaling of the data.
double discrete_residual(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b, const Eigen::MatrixXd& q,
                         const Eigen::MatrixXd& r, const Eigen::MatrixXd& s, const Eigen::MatrixXd& x);
double continuous_residual(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b, const Eigen::MatrixXd& q,
                           const Eigen::MatrixXd& r, const Eigen::MatrixXd& s, const Eigen::MatrixXd& x);

/// Warm-started refinement of a discrete Riccati solution with compile-time sizes: no allocation
/// after construction. One Newton–Hewer step solves the Stein equation
///   X = A_Kᵀ X A_K + Q − S K − KᵀSᵀ + KᵀRK,  A_K = A − BK
/// by Smith doubling (X ← X + ΦᵀXΦ, Φ ← Φ²) and updates K; from a stabilizing K it converges
/// quadratically (Hewer 1971). A step that would not be stabilizing is rejected and leaves the
/// previous solution in place.
template <int N, int M>
class DiscreteRiccatiRefiner {
 public:
  using MatrixN = Eigen::Matrix<double, N, N>;
  using MatrixNM = Eigen::Matrix<double, N, M>;
  using MatrixMN = Eigen::Matrix<double, M, N>;
  using MatrixM = Eigen::Matrix<double, M, M>;

  struct Info {
    int iterations = 0;    ///< Newton steps taken
    bool accepted = true;  ///< false: a step was rejected (kept the previous solution)
    double relative_residual = 0.0;
  };

  DiscreteRiccatiRefiner() = default;

  void set_problem(const MatrixN& a, const MatrixNM& b, const MatrixN& q, const MatrixM& r, const MatrixNM& s) {
    a_ = a;
    b_ = b;
    q_ = q;
    r_ = r;
    s_ = s;
  }
  /// Changes the state weight only.
  void set_q(const MatrixN& q) { q_ = q; }
  /// Changes the whole cost (the nonlinear filter's R_d(t) enters Q, R and S of the sampled cost).
  void set_cost(const MatrixN& q, const MatrixM& r, const MatrixNM& s) {
    q_ = q;
    r_ = r;
    s_ = s;
  }
  /// Takes X (e.g. SLICOT's solution) and the gain it implies.
  void warm_start(const MatrixN& x) {
    x_ = x;
    k_ = gain_for(x_);
  }

  /// Up to `max_iterations` Newton steps, stopping early below `tolerance`. Bounded work:
  /// max_iterations · (doubling_steps + 4) products of N×N matrices.
  Info refine(int max_iterations, double tolerance = 1e-12, int doubling_steps = 24) {
    Info info;
    info.relative_residual = residual();
    for (int i = 0; i < max_iterations && info.relative_residual > tolerance; ++i) {
      const MatrixN a_k = a_ - b_ * k_;
      const MatrixMN rk = r_ * k_;
      const MatrixN sk = s_ * k_;
      MatrixN x = q_ - sk - sk.transpose() + k_.transpose() * rk;
      MatrixN phi = a_k;
      bool converged = false;
      for (int d = 0; d < doubling_steps; ++d) {
        x.noalias() += phi.transpose() * x * phi;
        phi = (phi * phi).eval();
        const double phi_norm = phi.cwiseAbs().maxCoeff();
        if (!(phi_norm < 1e6)) break;  // A_K not stable: the series diverges
        if (phi_norm < 1e-15) {
          converged = true;
          break;
        }
      }
      if (!converged && !(phi.cwiseAbs().maxCoeff() < 1e-9)) {
        info.accepted = false;
        break;
      }
      const MatrixN x_sym = 0.5 * (x + x.transpose());
      const MatrixMN k = gain_for(x_sym);
      if (!x_sym.allFinite() || !k.allFinite()) {
        info.accepted = false;
        break;
      }
      const MatrixN x_previous = x_;
      const MatrixMN k_previous = k_;
      x_ = x_sym;
      k_ = k;
      const double res = residual();
      ++info.iterations;
      if (!(res < 10.0 * info.relative_residual + 1e-12)) {  // diverging: undo
        x_ = x_previous;
        k_ = k_previous;
        info.accepted = false;
        break;
      }
      info.relative_residual = res;
    }
    return info;
  }

  /// The relative residual (as discrete_residual) of the current X.
  double residual() const {
    const MatrixN axa = a_.transpose() * x_ * a_;
    const MatrixNM axb_s = a_.transpose() * x_ * b_ + s_;
    const MatrixN correction = axb_s * gain_for(x_);
    const MatrixN res = axa - x_ - correction + q_;
    const double scale = q_.norm() + x_.norm() + axa.norm() + correction.norm();
    return scale > 0.0 ? res.norm() / scale : 0.0;
  }

  const MatrixN& x() const { return x_; }
  const MatrixMN& k() const { return k_; }

 private:
  MatrixMN gain_for(const MatrixN& x) const {
    const MatrixM h = r_ + b_.transpose() * x * b_;
    const MatrixMN rhs = b_.transpose() * x * a_ + s_.transpose();
    return h.ldlt().solve(rhs);
  }

  MatrixN a_ = MatrixN::Zero(), q_ = MatrixN::Zero(), x_ = MatrixN::Zero();
  MatrixNM b_ = MatrixNM::Zero(), s_ = MatrixNM::Zero();
  MatrixM r_ = MatrixM::Identity();
  MatrixMN k_ = MatrixMN::Zero();
};

}  // namespace otolith::riccati

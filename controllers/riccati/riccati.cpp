#include "controllers/riccati/riccati.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cstdio>
#include <vector>

// SLICOT SB02OD, Fortran calling convention: every argument by reference, column-major arrays,
// LOGICAL as a 4-byte integer, and one hidden length per CHARACTER argument at the end.
extern "C" void sb02od_(const char* dico, const char* jobb, const char* fact, const char* uplo, const char* jobl,
                        const char* sort, const int* n, const int* m, const int* p, const double* a, const int* lda,
                        const double* b, const int* ldb, const double* q, const int* ldq, const double* r,
                        const int* ldr, const double* l, const int* ldl, double* rcond, double* x, const int* ldx,
                        double* alfar, double* alfai, double* beta, double* s, const int* lds, double* t,
                        const int* ldt, double* u, const int* ldu, const double* tol, int* iwork, double* dwork,
                        const int* ldwork, int* bwork, int* info, std::size_t dico_len, std::size_t jobb_len,
                        std::size_t fact_len, std::size_t uplo_len, std::size_t jobl_len, std::size_t sort_len);

namespace otolith::riccati {

const char* status_message(RiccatiStatus status) {
  switch (status) {
    case RiccatiStatus::kOk:
      return "solved";
    case RiccatiStatus::kInvalidDimensions:
      return "matrix dimensions do not agree";
    case RiccatiStatus::kNotFinite:
      return "the data contain NaN or Inf";
    case RiccatiStatus::kSolverFailed:
      return "SLICOT SB02OD failed";
    case RiccatiStatus::kNotStabilizing:
      return "no stabilizing solution: (A, B) not stabilizable or (Q, A) not detectable";
    case RiccatiStatus::kResidualTooLarge:
      return "the solution's residual is too large";
  }
  return "unknown status";
}

namespace {
using Eigen::MatrixXd;

const char* slicot_info_message(int info) {
  switch (info) {
    case 1:
      return "the extended matrix pencil is singular";
    case 2:
      return "the QZ algorithm failed";
    case 3:
      return "reordering of the generalized eigenvalues failed";
    case 4:
      return "reordering changed the eigenvalues (ill-conditioned or on the boundary)";
    case 5:
      return "the stable deflating subspace does not have dimension N";
    case 6:
      return "singular matrix while computing X (not stabilizable or not detectable)";
    default:
      return info < 0 ? "illegal argument" : "unknown failure";
  }
}

std::string format(const char* fmt, double a, double b = 0.0) {
  char buffer[160];
  std::snprintf(buffer, sizeof buffer, fmt, a, b);
  return buffer;
}

MatrixXd cross_term(const MatrixXd& s, Eigen::Index n, Eigen::Index m) {
  if (s.size() == 0) return MatrixXd::Zero(n, m);
  if (s.rows() != n || s.cols() != m) throw RiccatiError(RiccatiStatus::kInvalidDimensions, "S must be N×M");
  return s;
}

void check_dimensions(const MatrixXd& a, const MatrixXd& b, const MatrixXd& q, const MatrixXd& r) {
  const Eigen::Index n = a.rows();
  if (n == 0 || a.cols() != n || b.rows() != n || b.cols() == 0 || q.rows() != n || q.cols() != n ||
      r.rows() != b.cols() || r.cols() != b.cols())
    throw RiccatiError(RiccatiStatus::kInvalidDimensions, "A N×N, B N×M, Q N×N, R M×M with N, M ≥ 1");
  if (!a.allFinite() || !b.allFinite() || !q.allFinite() || !r.allFinite())
    throw RiccatiError(RiccatiStatus::kNotFinite, "");
}

RiccatiSolution solve(bool discrete, const MatrixXd& a, const MatrixXd& b, const MatrixXd& q_in, const MatrixXd& r_in,
                      const MatrixXd& s_in, double tolerance) {
  check_dimensions(a, b, q_in, r_in);
  const int n = static_cast<int>(a.rows());
  const int m = static_cast<int>(b.cols());
  const MatrixXd s = cross_term(s_in, n, m);
  if (!s.allFinite()) throw RiccatiError(RiccatiStatus::kNotFinite, "S");
  const MatrixXd q = 0.5 * (q_in + q_in.transpose());
  const MatrixXd r = 0.5 * (r_in + r_in.transpose());

  const int p = 1;  // not used with FACT = 'N'
  const int nn = 2 * n, nnm = 2 * n + m;
  const int lds = nnm, ldt = nnm, ldu = nn;
  const int ldwork = std::max({7 * (nn + 1) + 16, 16 * n, nnm, 3 * m}) * 4 + 64 * n;
  MatrixXd x(n, n), s_work(lds, nnm), t_work(ldt, nn), u_work(ldu, nn);
  std::vector<double> alfar(static_cast<std::size_t>(nn)), alfai(alfar.size()), beta(alfar.size());
  std::vector<double> dwork(static_cast<std::size_t>(ldwork));
  std::vector<int> iwork(static_cast<std::size_t>(std::max({1, m, nn})));
  std::vector<int> bwork(static_cast<std::size_t>(nn));
  double rcond = 0.0;
  const double tol = 0.0;  // SLICOT's default (machine epsilon)
  int info = 0;
  const char dico = discrete ? 'D' : 'C';
  sb02od_(&dico, "B", "N", "U", "N", "S", &n, &m, &p, a.data(), &n, b.data(), &n, q.data(), &n, r.data(), &m, s.data(),
          &n, &rcond, x.data(), &n, alfar.data(), alfai.data(), beta.data(), s_work.data(), &lds, t_work.data(), &ldt,
          u_work.data(), &ldu, &tol, iwork.data(), dwork.data(), &ldwork, bwork.data(), &info, 1, 1, 1, 1, 1, 1);
  if (info != 0) {
    throw RiccatiError(RiccatiStatus::kSolverFailed,
                       "INFO = " + std::to_string(info) + ": " + slicot_info_message(info));
  }
  RiccatiSolution sol;
  sol.x = 0.5 * (x + x.transpose());
  sol.rcond = rcond;
  if (discrete) {
    const MatrixXd h = r + b.transpose() * sol.x * b;
    sol.k = h.ldlt().solve(b.transpose() * sol.x * a + s.transpose());
    sol.relative_residual = discrete_residual(a, b, q, r, s, sol.x);
  } else {
    sol.k = r.ldlt().solve(b.transpose() * sol.x + s.transpose());
    sol.relative_residual = continuous_residual(a, b, q, r, s, sol.x);
  }
  const MatrixXd closed_loop = a - b * sol.k;
  sol.closed_loop_eigenvalues = Eigen::EigenSolver<MatrixXd>(closed_loop, false).eigenvalues();
  double worst = -1e300;
  for (Eigen::Index i = 0; i < sol.closed_loop_eigenvalues.size(); ++i) {
    const auto lambda = sol.closed_loop_eigenvalues(i);
    worst = std::max(worst, discrete ? std::abs(lambda) : lambda.real());
  }
  if (!sol.x.allFinite() || !sol.k.allFinite() || !(discrete ? worst < 1.0 : worst < 0.0)) {
    throw RiccatiError(
        RiccatiStatus::kNotStabilizing,
        format(discrete ? "largest |eigenvalue| of A − BK = %.9g" : "largest Re(eigenvalue) of A − BK = %.9g", worst));
  }
  if (!(sol.relative_residual <= tolerance)) {
    throw RiccatiError(RiccatiStatus::kResidualTooLarge,
                       format("relative residual %.3g > %.3g", sol.relative_residual, tolerance));
  }
  return sol;
}
}  // namespace

double discrete_residual(const MatrixXd& a, const MatrixXd& b, const MatrixXd& q, const MatrixXd& r,
                         const MatrixXd& s_in, const MatrixXd& x) {
  const MatrixXd s = cross_term(s_in, a.rows(), b.cols());
  const MatrixXd axa = a.transpose() * x * a;
  const MatrixXd axb_s = a.transpose() * x * b + s;
  const MatrixXd h = r + b.transpose() * x * b;
  const MatrixXd correction = axb_s * h.ldlt().solve(axb_s.transpose());
  const MatrixXd res = axa - x - correction + q;
  const double scale = q.norm() + x.norm() + axa.norm() + correction.norm();
  return scale > 0.0 ? res.norm() / scale : 0.0;
}

double continuous_residual(const MatrixXd& a, const MatrixXd& b, const MatrixXd& q, const MatrixXd& r,
                           const MatrixXd& s_in, const MatrixXd& x) {
  const MatrixXd s = cross_term(s_in, a.rows(), b.cols());
  const MatrixXd xa = x * a;
  const MatrixXd xb_s = x * b + s;
  const MatrixXd correction = xb_s * r.ldlt().solve(xb_s.transpose());
  const MatrixXd res = a.transpose() * x + xa - correction + q;
  const double scale = q.norm() + 2.0 * xa.norm() + correction.norm();
  return scale > 0.0 ? res.norm() / scale : 0.0;
}

RiccatiSolution solve_discrete(const MatrixXd& a, const MatrixXd& b, const MatrixXd& q, const MatrixXd& r,
                               const MatrixXd& s, double residual_tolerance) {
  return solve(true, a, b, q, r, s, residual_tolerance);
}

RiccatiSolution solve_continuous(const MatrixXd& a, const MatrixXd& b, const MatrixXd& q, const MatrixXd& r,
                                 const MatrixXd& s, double residual_tolerance) {
  return solve(false, a, b, q, r, s, residual_tolerance);
}

}  // namespace otolith::riccati

// The SLICOT Riccati wrapper and the warm-started refiner (controllers/riccati).
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "controllers/riccati/riccati.hpp"
#include "tests/unit/support/allocation_counter.hpp"

using namespace otolith::riccati;
using Eigen::MatrixXd;

namespace {
struct Problem {
  MatrixXd a, b, q, r, s;
};

// A random system with weights from one factor [C D], so [[Q, S], [Sᵀ, R]] ⪰ 0 (a valid cost).
Problem random_problem(std::mt19937& rng, int n, int m, double spectral_radius) {
  std::normal_distribution<double> normal;
  auto random = [&](int rows, int cols) {
    MatrixXd x(rows, cols);
    for (int i = 0; i < rows; ++i)
      for (int j = 0; j < cols; ++j) x(i, j) = normal(rng);
    return x;
  };
  Problem p;
  p.a = random(n, n);
  const double rho = Eigen::EigenSolver<MatrixXd>(p.a, false).eigenvalues().cwiseAbs().maxCoeff();
  p.a *= spectral_radius / rho;  // possibly unstable: the feedback has to stabilize it
  p.b = random(n, m);
  const MatrixXd c = random(n, n), d = random(n, m);
  p.q = c.transpose() * c + 0.1 * MatrixXd::Identity(n, n);
  p.s = 0.5 * c.transpose() * d;
  p.r = 0.25 * d.transpose() * d + MatrixXd::Identity(m, m);
  return p;
}
}  // namespace

TEST(Riccati, ScalarDiscreteMatchesTheClosedForm) {
  // x = a²x − (abx)²/(r + b²x) + q  ⇔  b²x² + (r(1 − a²) − qb²)x − qr = 0
  const double a = 1.2, b = 0.5, q = 2.0, r = 0.3;
  const double lin = r * (1 - a * a) - q * b * b;
  const double expected = (-lin + std::sqrt(lin * lin + 4 * b * b * q * r)) / (2 * b * b);
  const auto sol = solve_discrete(MatrixXd::Constant(1, 1, a), MatrixXd::Constant(1, 1, b), MatrixXd::Constant(1, 1, q),
                                  MatrixXd::Constant(1, 1, r));
  EXPECT_NEAR(sol.x(0, 0), expected, 1e-12 * expected);
  EXPECT_NEAR(sol.k(0, 0), a * b * expected / (r + b * b * expected), 1e-12);
  EXPECT_LT(std::abs(sol.closed_loop_eigenvalues(0)), 1.0);
  EXPECT_LT(sol.relative_residual, 1e-14);
}

TEST(Riccati, ScalarContinuousMatchesTheClosedForm) {
  const double a = 0.7, b = 2.0, q = 3.0, r = 0.5;
  const double expected = r * (a + std::sqrt(a * a + b * b * q / r)) / (b * b);
  const auto sol = solve_continuous(MatrixXd::Constant(1, 1, a), MatrixXd::Constant(1, 1, b),
                                    MatrixXd::Constant(1, 1, q), MatrixXd::Constant(1, 1, r));
  EXPECT_NEAR(sol.x(0, 0), expected, 1e-12 * expected);
  EXPECT_LT(sol.closed_loop_eigenvalues(0).real(), 0.0);
}

TEST(Riccati, DoubleIntegratorTextbookExample) {
  // ẍ = u, Q = I, R = 1 (SB02OD's documentation example): X = [[√3, 1], [1, √3]], K = [1, √3].
  MatrixXd a(2, 2), b(2, 1);
  a << 0, 1, 0, 0;
  b << 0, 1;
  const auto sol = solve_continuous(a, b, MatrixXd::Identity(2, 2), MatrixXd::Identity(1, 1));
  EXPECT_NEAR(sol.x(0, 0), std::sqrt(3.0), 1e-12);
  EXPECT_NEAR(sol.x(0, 1), 1.0, 1e-12);
  EXPECT_NEAR(sol.x(1, 1), std::sqrt(3.0), 1e-12);
  EXPECT_NEAR(sol.k(0, 0), 1.0, 1e-12);
  EXPECT_NEAR(sol.k(0, 1), std::sqrt(3.0), 1e-12);
}

TEST(Riccati, RandomStabilizableSystemsHaveSmallResiduals) {
  std::mt19937 rng(42);
  for (int trial = 0; trial < 40; ++trial) {
    const int n = 1 + trial % 12, m = 1 + trial % 3;
    const Problem p = random_problem(rng, n, m, trial % 2 == 0 ? 1.3 : 0.8);
    const auto sol = solve_discrete(p.a, p.b, p.q, p.r, p.s);
    EXPECT_LT(sol.relative_residual, 1e-10) << "trial " << trial;
    EXPECT_LT(discrete_residual(p.a, p.b, p.q, p.r, p.s, sol.x), 1e-10);
    EXPECT_LT(sol.closed_loop_eigenvalues.cwiseAbs().maxCoeff(), 1.0) << "trial " << trial;
    EXPECT_LT((sol.x - sol.x.transpose()).norm(), 1e-12 * (1 + sol.x.norm()));
    // The solution is positive semi-definite.
    EXPECT_GT(Eigen::SelfAdjointEigenSolver<MatrixXd>(sol.x).eigenvalues().minCoeff(), -1e-9 * sol.x.norm());
  }
}

TEST(Riccati, UnstabilizableSystemIsRejectedWithAClearError) {
  // An unstable mode (2) the input cannot reach.
  MatrixXd a(2, 2), b(2, 1);
  a << 2.0, 0.0, 0.0, 0.5;
  b << 0.0, 1.0;
  try {
    solve_discrete(a, b, MatrixXd::Identity(2, 2), MatrixXd::Identity(1, 1));
    FAIL() << "expected RiccatiError";
  } catch (const RiccatiError& e) {
    EXPECT_TRUE(e.status() == RiccatiStatus::kSolverFailed || e.status() == RiccatiStatus::kNotStabilizing) << e.what();
  }
  EXPECT_THROW(solve_discrete(a, MatrixXd::Ones(3, 1), MatrixXd::Identity(2, 2), MatrixXd::Identity(1, 1)),
               RiccatiError);
}

TEST(Riccati, RefinerRecoversTheNewSolutionFromAWarmStartWithoutAllocating) {
  std::mt19937 rng(7);
  const Problem p = random_problem(rng, 6, 2, 1.1);
  const auto first = solve_discrete(p.a, p.b, p.q, p.r, p.s);
  const MatrixXd q2 = 1.5 * p.q;  // what the nonlinear filter does: a heavier state weight
  const auto second = solve_discrete(p.a, p.b, q2, p.r, p.s);

  DiscreteRiccatiRefiner<6, 2> dut;
  dut.set_problem(p.a, p.b, p.q, p.r, p.s);
  dut.warm_start(first.x);
  EXPECT_LT(dut.residual(), 1e-10);
  dut.set_q(q2);
  const double start = dut.residual();
  otolith::testing::AllocationGuard guard;
  const auto info = dut.refine(4);
  EXPECT_EQ(guard.count(), 0u);
  EXPECT_TRUE(info.accepted);
  EXPECT_LE(info.iterations, 4);
  EXPECT_LT(info.relative_residual, 1e-11);
  EXPECT_LT(info.relative_residual, start);
  EXPECT_LT((dut.x() - second.x).norm(), 1e-8 * second.x.norm());
  EXPECT_LT((MatrixXd(dut.k()) - second.k).norm(), 1e-8 * (1 + second.k.norm()));
}

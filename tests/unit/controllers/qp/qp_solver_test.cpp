// The Goldfarb–Idnani QP solver against conditions computed here, not against itself: the KKT
// conditions of random feasible convex QPs (built around a known feasible point, with tight,
// equality, duplicate and degenerate constraints), brute force over active sets on small problems,
// a known optimum on problems built to have it, infeasible problems, bad inputs, warm starts on a
// drifting sequence, the iteration and time caps, and no heap allocation after setup().
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <iostream>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "controllers/qp/qp_solver.hpp"
#include "tests/unit/support/allocation_counter.hpp"

namespace qp = otolith::qp;
using Eigen::MatrixXd;
using Eigen::VectorXd;

namespace {

constexpr double kBig = 1e20;  // SolverSettings::infinity
constexpr double kInf = std::numeric_limits<double>::infinity();

struct Problem {
  MatrixXd H, A;
  VectorXd f, lb, ub, lbA, ubA;
  VectorXd x0;  // a feasible point (optimal when built so)
  bool x0_optimal = false;
};

bool finite_bound(double b) {
  return std::abs(b) < kBig;
}

double objective(const Problem& p, const VectorXd& x) {
  return 0.5 * x.dot(p.H * x) + p.f.dot(x);
}

struct Kkt {
  double stationarity = 0.0;     // ‖Hx + f + Aᵀy_A + y_x‖∞ / (1 + size of the terms)
  double primal = 0.0;           // largest bound violation (absolute; bounds are O(1))
  double sign = 0.0;             // multiplier on a side that has no bound, relative to 1 + ‖y‖∞
  double complementarity = 0.0;  // |y|·(distance to its bound), relative to 1 + ‖y‖∞
  int active = 0;                // constraints with a bound within 1e-9 of the value
};

void check_constraint(double v, double lo, double hi, double y, double ynorm, Kkt& k) {
  const bool has_lo = finite_bound(lo);
  const bool has_hi = finite_bound(hi);
  if (has_lo) k.primal = std::max(k.primal, lo - v);
  if (has_hi) k.primal = std::max(k.primal, v - hi);
  if ((has_lo && std::abs(v - lo) <= 1e-9) || (has_hi && std::abs(v - hi) <= 1e-9)) ++k.active;
  if (y > 0.0) {
    if (!has_hi)
      k.sign = std::max(k.sign, y / (1.0 + ynorm));
    else
      k.complementarity = std::max(k.complementarity, y * std::abs(hi - v) / (1.0 + ynorm));
  } else if (y < 0.0) {
    if (!has_lo)
      k.sign = std::max(k.sign, -y / (1.0 + ynorm));
    else
      k.complementarity = std::max(k.complementarity, -y * std::abs(v - lo) / (1.0 + ynorm));
  }
}

Kkt kkt(const Problem& p, const VectorXd& x, const VectorXd& yx, const VectorXd& yA) {
  Kkt k;
  const VectorXd hx = p.H * x;
  VectorXd aty = VectorXd::Zero(x.size());
  if (p.A.rows() > 0) aty = p.A.transpose() * yA;
  const VectorXd g = hx + p.f + aty + yx;
  const double scale = 1.0 + p.f.lpNorm<Eigen::Infinity>() + hx.lpNorm<Eigen::Infinity>() +
                       aty.lpNorm<Eigen::Infinity>() + yx.lpNorm<Eigen::Infinity>();
  k.stationarity = g.lpNorm<Eigen::Infinity>() / scale;
  double ynorm = yx.size() > 0 ? yx.lpNorm<Eigen::Infinity>() : 0.0;
  if (yA.size() > 0) ynorm = std::max(ynorm, yA.lpNorm<Eigen::Infinity>());
  for (Eigen::Index i = 0; i < x.size(); ++i) check_constraint(x[i], p.lb[i], p.ub[i], yx[i], ynorm, k);
  if (p.A.rows() > 0) {
    const VectorXd ax = p.A * x;
    for (Eigen::Index r = 0; r < ax.size(); ++r) check_constraint(ax[r], p.lbA[r], p.ubA[r], yA[r], ynorm, k);
  }
  return k;
}

VectorXd randn(std::mt19937& rng, Eigen::Index n) {
  std::normal_distribution<double> g(0.0, 1.0);
  VectorXd v(n);
  for (Eigen::Index i = 0; i < n; ++i) v[i] = g(rng);
  return v;
}

MatrixXd randn(std::mt19937& rng, Eigen::Index rows, Eigen::Index cols) {
  std::normal_distribution<double> g(0.0, 1.0);
  MatrixXd m(rows, cols);
  for (Eigen::Index j = 0; j < cols; ++j)
    for (Eigen::Index i = 0; i < rows; ++i) m(i, j) = g(rng);
  return m;
}

double uniform(std::mt19937& rng, double a, double b) {
  return std::uniform_real_distribution<double>(a, b)(rng);
}
int uniform_int(std::mt19937& rng, int a, int b) {
  return std::uniform_int_distribution<int>(a, b)(rng);
}

MatrixXd random_spd(std::mt19937& rng, int n) {
  const MatrixXd M = randn(rng, n, n);
  const double eps = std::pow(10.0, uniform(rng, -3.0, 0.0));
  return M.transpose() * M + eps * MatrixXd::Identity(n, n);
}

// Bounds around a value v known to be feasible. tight_bias > 0 makes tight sides more likely.
// Returns the kind: 0 loose box, 1 tight lower, 2 tight upper, 3 equality, 4 lower only,
// 5 upper only, 6 absent, 7 narrow box.
int random_bounds(std::mt19937& rng, double v, double tight_bias, double& lo, double& hi) {
  const double pick = uniform(rng, 0.0, 1.0);
  const double inf = uniform(rng, 0.0, 1.0) < 0.5 ? kBig : kInf;  // both spellings of "absent"
  int kind;
  if (pick < tight_bias)
    kind = uniform(rng, 0.0, 1.0) < 0.5 ? 1 : 2;
  else if (pick < tight_bias + 0.05)
    kind = 3;
  else
    kind = std::vector<int>{0, 0, 1, 2, 4, 5, 6, 7}[static_cast<std::size_t>(uniform_int(rng, 0, 7))];
  switch (kind) {
    case 0:
      lo = v - uniform(rng, 0.0, 2.0);
      hi = v + uniform(rng, 0.0, 2.0);
      break;
    case 1:
      lo = v;
      hi = uniform(rng, 0.0, 1.0) < 0.5 ? v + uniform(rng, 0.0, 2.0) : inf;
      break;
    case 2:
      hi = v;
      lo = uniform(rng, 0.0, 1.0) < 0.5 ? v - uniform(rng, 0.0, 2.0) : -inf;
      break;
    case 3:
      lo = v;
      hi = v;
      break;
    case 4:
      lo = v - uniform(rng, 0.0, 1.0);
      hi = inf;
      break;
    case 5:
      lo = -inf;
      hi = v + uniform(rng, 0.0, 1.0);
      break;
    case 6:
      lo = -inf;
      hi = inf;
      break;
    default:
      lo = v - 1e-3 * uniform(rng, 0.0, 1.0);
      hi = v + 1e-3 * uniform(rng, 0.0, 1.0);
      break;
  }
  return kind;
}

// A random feasible QP around x0. With optimal_x0, f is chosen so that x0 satisfies the KKT
// conditions with nonnegative multipliers on a random subset of the tight constraints (some zero:
// weakly active), and many constraints are tight: more active constraints than variables.
Problem random_problem(std::mt19937& rng, int n, int m, bool optimal_x0) {
  Problem p;
  p.H = random_spd(rng, n);
  p.x0 = VectorXd::NullaryExpr(n, [&] { return uniform(rng, -1.0, 1.0); });
  p.A = randn(rng, m, n);
  for (int r = 1; r < m; ++r) {
    const double pick = uniform(rng, 0.0, 1.0);
    const int k = uniform_int(rng, 0, r - 1);
    if (pick < 0.1)
      p.A.row(r) = p.A.row(k);  // duplicate row
    else if (pick < 0.15)
      p.A.row(r) = -2.0 * p.A.row(k);  // parallel, opposite
  }
  const VectorXd ax = p.A * p.x0;
  const double bias = optimal_x0 ? 0.6 : 0.25;
  VectorXd grad = VectorXd::Zero(n);  // Σ μ·(normal) of the chosen active sides
  std::vector<int> kinds(static_cast<std::size_t>(n + m));
  p.lb.resize(n);
  p.ub.resize(n);
  p.lbA.resize(m);
  p.ubA.resize(m);
  for (int i = 0; i < n; ++i)
    kinds[static_cast<std::size_t>(i)] = random_bounds(rng, p.x0[i], 0.3 * bias, p.lb[i], p.ub[i]);
  for (int r = 0; r < m; ++r)
    kinds[static_cast<std::size_t>(n + r)] = random_bounds(rng, ax[r], bias, p.lbA[r], p.ubA[r]);
  if (optimal_x0) {
    for (int c = 0; c < n + m; ++c) {
      const int kind = kinds[static_cast<std::size_t>(c)];
      if (kind != 1 && kind != 2 && kind != 3) continue;
      double mu = uniform(rng, 0.0, 1.0) < 0.25 ? 0.0 : uniform(rng, 0.0, 2.0);
      if (kind == 2) mu = -mu;
      if (kind == 3) mu = uniform(rng, -2.0, 2.0);
      if (c < n)
        grad[c] += mu;
      else
        grad += mu * p.A.row(c - n).transpose();
    }
    p.f = -p.H * p.x0 + grad;
    p.x0_optimal = true;
  } else {
    p.f = randn(rng, n) * uniform(rng, 0.5, 10.0);
  }
  return p;
}

/// Hands the solver p's vectors: the linear term, the bounds and the constraint bounds.
void update_vectors(qp::QpSolver& s, const Problem& p) {
  s.update_linear_term(p.f);
  s.update_bounds(p.lb, p.ub);
  s.update_constraint_bounds(p.lbA, p.ubA);
}

qp::SetupStatus setup(qp::QpSolver& s, const Problem& p, const qp::SolverSettings& settings = {}) {
  const qp::SetupStatus st = s.setup(p.H, p.A, settings);
  if (st != qp::SetupStatus::kOk) return st;
  update_vectors(s, p);
  return st;
}

// Brute force over active sets: for every choice of (inactive, at lower, at upper) per constraint,
// the equality-constrained minimizer if the choice has independent rows and it is feasible.
double brute_force_objective(const Problem& p) {
  const int n = static_cast<int>(p.H.rows());
  const int m = static_cast<int>(p.A.rows());
  const int total = n + m;
  int combos = 1;
  for (int i = 0; i < total; ++i) combos *= 3;
  double best = kInf;
  for (int code = 0; code < combos; ++code) {
    std::vector<std::pair<VectorXd, double>> rows;
    int c = code;
    bool ok = true;
    for (int k = 0; k < total && ok; ++k) {
      const int choice = c % 3;
      c /= 3;
      if (choice == 0) continue;
      VectorXd a = VectorXd::Zero(n);
      double lo, hi;
      if (k < n) {
        a[k] = 1.0;
        lo = p.lb[k];
        hi = p.ub[k];
      } else {
        a = p.A.row(k - n).transpose();
        lo = p.lbA[k - n];
        hi = p.ubA[k - n];
      }
      const double b = choice == 1 ? lo : hi;
      if (!finite_bound(b))
        ok = false;
      else
        rows.emplace_back(a, b);
    }
    if (!ok || static_cast<int>(rows.size()) > n) continue;
    const int q = static_cast<int>(rows.size());
    MatrixXd K = MatrixXd::Zero(n + q, n + q);
    VectorXd rhs(n + q);
    K.topLeftCorner(n, n) = p.H;
    rhs.head(n) = -p.f;
    for (int j = 0; j < q; ++j) {
      K.block(0, n + j, n, 1) = rows[static_cast<std::size_t>(j)].first;
      K.block(n + j, 0, 1, n) = rows[static_cast<std::size_t>(j)].first.transpose();
      rhs[n + j] = rows[static_cast<std::size_t>(j)].second;
    }
    Eigen::FullPivLU<MatrixXd> lu(K);
    if (lu.rank() < n + q) continue;
    const VectorXd sol = lu.solve(rhs);
    const VectorXd x = sol.head(n);
    bool feasible = true;
    for (int i = 0; i < n; ++i) {
      if (finite_bound(p.lb[i]) && x[i] < p.lb[i] - 1e-9) feasible = false;
      if (finite_bound(p.ub[i]) && x[i] > p.ub[i] + 1e-9) feasible = false;
    }
    if (m > 0) {
      const VectorXd ax = p.A * x;
      for (int r = 0; r < m; ++r) {
        if (finite_bound(p.lbA[r]) && ax[r] < p.lbA[r] - 1e-9) feasible = false;
        if (finite_bound(p.ubA[r]) && ax[r] > p.ubA[r] + 1e-9) feasible = false;
      }
    }
    if (feasible) best = std::min(best, objective(p, x));
  }
  return best;
}

struct Worst {
  Kkt kkt;
  double objective_error = 0.0;
  void update(const Kkt& k) {
    kkt.stationarity = std::max(kkt.stationarity, k.stationarity);
    kkt.primal = std::max(kkt.primal, k.primal);
    kkt.sign = std::max(kkt.sign, k.sign);
    kkt.complementarity = std::max(kkt.complementarity, k.complementarity);
  }
};

constexpr double kStationarityTol = 1e-9;
constexpr double kPrimalTol = 1e-8;
constexpr double kSignTol = 1e-10;
constexpr double kComplementarityTol = 1e-9;

void expect_kkt(const Kkt& k, const std::string& what) {
  EXPECT_LE(k.stationarity, kStationarityTol) << what;
  EXPECT_LE(k.primal, kPrimalTol) << what;
  EXPECT_LE(k.sign, kSignTol) << what;
  EXPECT_LE(k.complementarity, kComplementarityTol) << what;
}

}  // namespace

TEST(QpSolver, RandomFeasibleQpsSatisfyTheKktConditions) {
  std::mt19937 rng(20240611);
  Worst worst;
  int degenerate = 0;  // problems with more active constraints than variables at the solution
  int solved = 0;
  const int kProblems = 400;
  for (int t = 0; t < kProblems; ++t) {
    const int n = uniform_int(rng, 1, 40);
    const int m = uniform_int(rng, 0, 80);
    const bool optimal_x0 = t % 2 == 1;
    const Problem p = random_problem(rng, n, m, optimal_x0);
    qp::QpSolver s;
    qp::SolverSettings settings;
    settings.max_iterations = 1000;
    ASSERT_EQ(setup(s, p, settings), qp::SetupStatus::kOk);
    const qp::SolveStatus st = s.solve(t % 3 == 0);  // warm start from nothing = cold
    const std::string what = "problem " + std::to_string(t) + " n=" + std::to_string(n) + " m=" + std::to_string(m);
    ASSERT_EQ(st, qp::SolveStatus::kSolved) << what;
    ++solved;
    const Kkt k = kkt(p, s.solution(), s.bound_multipliers(), s.constraint_multipliers());
    expect_kkt(k, what);
    worst.update(k);
    if (k.active > n) ++degenerate;
    // The solver's own report agrees with the test's residuals.
    EXPECT_LE(s.info().primal_residual, kPrimalTol) << what;
    EXPECT_NEAR(s.info().objective, objective(p, s.solution()), 1e-9 * (1.0 + std::abs(s.info().objective))) << what;
    if (p.x0_optimal) {
      const double ref = objective(p, p.x0);
      const double err = std::abs(s.info().objective - ref) / (1.0 + std::abs(ref));
      worst.objective_error = std::max(worst.objective_error, err);
      EXPECT_LE(err, 1e-8) << what;
    }
  }
  EXPECT_EQ(solved, kProblems);
  EXPECT_GE(degenerate, 20) << "the generator should produce LICQ-failing problems";
  std::cout << "[ random QPs ] " << solved << " solved, " << degenerate
            << " with more active constraints than variables; worst stationarity " << worst.kkt.stationarity
            << ", primal " << worst.kkt.primal << ", sign " << worst.kkt.sign << ", complementarity "
            << worst.kkt.complementarity << ", objective vs known optimum " << worst.objective_error << "\n";
}

TEST(QpSolver, SmallProblemsMatchBruteForceOverActiveSets) {
  std::mt19937 rng(7);
  int compared = 0;
  double worst = 0.0;
  for (int t = 0; t < 200; ++t) {
    const int n = uniform_int(rng, 1, 3);
    const int m = t < 100 ? 0 : uniform_int(rng, 1, 3);  // first only bounds, then rows too
    Problem p = random_problem(rng, n, m, false);
    if (t < 100) {  // boxes that need not contain the unconstrained minimum or x0
      for (int i = 0; i < n; ++i) {
        const double a = uniform(rng, -2.0, 2.0);
        const double b = a + uniform(rng, 0.0, 2.0);
        const double kind = uniform(rng, 0.0, 1.0);
        p.lb[i] = kind < 0.2 ? -kBig : a;
        p.ub[i] = kind > 0.8 ? kBig : b;
      }
    }
    qp::QpSolver s;
    ASSERT_EQ(setup(s, p), qp::SetupStatus::kOk);
    ASSERT_EQ(s.solve(), qp::SolveStatus::kSolved) << t;
    const double ref = brute_force_objective(p);
    ASSERT_TRUE(std::isfinite(ref)) << t;
    const double err = std::abs(s.info().objective - ref) / (1.0 + std::abs(ref));
    worst = std::max(worst, err);
    EXPECT_LE(err, 1e-9) << t;
    expect_kkt(kkt(p, s.solution(), s.bound_multipliers(), s.constraint_multipliers()), std::to_string(t));
    ++compared;
  }
  std::cout << "[ brute force ] " << compared << " problems, worst relative objective error " << worst << "\n";
}

TEST(QpSolver, UnconstrainedProblemGivesMinusHInverseF) {
  std::mt19937 rng(3);
  const int n = 7;
  const MatrixXd H = random_spd(rng, n);
  const VectorXd f = randn(rng, n);
  qp::QpSolver s;
  ASSERT_EQ(s.setup(H, MatrixXd(0, 0)), qp::SetupStatus::kOk);
  s.update_linear_term(f);
  ASSERT_EQ(s.solve(), qp::SolveStatus::kSolved);
  const VectorXd expected = -H.llt().solve(f);
  EXPECT_LE((s.solution() - expected).lpNorm<Eigen::Infinity>(), 1e-10);
  EXPECT_EQ(s.info().iterations, 0);
  EXPECT_EQ(s.info().active_constraints, 0);
  EXPECT_EQ(s.variables(), n);
  EXPECT_EQ(s.constraints(), 0);
}

TEST(QpSolver, EqualitiesAreAlwaysActiveWithMultipliersOfEitherSign) {
  // min ½‖x‖² − x₁ + x₂ with x₁ = 0.5 (bound), x₁ + x₂ + x₃ = 1 (row), duplicated row.
  Problem p;
  p.H = MatrixXd::Identity(3, 3);
  p.f = VectorXd(3);
  p.f << -1.0, 1.0, 0.0;
  p.lb = VectorXd::Constant(3, -kBig);
  p.ub = VectorXd::Constant(3, kBig);
  p.lb[0] = p.ub[0] = 0.5;
  p.A = MatrixXd(2, 3);
  p.A << 1, 1, 1, 1, 1, 1;
  p.lbA = VectorXd::Constant(2, 1.0);
  p.ubA = VectorXd::Constant(2, 1.0);
  qp::QpSolver s;
  ASSERT_EQ(setup(s, p), qp::SetupStatus::kOk);
  ASSERT_EQ(s.solve(), qp::SolveStatus::kSolved);
  // x₁ = 0.5, x₂ + x₃ = 0.5, min ½(x₂² + x₃²) + x₂ → x₂ − x₃ = −1 → x₂ = −0.25, x₃ = 0.75.
  EXPECT_NEAR(s.solution()[0], 0.5, 1e-12);
  EXPECT_NEAR(s.solution()[1], -0.25, 1e-12);
  EXPECT_NEAR(s.solution()[2], 0.75, 1e-12);
  expect_kkt(kkt(p, s.solution(), s.bound_multipliers(), s.constraint_multipliers()), "equalities");
  EXPECT_EQ(s.info().active_constraints, 2);  // the duplicate row is dependent, not added
}

TEST(QpSolver, InfeasibleProblemsAreReported) {
  qp::QpSolver s;
  {  // x ≥ 1 and x ≤ 0 via two rows
    MatrixXd A(2, 1);
    A << 1, 1;
    ASSERT_EQ(s.setup(MatrixXd::Identity(1, 1), A), qp::SetupStatus::kOk);
    s.update_constraint_bounds((VectorXd(2) << 1.0, -kBig).finished(), (VectorXd(2) << kBig, 0.0).finished());
    EXPECT_EQ(s.solve(), qp::SolveStatus::kInfeasible);
    EXPECT_EQ(s.info().status, qp::SolveStatus::kInfeasible);
  }
  {  // 0 ≤ x ≤ 1 but x₁ + x₂ ≥ 3
    MatrixXd A(1, 2);
    A << 1, 1;
    ASSERT_EQ(s.setup(MatrixXd::Identity(2, 2), A), qp::SetupStatus::kOk);
    s.update_bounds(VectorXd::Zero(2), VectorXd::Ones(2));
    s.update_constraint_bounds(VectorXd::Constant(1, 3.0), VectorXd::Constant(1, kBig));
    EXPECT_EQ(s.solve(), qp::SolveStatus::kInfeasible);
    EXPECT_EQ(s.solve(true), qp::SolveStatus::kInfeasible);  // also from its own warm start
  }
  {  // inconsistent dependent equalities x₁ + x₂ = 1, 2x₁ + 2x₂ = 3
    MatrixXd A(2, 2);
    A << 1, 1, 2, 2;
    ASSERT_EQ(s.setup(MatrixXd::Identity(2, 2), A), qp::SetupStatus::kOk);
    const VectorXd b = (VectorXd(2) << 1.0, 3.0).finished();
    s.update_constraint_bounds(b, b);
    EXPECT_EQ(s.solve(false), qp::SolveStatus::kInfeasible);
  }
  {  // x₁ = 1 as a bound, x₁ − x₂ ≤ 0 and x₂ ≤ 0.5 as rows
    MatrixXd A(2, 2);
    A << 1, -1, 0, 1;
    ASSERT_EQ(s.setup(MatrixXd::Identity(2, 2), A), qp::SetupStatus::kOk);
    s.update_bounds((VectorXd(2) << 1.0, -kBig).finished(), (VectorXd(2) << 1.0, kBig).finished());
    s.update_constraint_bounds(VectorXd::Constant(2, -kBig), (VectorXd(2) << 0.0, 0.5).finished());
    EXPECT_EQ(s.solve(false), qp::SolveStatus::kInfeasible);
  }
  // Random feasible problems plus a contradictory pair aᵀx ≥ c + δ, aᵀx ≤ c.
  std::mt19937 rng(11);
  for (int t = 0; t < 50; ++t) {
    const int n = uniform_int(rng, 1, 20);
    const int m = uniform_int(rng, 0, 30);
    Problem p = random_problem(rng, n, m, false);
    const VectorXd a = randn(rng, n);
    const double c = uniform(rng, -1.0, 1.0);
    const double gap = std::pow(10.0, uniform(rng, -5.0, 0.0));
    p.A.conservativeResize(m + 2, n);
    p.A.row(m) = a.transpose();
    p.A.row(m + 1) = a.transpose() * uniform(rng, 0.5, 2.0);
    p.lbA.conservativeResize(m + 2);
    p.ubA.conservativeResize(m + 2);
    p.lbA[m] = c + gap;
    p.ubA[m] = kBig;
    p.lbA[m + 1] = -kBig;
    p.ubA[m + 1] = c * (p.A(m + 1, 0) / a[0]);  // the same half-space boundary, scaled
    qp::QpSolver r;
    qp::SolverSettings settings;
    settings.max_iterations = 1000;
    ASSERT_EQ(setup(r, p, settings), qp::SetupStatus::kOk);
    EXPECT_EQ(r.solve(), qp::SolveStatus::kInfeasible) << t;
  }
}

TEST(QpSolver, BadSetupsAreRejected) {
  qp::QpSolver s;
  EXPECT_EQ(s.solve(), qp::SolveStatus::kNonConvex);  // nothing set up
  MatrixXd indefinite(2, 2);
  indefinite << 1, 0, 0, -1;
  EXPECT_EQ(s.setup(indefinite, MatrixXd(0, 2)), qp::SetupStatus::kNotPositiveDefinite);
  EXPECT_EQ(s.solve(), qp::SolveStatus::kNonConvex);
  const VectorXd v = (VectorXd(3) << 1, 2, 3).finished();
  EXPECT_EQ(s.setup(v * v.transpose(), MatrixXd(0, 3)),
            qp::SetupStatus::kNotPositiveDefinite);  // PSD, rank 1
  EXPECT_EQ(s.solve(), qp::SolveStatus::kNonConvex);
  MatrixXd asymmetric(2, 2);
  asymmetric << 2, 1, 0, 2;
  EXPECT_EQ(s.setup(asymmetric, MatrixXd(0, 2)), qp::SetupStatus::kNotPositiveDefinite);
  EXPECT_EQ(s.setup(MatrixXd::Identity(2, 3), MatrixXd(0, 3)), qp::SetupStatus::kDimensionMismatch);
  EXPECT_EQ(s.setup(MatrixXd::Identity(2, 2), MatrixXd::Ones(4, 3)), qp::SetupStatus::kDimensionMismatch);
  EXPECT_EQ(s.setup(MatrixXd(0, 0), MatrixXd(0, 0)), qp::SetupStatus::kDimensionMismatch);
  EXPECT_EQ(s.solve(), qp::SolveStatus::kNonConvex);
  MatrixXd nan_h = MatrixXd::Identity(2, 2);
  nan_h(0, 1) = nan_h(1, 0) = std::nan("");
  EXPECT_EQ(s.setup(nan_h, MatrixXd(0, 2)), qp::SetupStatus::kNotFinite);
  MatrixXd inf_a = MatrixXd::Ones(1, 2);
  inf_a(0, 0) = kInf;
  EXPECT_EQ(s.setup(MatrixXd::Identity(2, 2), inf_a), qp::SetupStatus::kNotFinite);
  EXPECT_EQ(s.solve(), qp::SolveStatus::kNonConvex);
  EXPECT_STREQ(qp::to_string(qp::SetupStatus::kNotPositiveDefinite), "not positive definite");
  EXPECT_STREQ(qp::to_string(qp::SolveStatus::kInfeasible), "infeasible");
}

TEST(QpSolver, InvalidVectorsAreRejectedAtSolve) {
  qp::QpSolver s;
  MatrixXd A = MatrixXd::Ones(1, 2);
  ASSERT_EQ(s.setup(MatrixXd::Identity(2, 2), A), qp::SetupStatus::kOk);
  EXPECT_EQ(s.solve(), qp::SolveStatus::kSolved);
  s.update_linear_term((VectorXd(2) << 1.0, std::nan("")).finished());
  EXPECT_EQ(s.solve(), qp::SolveStatus::kInvalidInput);
  EXPECT_EQ(s.info().status, qp::SolveStatus::kInvalidInput);
  s.update_linear_term(VectorXd::Ones(3));  // wrong size
  EXPECT_EQ(s.solve(), qp::SolveStatus::kInvalidInput);
  s.update_linear_term(VectorXd::Ones(2));
  EXPECT_EQ(s.solve(), qp::SolveStatus::kSolved);
  s.update_bounds(VectorXd::Constant(2, 1.0), VectorXd::Constant(2, 0.0));  // lb > ub
  EXPECT_EQ(s.solve(), qp::SolveStatus::kInvalidInput);
  s.update_bounds(VectorXd::Constant(2, 1.0 + 1e-12), VectorXd::Constant(2, 1.0));  // within tolerance
  EXPECT_EQ(s.solve(), qp::SolveStatus::kSolved);
  EXPECT_NEAR(s.solution()[0], 1.0, 1e-9);
  s.update_bounds(VectorXd::Constant(2, -kBig), VectorXd::Constant(2, kBig));
  s.update_constraint_bounds(VectorXd::Constant(1, std::nan("")), VectorXd::Constant(1, 1.0));
  EXPECT_EQ(s.solve(), qp::SolveStatus::kInvalidInput);
  s.update_constraint_bounds(VectorXd::Constant(1, 0.5), VectorXd::Constant(1, 1.0));
  EXPECT_EQ(s.solve(), qp::SolveStatus::kSolved);
  s.update_constraint_matrix(MatrixXd::Ones(2, 2));  // wrong size
  EXPECT_EQ(s.solve(), qp::SolveStatus::kInvalidInput);
}

namespace {

// A receding-horizon-like sequence: f and the constraint bounds drift slowly.
struct Drift {
  Problem base;
  VectorXd df, dl, dlA;
  Problem at(int k) const {
    Problem p = base;
    const double s = std::sin(0.05 * k), c = std::cos(0.07 * k);
    p.f = base.f + s * df;
    for (Eigen::Index i = 0; i < p.lb.size(); ++i) {
      if (finite_bound(p.lb[i])) p.lb[i] += 0.02 * c * dl[i];
      if (finite_bound(p.ub[i])) p.ub[i] += 0.02 * c * dl[i];
    }
    for (Eigen::Index r = 0; r < p.lbA.size(); ++r) {
      if (finite_bound(p.lbA[r])) p.lbA[r] += 0.02 * s * dlA[r];
      if (finite_bound(p.ubA[r])) p.ubA[r] += 0.02 * s * dlA[r];
    }
    return p;
  }
};

// An iteration cap no drift step reaches (the solves compared must end kSolved or kInfeasible).
qp::SolverSettings generous_settings() {
  qp::SolverSettings s;
  s.max_iterations = 2000;
  return s;
}

Drift make_drift(std::mt19937& rng, int n, int m) {
  Drift d;
  d.base.H = random_spd(rng, n);
  d.base.A = randn(rng, m, n);
  d.base.f = 5.0 * randn(rng, n);
  d.base.lb = VectorXd::Constant(n, -1.0);
  d.base.ub = VectorXd::Constant(n, 1.0);
  d.base.lbA = VectorXd::Constant(m, -1.0) - VectorXd::NullaryExpr(m, [&] { return uniform(rng, 0.0, 1.0); });
  d.base.ubA = VectorXd::Constant(m, 1.0) + VectorXd::NullaryExpr(m, [&] { return uniform(rng, 0.0, 1.0); });
  d.df = randn(rng, n);
  d.dl = randn(rng, n);
  d.dlA = randn(rng, m);
  return d;
}

}  // namespace

TEST(QpSolver, WarmStartNeedsFewerIterationsOnADriftingSequence) {
  std::mt19937 rng(5);
  const Drift drift = make_drift(rng, 30, 60);
  qp::QpSolver warm, cold;
  ASSERT_EQ(setup(warm, drift.base), qp::SetupStatus::kOk);
  ASSERT_EQ(setup(cold, drift.base), qp::SetupStatus::kOk);
  int warm_total = 0, cold_total = 0, active_total = 0;
  for (int k = 0; k < 50; ++k) {
    const Problem p = drift.at(k);
    for (qp::QpSolver* s : {&warm, &cold}) update_vectors(*s, p);
    ASSERT_EQ(warm.solve(true), qp::SolveStatus::kSolved) << k;
    ASSERT_EQ(cold.solve(false), qp::SolveStatus::kSolved) << k;
    warm_total += warm.info().iterations;
    cold_total += cold.info().iterations;
    active_total += cold.info().active_constraints;
    EXPECT_NEAR(warm.info().objective, cold.info().objective, 1e-9 * (1.0 + std::abs(cold.info().objective)));
    expect_kkt(kkt(p, warm.solution(), warm.bound_multipliers(), warm.constraint_multipliers()),
               "warm " + std::to_string(k));
  }
  std::cout << "[ warm start ] 50 QPs (n=30, m=60), " << active_total / 50.0 << " active on average: iterations warm "
            << warm_total << ", cold " << cold_total << "\n";
  EXPECT_LT(warm_total, cold_total);
}

TEST(QpSolver, LongWarmStartedSequenceStaysAccurate) {
  // Longer than the factor-reuse period, so reused factors are also rebuilt along the way.
  std::mt19937 rng(21);
  const Drift drift = make_drift(rng, 20, 40);
  qp::QpSolver warm, cold;
  ASSERT_EQ(setup(warm, drift.base), qp::SetupStatus::kOk);
  ASSERT_EQ(setup(cold, drift.base), qp::SetupStatus::kOk);
  Worst worst;
  for (int k = 0; k < 200; ++k) {
    const Problem p = drift.at(3 * k);
    for (qp::QpSolver* s : {&warm, &cold}) update_vectors(*s, p);
    ASSERT_EQ(warm.solve(true), qp::SolveStatus::kSolved) << k;
    ASSERT_EQ(cold.solve(false), qp::SolveStatus::kSolved) << k;
    EXPECT_NEAR(warm.info().objective, cold.info().objective, 1e-9 * (1.0 + std::abs(cold.info().objective))) << k;
    const Kkt kw = kkt(p, warm.solution(), warm.bound_multipliers(), warm.constraint_multipliers());
    expect_kkt(kw, "long " + std::to_string(k));
    worst.update(kw);
    EXPECT_LE(warm.info().dual_residual, 1e-9 * (1.0 + p.f.lpNorm<Eigen::Infinity>()));
  }
  std::cout << "[ long warm ] 200 QPs: worst stationarity " << worst.kkt.stationarity << ", primal " << worst.kkt.primal
            << ", complementarity " << worst.kkt.complementarity << "\n";
}

TEST(QpSolver, WarmStartSurvivesBoundsRemovedAndAChangedMatrix) {
  std::mt19937 rng(9);
  for (int t = 0; t < 30; ++t) {
    Problem p = random_problem(rng, uniform_int(rng, 2, 25), uniform_int(rng, 1, 50), t % 2 == 0);
    qp::QpSolver warm, cold;
    qp::SolverSettings settings;
    settings.max_iterations = 1000;
    ASSERT_EQ(setup(warm, p, settings), qp::SetupStatus::kOk);
    ASSERT_EQ(setup(cold, p, settings), qp::SetupStatus::kOk);
    ASSERT_EQ(warm.solve(), qp::SolveStatus::kSolved);
    // Remove every bound that is active (they become infinite), and drift f.
    const VectorXd yx = warm.bound_multipliers(), yA = warm.constraint_multipliers();
    for (Eigen::Index i = 0; i < yx.size(); ++i)
      if (yx[i] != 0.0) {
        p.lb[i] = -kBig;
        p.ub[i] = kInf;
      }
    for (Eigen::Index r = 0; r < yA.size(); ++r)
      if (yA[r] != 0.0 && r % 2 == 0) {
        p.lbA[r] = -kInf;
        p.ubA[r] = kBig;
      }
    p.f += 0.1 * randn(rng, p.f.size());
    for (qp::QpSolver* s : {&warm, &cold}) update_vectors(*s, p);
    ASSERT_EQ(warm.solve(true), qp::SolveStatus::kSolved) << t;
    ASSERT_EQ(cold.solve(false), qp::SolveStatus::kSolved) << t;
    EXPECT_NEAR(warm.info().objective, cold.info().objective, 1e-8 * (1.0 + std::abs(cold.info().objective))) << t;
    expect_kkt(kkt(p, warm.solution(), warm.bound_multipliers(), warm.constraint_multipliers()),
               "removed " + std::to_string(t));
    // A perturbed constraint matrix: the kept working set is refactored.
    p.A += 0.05 * randn(rng, p.A.rows(), p.A.cols());
    warm.update_constraint_matrix(p.A);
    cold.update_constraint_matrix(p.A);
    const qp::SolveStatus ws = warm.solve(true);
    const qp::SolveStatus cs = cold.solve(false);
    ASSERT_EQ(ws, cs) << t;  // both solved or both infeasible (perturbed A may cut x0 off)
    if (cs == qp::SolveStatus::kSolved) {
      EXPECT_NEAR(warm.info().objective, cold.info().objective, 1e-8 * (1.0 + std::abs(cold.info().objective))) << t;
      expect_kkt(kkt(p, warm.solution(), warm.bound_multipliers(), warm.constraint_multipliers()),
                 "new A " + std::to_string(t));
    }
  }
}

// update_constraint_rows (the MPC's leg rows, re-linearized every step) against a solver set up
// from scratch with the whole new A: the same optimum, KKT at the new A; a bad range is refused.
TEST(QpSolver, ARowBlockUpdateSolvesTheProblemWithTheNewRows) {
  std::mt19937 rng(23);
  for (int t = 0; t < 30; ++t) {
    Problem p = random_problem(rng, uniform_int(rng, 2, 40), uniform_int(rng, 4, 120), t % 2 == 0);
    qp::QpSolver warm, fresh;
    qp::SolverSettings settings;
    settings.max_iterations = 2000;
    ASSERT_EQ(setup(warm, p, settings), qp::SetupStatus::kOk);
    ASSERT_EQ(warm.solve(), qp::SolveStatus::kSolved) << t;
    const Eigen::Index m = p.A.rows(), first = uniform_int(rng, 0, static_cast<int>(m) - 1);
    const Eigen::Index count = uniform_int(rng, 1, static_cast<int>(m - first));
    MatrixXd changed = p.A;
    changed.middleRows(first, count) += 0.05 * randn(rng, count, p.A.cols());
    MatrixXd garbage = changed;  // rows outside the block are not read
    if (first > 0) garbage.topRows(first).setConstant(std::numeric_limits<double>::quiet_NaN());
    warm.update_constraint_rows(garbage, first, count);
    p.A = changed;
    ASSERT_EQ(setup(fresh, p, settings), qp::SetupStatus::kOk);
    const qp::SolveStatus ws = warm.solve(true), fs = fresh.solve(false);
    ASSERT_EQ(ws, fs) << t;  // both solved, or both infeasible (the new rows may cut x0 off)
    if (fs != qp::SolveStatus::kSolved) continue;
    EXPECT_NEAR(warm.info().objective, fresh.info().objective, 1e-8 * (1.0 + std::abs(fresh.info().objective))) << t;
    expect_kkt(kkt(p, warm.solution(), warm.bound_multipliers(), warm.constraint_multipliers()),
               "rows " + std::to_string(t));
  }
  qp::QpSolver s;
  ASSERT_EQ(s.setup(MatrixXd::Identity(2, 2), MatrixXd::Ones(3, 2)), qp::SetupStatus::kOk);
  s.update_constraint_rows(MatrixXd::Ones(3, 2), 2, 2);  // beyond the last row
  EXPECT_EQ(s.solve(), qp::SolveStatus::kInvalidInput);
}

// The MPC's pattern: a block of rows replaced before every warm-started solve, rows of the working
// set among them (their factors are taken out and put back with the new normals, the rest kept):
// the same solution as a solver set up from scratch with the whole new A and solved cold, to 1e-9.
TEST(QpSolver, ReplacedActiveRowsGiveTheColdSolutionOfTheNewProblem) {
  std::mt19937 rng(31);
  const Drift drift = make_drift(rng, 30, 60);
  qp::QpSolver warm;
  const qp::SolverSettings settings = generous_settings();
  ASSERT_EQ(setup(warm, drift.base, settings), qp::SetupStatus::kOk);
  MatrixXd a = drift.base.A;
  int replaced_active = 0, kept_active = 0;
  double worst = 0.0;
  for (int k = 0; k < 150; ++k) {
    Problem p = drift.at(k);
    if (k > 0) {
      // A block of 6 rows that holds at least one active row of the last solution, turned slightly
      // (as the body-rate rows turn with the attitude), while other active rows stay as they were.
      const VectorXd& y = warm.constraint_multipliers();
      Eigen::Index first = uniform_int(rng, 0, 54);
      for (Eigen::Index r = 0; r < 60; ++r)
        if (y[(first + r) % 60] != 0.0) {
          first = std::min<Eigen::Index>((first + r) % 60, 54);
          break;
        }
      int active_in = 0, active_out = 0;
      for (Eigen::Index r = 0; r < 60; ++r)
        if (y[r] != 0.0) (r >= first && r < first + 6 ? active_in : active_out)++;
      if (active_in > 0) ++replaced_active;
      if (active_out > 0) ++kept_active;
      a.middleRows(first, 6) += 0.02 * randn(rng, 6, 30);
      warm.update_constraint_rows(a, first, 6);
    }
    p.A = a;
    update_vectors(warm, p);
    qp::QpSolver fresh;
    ASSERT_EQ(setup(fresh, p, settings), qp::SetupStatus::kOk);
    ASSERT_EQ(warm.solve(true), qp::SolveStatus::kSolved) << k;
    ASSERT_EQ(fresh.solve(false), qp::SolveStatus::kSolved) << k;
    const double err = (warm.solution() - fresh.solution()).lpNorm<Eigen::Infinity>() /
                       (1.0 + fresh.solution().lpNorm<Eigen::Infinity>());
    worst = std::max(worst, err);
    EXPECT_LE(err, 1e-9) << k;
    expect_kkt(kkt(p, warm.solution(), warm.bound_multipliers(), warm.constraint_multipliers()),
               "replaced " + std::to_string(k));
  }
  std::cout << "[ replaced rows ] 150 QPs (n=30, m=60): active rows replaced in " << replaced_active
            << ", others kept in " << kept_active << "; worst |x - x_cold| " << worst << "\n";
  EXPECT_GE(replaced_active, 100);  // the path is exercised, with factors kept beside it
  EXPECT_GE(kept_active, 100);
}

// The same after the solves that end early, which the MPC meets too: a solve cut short by the
// iteration cap, a solve that finds the constraints infeasible (the MPC's fallback then relaxes
// them), and a replaced row of the working set that becomes an equality. After each, rows are
// replaced (an active one among them) and the next solve is warm-started: it must give what a
// solver set up from scratch with the new problem gives cold, to 1e-9, and satisfy the KKT
// conditions (or both report the same failure).
TEST(QpSolver, ReplacedRowsAfterASolveCutShortOrInfeasibleGiveTheColdSolution) {
  std::mt19937 rng(41);
  const Drift drift = make_drift(rng, 30, 60);
  qp::QpSolver warm;
  const qp::SolverSettings settings = generous_settings();
  ASSERT_EQ(setup(warm, drift.base, settings), qp::SetupStatus::kOk);
  MatrixXd a = drift.base.A;
  int cut_short = 0, infeasible = 0, equalities = 0, compared = 0;
  for (int k = 0; k < 90; ++k) {
    Problem p = drift.at(k);
    p.A = a;
    update_vectors(warm, p);
    ASSERT_EQ(warm.solve(true), qp::SolveStatus::kSolved) << k;
    // The row of the working set the replacement will hold, and the side it is on.
    const VectorXd y = warm.constraint_multipliers();
    const VectorXd x = warm.solution();
    Eigen::Index active = -1;
    for (Eigen::Index r = 0; r < 60 && active < 0; ++r)
      if (y[(r + 7 * k) % 60] != 0.0) active = (r + 7 * k) % 60;
    const int kind = k % 3;
    if (kind == 0) {
      // Cut short: a problem far along the drift, with its linear term turned, and one iteration.
      Problem q = drift.at(k + 37);
      q.A = a;
      q.f = -q.f;
      update_vectors(warm, q);
      warm.settings().max_iterations = 1;
      const qp::SolveStatus st = warm.solve(true);
      warm.settings().max_iterations = 2000;
      if (st == qp::SolveStatus::kMaxIterations) ++cut_short;
    } else if (kind == 1) {
      // Infeasible: one row asked for more than the box lets it reach (|a·x| ≤ Σ|a| under |x| ≤ 1).
      Problem q = p;
      const Eigen::Index r = (5 * k) % 60;
      q.lbA[r] = q.ubA[r] = 2.0 + a.row(r).cwiseAbs().sum();
      update_vectors(warm, q);
      if (warm.solve(true) == qp::SolveStatus::kInfeasible) ++infeasible;
    }
    // Replace the 6 rows from the active one (or anywhere), turned slightly.
    const Eigen::Index first = active >= 0 ? std::min<Eigen::Index>(active, 54) : uniform_int(rng, 0, 54);
    a.middleRows(first, 6) += 0.02 * randn(rng, 6, 30);
    warm.update_constraint_rows(a, first, 6);
    p.A = a;
    if (kind == 2 && active >= 0) {
      // The active row becomes an equality at the value it has now (a point the box allows).
      p.lbA[active] = p.ubA[active] = a.row(active).dot(x);
      ++equalities;
    }
    update_vectors(warm, p);
    qp::QpSolver fresh;
    ASSERT_EQ(setup(fresh, p, settings), qp::SetupStatus::kOk);
    const qp::SolveStatus ws = warm.solve(true), fs = fresh.solve(false);
    ASSERT_EQ(ws, fs) << k;
    if (fs != qp::SolveStatus::kSolved) continue;
    ++compared;
    EXPECT_LE((warm.solution() - fresh.solution()).lpNorm<Eigen::Infinity>() /
                  (1.0 + fresh.solution().lpNorm<Eigen::Infinity>()),
              1e-9)
        << k;
    expect_kkt(kkt(p, warm.solution(), warm.bound_multipliers(), warm.constraint_multipliers()),
               "after an early end " + std::to_string(k));
  }
  std::cout << "[ early ends ] 90 QPs: cut short " << cut_short << ", infeasible " << infeasible << ", equalities "
            << equalities << ", compared " << compared << "\n";
  EXPECT_GE(cut_short, 20);  // each path is exercised
  EXPECT_GE(infeasible, 25);
  EXPECT_GE(equalities, 25);
  EXPECT_GE(compared, 60);
}

// Rows replaced by a combination of a basis (the MPC's body-rate and leg rows) against the same rows
// written out and set by update_constraint_rows: the same solutions along a sequence to 1e-9; bad
// ids, sizes and ranges are refused.
TEST(QpSolver, RowsSetByABasisSolveAsTheRowsWrittenOut) {
  std::mt19937 rng(37);
  const Drift drift = make_drift(rng, 30, 60);
  qp::SolverSettings settings;
  settings.max_iterations = 2000;
  qp::QpSolver by_basis, by_rows;
  ASSERT_EQ(setup(by_basis, drift.base, settings), qp::SetupStatus::kOk);
  ASSERT_EQ(setup(by_rows, drift.base, settings), qp::SetupStatus::kOk);
  const MatrixXd b0 = randn(rng, 3, 30), b1 = randn(rng, 6, 30);
  ASSERT_EQ(by_basis.add_row_basis(b0), 0);
  ASSERT_EQ(by_basis.add_row_basis(b1), 1);
  MatrixXd a = drift.base.A;
  double worst = 0.0;
  for (int k = 0; k < 100; ++k) {
    // Rows 10–12 are a rotation of b0, rows 40–45 a 6 × 6 mix of b1, both new at every QP.
    const Eigen::Matrix3d r = Eigen::AngleAxisd(0.3 * std::sin(0.1 * k), Eigen::Vector3d::UnitX()).toRotationMatrix() *
                              Eigen::AngleAxisd(0.2 * std::cos(0.13 * k), Eigen::Vector3d::UnitY()).toRotationMatrix();
    const MatrixXd j = MatrixXd::Identity(6, 6) + 0.2 * randn(rng, 6, 6);
    a.middleRows(10, 3) = r * b0;
    a.middleRows(40, 6) = j * b1;
    by_basis.update_constraint_rows(0, r, 10);
    by_basis.update_constraint_rows(1, j, 40);
    by_rows.update_constraint_rows(a, 10, 3);
    by_rows.update_constraint_rows(a, 40, 6);
    Problem p = drift.at(k);
    p.A = a;
    for (qp::QpSolver* s : {&by_basis, &by_rows}) update_vectors(*s, p);
    const qp::SolveStatus sb = by_basis.solve(true), sr = by_rows.solve(true);
    ASSERT_EQ(sb, sr) << k;
    if (sr != qp::SolveStatus::kSolved) continue;
    const double err = (by_basis.solution() - by_rows.solution()).lpNorm<Eigen::Infinity>() /
                       (1.0 + by_rows.solution().lpNorm<Eigen::Infinity>());
    worst = std::max(worst, err);
    EXPECT_LE(err, 1e-9) << k;
    expect_kkt(kkt(p, by_basis.solution(), by_basis.bound_multipliers(), by_basis.constraint_multipliers()),
               "basis " + std::to_string(k));
  }
  std::cout << "[ row basis ] 100 QPs: worst |x_basis - x_rows| " << worst << "\n";

  EXPECT_EQ(by_basis.add_row_basis(MatrixXd::Ones(2, 29)), -1);  // not k × n
  MatrixXd nan_basis = MatrixXd::Ones(2, 30);
  nan_basis(1, 3) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(by_basis.add_row_basis(nan_basis), -1);
  EXPECT_EQ(qp::QpSolver().add_row_basis(b0), -1);  // before setup()
  for (int bad = 0; bad < 4; ++bad) {
    qp::QpSolver s;
    ASSERT_EQ(setup(s, drift.base, settings), qp::SetupStatus::kOk);
    ASSERT_EQ(s.add_row_basis(b0), 0);
    ASSERT_EQ(s.solve(), qp::SolveStatus::kSolved);
    if (bad == 0) s.update_constraint_rows(1, Eigen::Matrix3d::Identity(), 10);      // no such basis
    if (bad == 1) s.update_constraint_rows(0, MatrixXd::Identity(3, 2), 10);         // mix not count × k
    if (bad == 2) s.update_constraint_rows(0, Eigen::Matrix3d::Identity(), 58);      // beyond the last row
    if (bad == 3) s.update_constraint_rows(0, Eigen::Matrix3d::Constant(kInf), 10);  // not finite
    EXPECT_EQ(s.solve(), qp::SolveStatus::kInvalidInput) << bad;
  }
}

// An MPC's shape: dense columns (the moves) and nearly empty trailing ones (slacks, each in two rows
// r_k − s_k ≤ b, r_k + s_k ≥ −b, costed so that they are used), which A·x reads by their nonzeros.
// KKT against A·x computed here, along a sequence with rows replaced (dense ones: the split holds;
// then one with a nonzero in a slack column: the split ends) and a new A (split again).
TEST(QpSolver, SlackColumnsReadByTheirNonzerosGiveTheKktPointOfA) {
  std::mt19937 rng(41);
  const int moves = 24, slacks = 16, n = moves + slacks, m = 20 + 2 * slacks;
  Problem p;
  p.H = MatrixXd::Zero(n, n);
  p.H.topLeftCorner(moves, moves) = random_spd(rng, moves);
  p.H.bottomRightCorner(slacks, slacks) = 2.0 * MatrixXd::Identity(slacks, slacks);
  p.A = MatrixXd::Zero(m, n);
  p.A.leftCols(moves) = randn(rng, m, moves);
  p.lbA = VectorXd::Constant(m, -kBig);
  p.ubA = VectorXd::Constant(m, kBig);
  p.lbA.head(20).setConstant(-1.0);
  p.ubA.head(20).setConstant(1.0);
  for (int k = 0; k < slacks; ++k) {
    const int row = 20 + 2 * k;
    p.A(row, moves + k) = -1.0;     // r − s ≤ 0.1
    p.A(row + 1, moves + k) = 1.0;  // r + s ≥ −0.1 (the same r)
    p.A.row(row + 1).head(moves) = p.A.row(row).head(moves);
    p.ubA[row] = 0.1;
    p.lbA[row + 1] = -0.1;
  }
  p.lb = VectorXd::Constant(n, -kBig);
  p.ub = VectorXd::Constant(n, kBig);
  p.lb.tail(slacks).setZero();
  p.f = VectorXd::Zero(n);
  p.f.tail(slacks).setConstant(0.5);
  qp::SolverSettings settings;
  settings.max_iterations = 2000;
  qp::QpSolver s;
  ASSERT_EQ(setup(s, p, settings), qp::SetupStatus::kOk);
  int slack_used = 0;
  for (int k = 0; k < 60; ++k) {
    p.f.head(moves) = 20.0 * randn(rng, moves);
    if (k > 0 && k % 3 == 0) {  // a dense row replaced: the split holds
      p.A.row(5).head(moves) = randn(rng, 1, moves);
      s.update_constraint_rows(p.A, 5, 1);
    }
    if (k == 30) {  // a nonzero into a slack column: the split ends
      p.A(7, moves + 3) = 0.5;
      s.update_constraint_rows(p.A, 7, 1);
    }
    if (k == 45) {  // a new A with it gone again: split again
      p.A(7, moves + 3) = 0.0;
      s.update_constraint_matrix(p.A);
    }
    update_vectors(s, p);
    ASSERT_EQ(s.solve(true), qp::SolveStatus::kSolved) << k;
    const VectorXd& x = s.solution();
    for (int j = 0; j < slacks; ++j) slack_used += x[moves + j] > 1e-6 ? 1 : 0;
    expect_kkt(kkt(p, x, s.bound_multipliers(), s.constraint_multipliers()), "slacks " + std::to_string(k));
    qp::QpSolver cold;
    ASSERT_EQ(setup(cold, p, settings), qp::SetupStatus::kOk);
    ASSERT_EQ(cold.solve(false), qp::SolveStatus::kSolved) << k;
    EXPECT_LE((x - cold.solution()).lpNorm<Eigen::Infinity>(), 1e-9 * (1.0 + x.lpNorm<Eigen::Infinity>())) << k;
  }
  EXPECT_GE(slack_used, 60);  // the slacks' columns matter to the solutions
}

TEST(QpSolver, IterationCapIsRespected) {
  // min ½‖x‖² with x ≥ 1 componentwise: from x = 0 every bound has to be added.
  qp::QpSolver s;
  qp::SolverSettings settings;
  settings.max_iterations = 1;
  ASSERT_EQ(s.setup(MatrixXd::Identity(3, 3), MatrixXd(0, 3), settings), qp::SetupStatus::kOk);
  s.update_bounds(VectorXd::Ones(3), VectorXd::Constant(3, kBig));
  EXPECT_EQ(s.solve(false), qp::SolveStatus::kMaxIterations);
  EXPECT_EQ(s.info().iterations, 1);
  EXPECT_EQ(s.info().status, qp::SolveStatus::kMaxIterations);
  s.settings().max_iterations = 10;
  EXPECT_EQ(s.solve(false), qp::SolveStatus::kSolved);
  EXPECT_EQ(s.info().iterations, 3);
  EXPECT_LE((s.solution() - VectorXd::Ones(3)).norm(), 1e-12);
  EXPECT_EQ(s.solve(true), qp::SolveStatus::kSolved);  // the warm start is already optimal
  EXPECT_EQ(s.info().iterations, 0);
  EXPECT_EQ(s.info().active_constraints, 3);
}

TEST(QpSolver, TimeLimitIsRespected) {
  std::mt19937 rng(13);
  const Problem p = random_problem(rng, 30, 60, true);
  qp::QpSolver s;
  qp::SolverSettings settings;
  settings.time_limit_s = 1e-12;
  ASSERT_EQ(setup(s, p, settings), qp::SetupStatus::kOk);
  EXPECT_EQ(s.solve(false), qp::SolveStatus::kTimeLimit);
  s.settings().time_limit_s = 10.0;
  s.settings().max_iterations = 1000;
  EXPECT_EQ(s.solve(false), qp::SolveStatus::kSolved);
  EXPECT_GT(s.info().solve_time_s, 0.0);
}

TEST(QpSolver, SolveAndUpdatesDoNotAllocate) {
  std::mt19937 rng(17);
  for (const auto& [n, m] : {std::pair<int, int>{40, 80}, std::pair<int, int>{150, 600}}) {
    const Drift drift = make_drift(rng, n, m);
    const Problem p1 = drift.at(0), p2 = drift.at(10);
    const MatrixXd A2 = p1.A + 0.01 * randn(rng, m, n);
    qp::QpSolver s;
    qp::SolverSettings settings;
    settings.max_iterations = 2000;
    settings.time_limit_s = 10.0;  // exercise the clock too
    ASSERT_EQ(setup(s, p1, settings), qp::SetupStatus::kOk);
    ASSERT_EQ(s.add_row_basis(A2.middleRows(m / 2, 3)), 0);
    const Eigen::Matrix3d basis_mix = Eigen::Matrix3d::Identity();
    qp::SolveStatus st[6];
    std::size_t allocations;
    {
      otolith::testing::AllocationGuard guard;
      st[0] = s.solve(false);
      update_vectors(s, p2);
      st[1] = s.solve(true);
      s.update_constraint_matrix(A2);
      st[2] = s.solve(true);                       // refactors the kept working set
      st[3] = s.solve(true);                       // reuses the factors
      s.update_constraint_rows(A2, m / 4, m / 2);  // the same rows again: a block update
      s.reset_warm_start();
      st[4] = s.solve(true);
      s.update_constraint_rows(0, basis_mix, m / 2);  // rows by a basis
      st[5] = s.solve(true);
      allocations = guard.count();
    }
    EXPECT_EQ(allocations, 0u) << "n=" << n;
    for (const qp::SolveStatus x : st) EXPECT_EQ(x, qp::SolveStatus::kSolved) << "n=" << n;
    Problem p = p2;
    p.A = A2;
    expect_kkt(kkt(p, s.solution(), s.bound_multipliers(), s.constraint_multipliers()), "alloc");
  }
}

TEST(QpSolver, MoveKeepsTheSolver) {
  qp::QpSolver s;
  ASSERT_EQ(s.setup(MatrixXd::Identity(2, 2), MatrixXd::Ones(1, 2)), qp::SetupStatus::kOk);
  s.update_constraint_bounds(VectorXd::Constant(1, 1.0), VectorXd::Constant(1, kBig));
  qp::QpSolver t = std::move(s);
  ASSERT_EQ(t.solve(), qp::SolveStatus::kSolved);
  EXPECT_NEAR(t.solution()[0], 0.5, 1e-12);
  EXPECT_NEAR(t.constraint_multipliers()[0], -0.5, 1e-12);  // active lower side: negative
}

// Goldfarb–Idnani dual active-set QP solver (see qp_solver.hpp).
//
// Formulation. With H = LLᵀ and the change of variables v = Lᵀx the problem becomes a
// least-distance problem: minimize ½‖v‖² + (L⁻¹f)ᵀv subject to wᵀv ≥ b for every one-sided
// constraint, where the "scaled normal" of a constraint nᵀx ≥ b is w = L⁻¹n. A two-sided row lbA ≤
// aᵀx ≤ ubA gives the one-sided constraints aᵀx ≥ lbA (side +1, normal a) and −aᵀx ≥ −ubA (side −1,
// normal −a); a variable bound is the row e_i, whose scaled normal is column i of L⁻¹ (zero above
// row i), so it never needs a dense row of A. The scaled normals of A's rows, W = L⁻¹Aᵀ, are
// computed in setup() and in update_constraint_matrix().
//
// Factors. GI keeps J = L⁻ᵀQ and R with [N_active] = L·Q·[R; 0]. In the scaled space J is just Q,
// and only its first q columns Q₁ (an orthonormal basis of the active scaled normals, W_A = Q₁R)
// are stored: the primal step direction z = J₂J₂ᵀn is L⁻ᵀ applied to the projection w₂ = (I −
// Q₁Q₁ᵀ)w of the new scaled normal, computed by classical Gram–Schmidt with one
// re-orthogonalization pass when cancellation is large (the DGKS criterion), so J₂ never has to be
// formed or rotated. Adding a constraint appends w₂/‖w₂‖ to Q₁ and (Q₁ᵀw, ‖w₂‖) to R: O(nq).
// Dropping one deletes its column of R and restores the triangle with Givens rotations applied to
// the rows of R and the columns of Q₁: O(n(q − l)).
//
// Iteration (Goldfarb & Idnani 1983, step 2): for the most violated one-sided constraint p (the
// violation is measured in the H⁻¹-norm of its normal, i.e. divided by ‖w_p‖) compute the primal
// step z, the dual step r = R⁻¹Q₁ᵀw_p, the partial step t₁ = min u_j/r_j over the active
// inequalities with r_j > 0 and the full step t₂ = −s_p/‖w₂‖². No finite step → the constraints
// are inconsistent (kInfeasible). w₂ = 0 (p depends linearly on the active set) → a pure dual step
// that drops the blocking constraint. Otherwise x += t·z, s += t·Az, u += t·(−r, 1) with
// t = min(t₁, t₂), and p is added (t = t₂) or the blocking constraint dropped (t = t₁).
// Equalities (lb == ub) are put into the working set first and never dropped; their multipliers
// have no sign restriction. Linearly dependent constraints are never added (‖w₂‖ ≤ 1e-10·‖w‖); a
// consistent dependent constraint is then satisfied automatically, an inconsistent one produces
// the infeasible exit. The dual method needs no constraint qualification on the solution: it keeps
// a linearly independent working set even when more than n constraints are active.
//
// Warm start. The working set of the previous solve is kept with its factors. On solve(true) the
// factors are reused when A has not changed but for rows replaced by update_constraint_rows()
// (entries whose bound became infinite are deleted from them, entries on a replaced row deleted and
// added again at the end with their new normals, new equalities added); after
// update_constraint_matrix() they are rebuilt by adding the equalities and then the previous working
// set in order, skipping any that became dependent. (The MPC replaces its body-rate and leg rows at
// every step; rebuilding the factors of a working set of q entries costs O(nq²), the replaced rows
// that are active O(nq) each.) Then the equality-
// constrained minimizer of that working set and its multipliers are computed (two triangular
// solves), inequalities with negative multipliers are dropped one at a time (most negative first),
// and the normal iterations continue from this dual-feasible point. Reused factors are rebuilt
// after kMaxFactorReuse solves to keep Q₁ orthonormal to machine precision.
//
// A·x. A's columns may split into dense leading ones and nearly empty trailing ones (an MPC's
// false-cue slacks, each in two rows, none reached by a row basis): the slacks' Ax products then
// read A's dense part and the trailing nonzeros (CSC), not the trailing columns' zeros. The split is
// found in setup(), add_row_basis() and update_constraint_matrix(); a row update that puts a nonzero
// into a trailing column ends it (dense again) until then.
//
// No allocation after setup() but in add_row_basis(): every matrix and vector has its maximal size
// there, and solve() and
// the update_* calls only use fixed-size blocks of them and matrix–vector products into
// preallocated storage.
#include "controllers/qp/qp_solver.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <vector>

namespace otolith::qp {
namespace {

using Index = Eigen::Index;
using Clock = std::chrono::steady_clock;

constexpr double kInf = std::numeric_limits<double>::infinity();
/// A constraint whose scaled normal keeps less than this fraction of its norm after projection on
/// the complement of the active normals is linearly dependent on them.
constexpr double kDependenceTolerance = 1e-10;
/// Gram–Schmidt re-orthogonalizes when the projection keeps less than this fraction (DGKS).
constexpr double kReorthogonalize = 0.7071067811865476;
/// Reused factors are rebuilt from scratch after this many consecutive warm starts.
constexpr int kMaxFactorReuse = 64;
/// The slacks Ax are updated incrementally (Ax += t·Az); before declaring optimality they are
/// recomputed from x if more than this many updates have accumulated since the last exact product.
constexpr int kMaxIncrementalUpdates = 16;

/// Solves U·y = b in place (U upper triangular, column-major): column-oriented back substitution,
/// each step an axpy on a contiguous column (vectorized, no blocking overhead for small sizes).
template <typename Mat, typename Vec>
void solve_upper(const Mat& U, Vec&& y) {
  for (Index i = U.cols() - 1; i >= 0; --i) {
    y[i] /= U(i, i);
    if (i > 0) y.head(i) -= y[i] * U.col(i).head(i);
  }
}

/// Solves Uᵀ·y = b in place (U upper triangular, column-major): forward substitution by dot
/// products with contiguous columns.
template <typename Mat, typename Vec>
void solve_upper_transposed(const Mat& U, Vec&& y) {
  for (Index i = 0; i < U.cols(); ++i) {
    if (i > 0) y[i] -= U.col(i).head(i).dot(y.head(i));
    y[i] /= U(i, i);
  }
}

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

}  // namespace

const char* to_string(SetupStatus status) {
  switch (status) {
    case SetupStatus::kOk:
      return "ok";
    case SetupStatus::kDimensionMismatch:
      return "dimension mismatch";
    case SetupStatus::kNotPositiveDefinite:
      return "not positive definite";
    case SetupStatus::kNotFinite:
      return "not finite";
  }
  return "unknown";
}

const char* to_string(SolveStatus status) {
  switch (status) {
    case SolveStatus::kSolved:
      return "solved";
    case SolveStatus::kMaxIterations:
      return "max iterations";
    case SolveStatus::kTimeLimit:
      return "time limit";
    case SolveStatus::kInfeasible:
      return "infeasible";
    case SolveStatus::kNonConvex:
      return "non-convex";
    case SolveStatus::kInvalidInput:
      return "invalid input";
  }
  return "unknown";
}

struct QpSolver::Workspace {
  // ---- problem -------------------------------------------------------------------------------
  Index n = 0;
  Index m = 0;
  SolverSettings settings;
  bool ready = false;  // setup() succeeded
  bool bad_f = false, bad_bounds = false, bad_constraint_bounds = false, bad_matrix = false;

  Eigen::MatrixXd H;          // n×n, symmetrized
  Eigen::MatrixXd L;          // n×n, H = LLᵀ (lower triangle)
  Eigen::MatrixXd Linv;       // n×n, L⁻¹ (lower triangular): column i is the scaled normal of x_i
  Eigen::MatrixXd At;         // n×m, Aᵀ: column r is row r of A
  Eigen::MatrixXd W;          // n×m, L⁻¹Aᵀ: column r is the scaled normal of row r
  Eigen::VectorXd wnorm;      // n+m, ‖scaled normal‖
  Eigen::VectorXd inv_wnorm;  // n+m, 1/‖scaled normal‖ (1 for a zero row)
  Eigen::VectorXd f, lb, ub, lbA, ubA;
  struct RowBasis {
    Eigen::MatrixXd bt;  // n×k: the basis' rows as columns
    Eigen::MatrixXd w;   // n×k: their scaled normals L⁻¹Bᵀ
  };
  std::vector<RowBasis> bases;  // add_row_basis()
  // A·v over A's dense leading columns and the nonzeros of its sparse trailing ones (an MPC's slacks:
  // each in a row or two). dense_cols == n: all dense. Found in setup(), add_row_basis() and
  // update_constraint_matrix();
  // a row update that puts a nonzero into the trailing columns (or takes one out) ends it until then.
  Index dense_cols = 0;
  Index min_dense_cols = 0;       // every row basis' nonzero columns lie before it
  std::vector<Index> tail_start;  // n − dense_cols + 1: column j's entries are [tail_start[j − dense_cols], …)
  std::vector<Index> tail_row;    // capacity: the trailing nonzeros found in setup()
  std::vector<double> tail_value;
  std::vector<unsigned char> row_in_tail;  // m: the row has a nonzero in the trailing columns

  // Per one-sided-constraint data for the current solve, index c: c < n bound on x_c, else row c−n.
  Eigen::VectorXd lo, up;            // n+m, absent → ∓inf, equality → both the midpoint
  std::vector<unsigned char> is_eq;  // n+m
  std::vector<signed char> state;    // n+m: 0 inactive, +1 lower side active, −1 upper side
  Index num_eq = 0;                  // equalities among them
  double eq_excess = 0.0;            // largest (lb − ub)/2 of an equality with lb > ub

  // ---- working set: W_A = Q₁R, multipliers u ≥ 0 (free for equalities) -------------------------
  Index q = 0;
  Eigen::MatrixXd Q;  // n×n, first q columns used
  Eigen::MatrixXd R;  // n×n, upper triangular q×q block used
  Eigen::VectorXd u;  // n
  std::vector<Index> act;
  std::vector<signed char> side;
  std::vector<unsigned char> act_eq;
  std::vector<Index> prev;
  std::vector<signed char> prev_side;
  bool factors_valid = false;  // Q, R describe act[0..q) with the current A, but for the changed rows
  int reuse_count = 0;
  // Rows of A replaced by update_constraint_rows() since Q, R were last brought up to date: a working-
  // set entry on one of them is taken out of the factors and put back with its new normal.
  std::vector<unsigned char> row_changed;  // m
  bool rows_changed = false;

  // ---- iterate and scratch ---------------------------------------------------------------------
  Eigen::VectorXd x, Ax, v0, v;
  Eigen::VectorXd wp, d, w2, r, z, tn;
  int iterations = 0;
  int incremental_updates = 0;  // Ax += t·Az since Ax was last computed from x

  // ---- results ---------------------------------------------------------------------------------
  Eigen::VectorXd yx, yA;
  SolveInfo info;

  void allocate(Index nn, Index mm) {
    n = nn;
    m = mm;
    L.resize(n, n);
    Linv.resize(n, n);
    At.resize(n, m);
    W.resize(n, m);
    wnorm.resize(n + m);
    inv_wnorm.resize(n + m);
    f = Eigen::VectorXd::Zero(n);
    lb = Eigen::VectorXd::Constant(n, -kInf);
    ub = Eigen::VectorXd::Constant(n, kInf);
    lbA = Eigen::VectorXd::Constant(m, -kInf);
    ubA = Eigen::VectorXd::Constant(m, kInf);
    lo.resize(n + m);
    up.resize(n + m);
    is_eq.assign(static_cast<std::size_t>(n + m), 0);
    state.assign(static_cast<std::size_t>(n + m), 0);
    q = 0;
    Q = Eigen::MatrixXd::Zero(n, n);
    R = Eigen::MatrixXd::Zero(n, n);
    u = Eigen::VectorXd::Zero(n);
    act.assign(static_cast<std::size_t>(n), 0);
    side.assign(static_cast<std::size_t>(n), 0);
    act_eq.assign(static_cast<std::size_t>(n), 0);
    prev.assign(static_cast<std::size_t>(n), 0);
    prev_side.assign(static_cast<std::size_t>(n), 0);
    factors_valid = false;
    reuse_count = 0;
    row_changed.assign(static_cast<std::size_t>(m), 0);
    rows_changed = false;
    bases.clear();
    dense_cols = n;
    min_dense_cols = 0;
    row_in_tail.assign(static_cast<std::size_t>(m), 0);
    x = Eigen::VectorXd::Zero(n);
    Ax = Eigen::VectorXd::Zero(m);
    v0 = Eigen::VectorXd::Zero(n);
    v = Eigen::VectorXd::Zero(n);
    wp = Eigen::VectorXd::Zero(n);
    d = Eigen::VectorXd::Zero(n);
    w2 = Eigen::VectorXd::Zero(n);
    r = Eigen::VectorXd::Zero(n);
    z = Eigen::VectorXd::Zero(n);
    tn = Eigen::VectorXd::Zero(n);
    yx = Eigen::VectorXd::Zero(n);
    yA = Eigen::VectorXd::Zero(m);
    info = SolveInfo{};
    bad_f = bad_bounds = bad_constraint_bounds = bad_matrix = false;
  }

  /// Recomputes the scaled normals of A's rows from At (no allocation).
  void scale_rows() {
    for (Index row = 0; row < m; ++row) {
      W.col(row).noalias() = Linv.triangularView<Eigen::Lower>() * At.col(row);
      const double nrm = W.col(row).norm();
      wnorm[n + row] = nrm;
      inv_wnorm[n + row] = nrm > 0.0 ? 1.0 / nrm : 1.0;
    }
  }

  /// The same for rows [first, first + count), as triangular matrix products over blocks of
  /// kRowBlock columns (a block's packing fits Eigen's stack buffers: no allocation).
  void scale_rows(Index first, Index count) {
    constexpr Index kRowBlock = 24;
    for (Index b = first; b < first + count; b += kRowBlock) {
      const Index k = std::min(kRowBlock, first + count - b);
      W.middleCols(b, k).noalias() = Linv.triangularView<Eigen::Lower>() * At.middleCols(b, k);
    }
    for (Index row = first; row < first + count; ++row) {
      const double nrm = W.col(row).norm();
      wnorm[n + row] = nrm;
      inv_wnorm[n + row] = nrm > 0.0 ? 1.0 / nrm : 1.0;
    }
  }

  double value(Index c) const { return c < n ? x[c] : Ax[c - n]; }

  /// Splits A's columns into dense leading ones and nearly empty trailing ones (at most
  /// kTailDensity of their entries nonzero: an MPC's slacks, each in a row or two), when the trailing
  /// ones are at least an eighth of the columns, and none is reached by a row basis (its rows
  /// would end the split at their first update). With `allocate` (setup) the trailing entries'
  /// storage is sized for what is found; later (a new A) a split needing more than that storage is
  /// not made. No allocation without `allocate`.
  void split_columns(bool allocate) {
    constexpr double kTailDensity = 0.05;
    dense_cols = n;
    std::fill(row_in_tail.begin(), row_in_tail.end(), static_cast<unsigned char>(0));
    if (m == 0) return;
    Index best = n, nnz = 0, best_nnz = 0;
    for (Index j = n - 1; j >= min_dense_cols; --j) {
      for (Index r = 0; r < m; ++r) nnz += At(j, r) != 0.0 ? 1 : 0;
      if (static_cast<double>(nnz) > kTailDensity * static_cast<double>(m) * static_cast<double>(n - j)) break;
      best = j;
      best_nnz = nnz;
    }
    if (8 * (n - best) < n) return;
    if (allocate) {
      tail_start.assign(static_cast<std::size_t>(n - best + 1), 0);
      tail_row.assign(static_cast<std::size_t>(best_nnz), 0);
      tail_value.assign(static_cast<std::size_t>(best_nnz), 0.0);
    } else if (static_cast<std::size_t>(best_nnz) > tail_row.size() ||
               static_cast<std::size_t>(n - best + 1) > tail_start.size()) {
      return;
    }
    Index k = 0;
    for (Index j = best; j < n; ++j) {
      tail_start[static_cast<std::size_t>(j - best)] = k;
      for (Index r = 0; r < m; ++r) {
        if (At(j, r) == 0.0) continue;
        tail_row[static_cast<std::size_t>(k)] = r;
        tail_value[static_cast<std::size_t>(k)] = At(j, r);
        row_in_tail[static_cast<std::size_t>(r)] = 1;
        ++k;
      }
    }
    tail_start[static_cast<std::size_t>(n - best)] = k;
    dense_cols = best;
  }

  /// After rows [first, first + count) of At were replaced: the split holds if they have no
  /// trailing nonzero, now or before; else A·v goes dense until the next split.
  void check_split(Index first, Index count) {
    if (dense_cols == n) return;
    for (Index r = first; r < first + count; ++r)
      if (row_in_tail[static_cast<std::size_t>(r)] || !At.col(r).tail(n - dense_cols).isZero(0.0)) {
        dense_cols = n;
        return;
      }
  }

  /// out = A·v (accumulate false) or out += scale·A·v (accumulate true), over the split.
  void multiply_a(const Eigen::VectorXd& v, double scale, bool accumulate, Eigen::VectorXd& out) const {
    const Index nd = dense_cols;
    if (accumulate) {
      out.noalias() += scale * (At.topRows(nd).transpose() * v.head(nd));
    } else {
      out.noalias() = At.topRows(nd).transpose() * v.head(nd);
    }
    if (nd == n) return;
    const double s = accumulate ? scale : 1.0;
    for (Index j = nd; j < n; ++j) {
      const double vj = s * v[j];
      if (vj == 0.0) continue;
      for (Index k = tail_start[static_cast<std::size_t>(j - nd)]; k < tail_start[static_cast<std::size_t>(j - nd + 1)];
           ++k)
        out[tail_row[static_cast<std::size_t>(k)]] += tail_value[static_cast<std::size_t>(k)] * vj;
    }
  }

  /// Fills lo, up, is_eq from the bound vectors; false on NaN or lb > ub beyond the tolerance.
  bool prepare_bounds() {
    num_eq = 0;
    eq_excess = 0.0;
    return prepare_range(lb, ub, 0) && prepare_range(lbA, ubA, n);
  }

  bool prepare_range(const Eigen::VectorXd& lower, const Eigen::VectorXd& upper, Index offset) {
    const double big = settings.infinity;
    const double tol = settings.feasibility_tolerance;
    for (Index i = 0; i < lower.size(); ++i) {
      const Index c = offset + i;
      const double l = lower[i];
      const double h = upper[i];
      if (std::isnan(l) || std::isnan(h)) return false;
      const bool has_l = std::abs(l) < big;
      const bool has_h = std::abs(h) < big;
      lo[c] = has_l ? l : -kInf;
      up[c] = has_h ? h : kInf;
      is_eq[c] = 0;
      if (has_l && has_h && l >= h) {
        if (l > h + tol) return false;
        const double mid = 0.5 * (l + h);
        lo[c] = mid;
        up[c] = mid;
        is_eq[c] = 1;
        ++num_eq;
        eq_excess = std::max(eq_excess, 0.5 * (l - h));  // lb above ub within the tolerance
      }
    }
    return true;
  }

  /// Loads the scaled normal of constraint c with its side into wp, and computes d = Q₁ᵀwp and
  /// w₂ = wp − Q₁d (re-orthogonalized once if needed). Returns ‖w₂‖.
  double project(Index c, signed char sgn) {
    const double s = sgn;
    Index start = 0;
    if (c < n) {
      start = c;  // column c of L⁻¹ is zero above row c
      wp.head(c).setZero();
      wp.tail(n - c) = s * Linv.col(c).tail(n - c);
    } else {
      wp = s * W.col(c - n);
    }
    w2 = wp;
    if (q == 0) return w2.norm();
    const auto Q1 = Q.leftCols(q);
    d.head(q).noalias() = Q.block(start, 0, n - start, q).transpose() * wp.tail(n - start);
    w2.noalias() -= Q1 * d.head(q);
    double nrm = w2.norm();
    if (nrm < kReorthogonalize * wnorm[c]) {
      r.head(q).noalias() = Q1.transpose() * w2;  // r is free here: scratch
      w2.noalias() -= Q1 * r.head(q);
      d.head(q) += r.head(q);
      nrm = w2.norm();
    }
    return nrm;
  }

  bool dependent(Index c, double nrm) const { return !(nrm > kDependenceTolerance * wnorm[c]); }

  /// Appends constraint c with the w₂, d of the last project() call.
  void add_active(Index c, signed char sgn, double nrm, double multiplier) {
    Q.col(q) = w2 * (1.0 / nrm);
    R.col(q).head(q) = d.head(q);
    R(q, q) = nrm;
    act[q] = c;
    side[q] = sgn;
    act_eq[q] = is_eq[c];
    u[q] = multiplier;
    state[c] = sgn;
    ++q;
  }

  /// Removes working-set entry l; Givens rotations restore R's triangle and rotate Q₁'s columns.
  void delete_active(Index l) {
    const Index qq = q;
    state[act[l]] = 0;
    for (Index j = l; j + 1 < qq; ++j) {
      act[j] = act[j + 1];
      side[j] = side[j + 1];
      act_eq[j] = act_eq[j + 1];
      u[j] = u[j + 1];
      R.col(j).head(j + 2) = R.col(j + 1).head(j + 2);
    }
    for (Index j = l; j + 1 < qq; ++j) {
      const double a = R(j, j);
      const double b = R(j + 1, j);
      const double h = std::sqrt(a * a + b * b);
      if (h == 0.0) continue;
      const double c = a / h;
      const double s = b / h;
      R(j, j) = h;
      R(j + 1, j) = 0.0;
      for (Index k = j + 1; k + 1 < qq; ++k) {
        const double r1 = R(j, k);
        const double r2 = R(j + 1, k);
        R(j, k) = c * r1 + s * r2;
        R(j + 1, k) = c * r2 - s * r1;
      }
      auto q1 = Q.col(j);
      auto q2 = Q.col(j + 1);
      if (j + 2 < qq) {
        z = c * q1 + s * q2;  // z is free here: scratch
        q2 = c * q2 - s * q1;
        q1 = z;
      } else {  // the last column leaves the basis: only the kept one is needed
        q1 = c * q1 + s * q2;
      }
    }
    --q;
  }

  void clear_working_set() {
    for (Index j = 0; j < q; ++j) state[act[j]] = 0;
    q = 0;
  }

  /// Adds every equality not yet in the working set (dependent ones are skipped).
  void add_equalities() {
    if (num_eq == 0) return;
    for (Index c = 0; c < n + m; ++c) {
      if (!is_eq[c] || state[c] != 0) continue;
      const double nrm = project(c, 1);
      if (!dependent(c, nrm)) add_active(c, 1, nrm, 0.0);
    }
  }

  bool entry_valid(Index j) const {
    const Index c = act[j];
    return side[j] > 0 ? lo[c] > -kInf : up[c] < kInf;
  }

  /// Builds the initial working set: empty (cold) or the previous one (warm).
  void start_working_set(bool warm) {
    if (!warm) {
      clear_working_set();
      reuse_count = 0;
    } else if (factors_valid && reuse_count < kMaxFactorReuse) {
      ++reuse_count;
      // Entries on a changed row leave the factors (kept in prev, in working-set order) and come back
      // at the end with their new normals, as the rebuild below would add them.
      Index changed = 0;
      for (Index j = q - 1; j >= 0; --j) {
        const Index c = act[j];
        if (!entry_valid(j)) {
          delete_active(j);
        } else if (rows_changed && c >= n && row_changed[static_cast<std::size_t>(c - n)]) {
          prev[changed] = c;
          prev_side[changed] = side[j];
          ++changed;
          delete_active(j);
        } else {
          act_eq[j] = is_eq[c];
        }
      }
      for (Index k = changed - 1; k >= 0; --k) {
        const Index c = prev[k];
        if (state[c] != 0 || is_eq[c]) continue;  // an equality is added below with the others
        const double nrm = project(c, prev_side[k]);
        if (!dependent(c, nrm)) add_active(c, prev_side[k], nrm, 0.0);
      }
    } else {
      const Index old_q = q;
      for (Index j = 0; j < old_q; ++j) {
        prev[j] = act[j];
        prev_side[j] = side[j];
      }
      clear_working_set();
      reuse_count = 0;
      add_equalities();
      for (Index k = 0; k < old_q; ++k) {
        const Index c = prev[k];
        const signed char s = prev_side[k];
        if (state[c] != 0) continue;
        if (s > 0 ? lo[c] == -kInf : up[c] == kInf) continue;
        const double nrm = project(c, s);
        if (!dependent(c, nrm)) add_active(c, s, nrm, 0.0);
      }
    }
    add_equalities();
    factors_valid = true;
    if (rows_changed) {
      std::fill(row_changed.begin(), row_changed.end(), static_cast<unsigned char>(0));
      rows_changed = false;
    }

    // The minimizer on the working set (as equalities) and its multipliers; drop inequalities with
    // negative multipliers, most negative first, until the pair is dual feasible.
    for (;;) {
      solve_working_set();
      Index worst = -1;
      double most_negative = 0.0;
      for (Index j = 0; j < q; ++j) {
        if (!act_eq[j] && u[j] < most_negative) {
          most_negative = u[j];
          worst = j;
        }
      }
      if (worst < 0) break;
      delete_active(worst);
      ++iterations;
    }
    if (q > 0) {
      v = v0;
      v.noalias() += Q.leftCols(q) * tn.head(q);
    } else {
      v = v0;
    }
    x.noalias() = Linv.transpose().triangularView<Eigen::Upper>() * v;
    multiply_a(x, 1.0, false, Ax);
    incremental_updates = 0;
  }

  /// tn.head(q) = y = R⁻ᵀb_A − Q₁ᵀv₀ (so v = v₀ + Q₁y satisfies W_Aᵀv = b_A) and u = R⁻¹y.
  void solve_working_set() {
    if (q == 0) return;
    for (Index j = 0; j < q; ++j) {
      const Index c = act[j];
      tn[j] = side[j] > 0 ? lo[c] : -up[c];
    }
    const auto Rq = R.topLeftCorner(q, q);
    solve_upper_transposed(Rq, tn.head(q));
    d.head(q).noalias() = Q.leftCols(q).transpose() * v0;
    tn.head(q) -= d.head(q);
    u.head(q) = tn.head(q);
    solve_upper(Rq, u.head(q));
  }

  /// The most violated one-sided constraint outside the working set (violation / ‖w‖), or −1.
  Index most_violated(signed char& sgn) const {
    const double tol = settings.feasibility_tolerance;
    Index p = -1;
    double best = 0.0;
    for (Index i = 0; i < n; ++i) {
      const double vi = x[i];
      const double viol = std::max(lo[i] - vi, vi - up[i]);
      const double score = state[i] == 0 && viol > tol ? viol * inv_wnorm[i] : 0.0;
      if (score > best) {
        best = score;
        p = i;
      }
    }
    for (Index row = 0; row < m; ++row) {
      const Index c = n + row;
      const double vi = Ax[row];
      const double viol = std::max(lo[c] - vi, vi - up[c]);
      const double score = state[c] == 0 && viol > tol ? viol * inv_wnorm[c] : 0.0;
      if (score > best) {
        best = score;
        p = c;
      }
    }
    if (p >= 0) sgn = lo[p] - value(p) > tol ? 1 : -1;
    return p;
  }

  SolveStatus iterate(Clock::time_point t0) {
    const double time_limit = settings.time_limit_s;
    for (;;) {
      signed char ps = 0;
      const Index p = most_violated(ps);
      if (p < 0) {
        if (incremental_updates <= kMaxIncrementalUpdates) return SolveStatus::kSolved;
        multiply_a(x, 1.0, false, Ax);  // drop the drift of the incremental updates, recheck
        incremental_updates = 0;
        continue;
      }
      double u_plus = 0.0;  // multiplier of p while it is being added
      for (;;) {
        if (iterations >= settings.max_iterations) return SolveStatus::kMaxIterations;
        if (time_limit > 0.0 && seconds_since(t0) > time_limit) return SolveStatus::kTimeLimit;
        const double nrm = project(p, ps);
        const bool dep = dependent(p, nrm);
        // Dual step direction r = R⁻¹Q₁ᵀw_p and the partial step t₁.
        double t1 = kInf;
        Index l = -1;
        if (q > 0) {
          r.head(q) = d.head(q);
          solve_upper(R.topLeftCorner(q, q), r.head(q));
          for (Index j = 0; j < q; ++j) {
            if (act_eq[j] || !(r[j] > 0.0)) continue;
            const double tj = u[j] / r[j];
            if (tj < t1) {
              t1 = tj;
              l = j;
            }
          }
        }
        if (dep) {
          if (l < 0) return SolveStatus::kInfeasible;
          u.head(q) -= t1 * r.head(q);
          u_plus += t1;
          delete_active(l);
          ++iterations;
          continue;
        }
        const double s_p = ps > 0 ? value(p) - lo[p] : up[p] - value(p);  // < 0
        const double t2 = -s_p / (nrm * nrm);
        const bool full = !(t1 < t2);
        const double t = full ? t2 : t1;
        z.noalias() = Linv.transpose().triangularView<Eigen::Upper>() * w2;
        x += t * z;
        multiply_a(z, t, true, Ax);
        ++incremental_updates;
        if (q > 0) u.head(q) -= t * r.head(q);
        u_plus += t;
        ++iterations;
        if (full) {
          add_active(p, ps, nrm, u_plus);
          break;
        }
        u[l] = 0.0;
        delete_active(l);
      }
    }
  }

  void finish(SolveStatus status, Clock::time_point t0) {
    yx.setZero();
    yA.setZero();
    for (Index j = 0; j < q; ++j) {
      const Index c = act[j];
      const double y = side[j] > 0 ? -u[j] : u[j];
      if (c < n) {
        yx[c] = y;
      } else {
        yA[c - n] = y;
      }
    }
    tn.noalias() = H * x;
    const double objective = 0.5 * x.dot(tn) + f.dot(x);
    tn += f;
    tn += yx;
    for (Index j = 0; j < q; ++j) {
      const Index c = act[j];
      if (c >= n) tn += yA[c - n] * At.col(c - n);
    }
    // Against the bounds as given: lo/up hold them with absent ones at ∓inf, except that an
    // equality with lb slightly above ub holds the midpoint, which is eq_excess from each.
    double primal = (lo.head(n) - x).cwiseMax(x - up.head(n)).maxCoeff();
    if (m > 0) primal = std::max(primal, (lo.tail(m) - Ax).cwiseMax(Ax - up.tail(m)).maxCoeff());
    primal = std::max(primal, 0.0) + eq_excess;
    info.status = status;
    info.iterations = iterations;
    info.objective = objective;
    info.primal_residual = primal;
    info.dual_residual = n > 0 ? tn.lpNorm<Eigen::Infinity>() : 0.0;
    info.active_constraints = static_cast<int>(q);
    info.solve_time_s = seconds_since(t0);
  }
};

QpSolver::QpSolver() : w_(std::make_unique<Workspace>()) {}
QpSolver::~QpSolver() = default;
QpSolver::QpSolver(QpSolver&&) noexcept = default;
QpSolver& QpSolver::operator=(QpSolver&&) noexcept = default;

SetupStatus QpSolver::setup(const Eigen::MatrixXd& H, const Eigen::MatrixXd& A, const SolverSettings& settings) {
  if (!w_) w_ = std::make_unique<Workspace>();
  Workspace& w = *w_;
  w.ready = false;
  w.settings = settings;
  w.info = SolveInfo{};
  const Index n = H.rows();
  const Index m = A.rows();
  if (n == 0 || H.cols() != n || (m > 0 && A.cols() != n)) return SetupStatus::kDimensionMismatch;
  if (!H.allFinite() || !A.allFinite()) return SetupStatus::kNotFinite;
  const double scale = H.cwiseAbs().maxCoeff();
  if (!((H - H.transpose()).cwiseAbs().maxCoeff() <= 1e-9 * scale)) {
    return SetupStatus::kNotPositiveDefinite;
  }
  w.allocate(n, m);
  w.H = 0.5 * (H + H.transpose());
  Eigen::LLT<Eigen::MatrixXd> llt(w.H);
  if (llt.info() != Eigen::Success) return SetupStatus::kNotPositiveDefinite;
  w.L = llt.matrixL();
  // A numerically singular H passes the Cholesky with a tiny pivot; reject it as well.
  if (!(w.L.diagonal().cwiseAbs2().minCoeff() > 1e-14 * w.H.diagonal().maxCoeff())) {
    return SetupStatus::kNotPositiveDefinite;
  }
  w.Linv.setIdentity();
  w.L.triangularView<Eigen::Lower>().solveInPlace(w.Linv);
  w.Linv.triangularView<Eigen::StrictlyUpper>().setZero();
  for (Index i = 0; i < n; ++i) {
    const double nrm = w.Linv.col(i).norm();
    w.wnorm[i] = nrm;
    w.inv_wnorm[i] = 1.0 / nrm;
  }
  if (m > 0) w.At = A.transpose();
  w.scale_rows();
  w.split_columns(true);
  w.ready = true;
  return SetupStatus::kOk;
}

void QpSolver::update_linear_term(const Eigen::VectorXd& f) {
  if (!w_ || !w_->ready) return;
  Workspace& w = *w_;
  w.bad_f = f.size() != w.n;
  if (!w.bad_f) w.f = f;
}

void QpSolver::update_bounds(const Eigen::VectorXd& lb, const Eigen::VectorXd& ub) {
  if (!w_ || !w_->ready) return;
  Workspace& w = *w_;
  w.bad_bounds = lb.size() != w.n || ub.size() != w.n;
  if (w.bad_bounds) return;
  w.lb = lb;
  w.ub = ub;
}

void QpSolver::update_constraint_bounds(const Eigen::VectorXd& lbA, const Eigen::VectorXd& ubA) {
  if (!w_ || !w_->ready) return;
  Workspace& w = *w_;
  w.bad_constraint_bounds = lbA.size() != w.m || ubA.size() != w.m;
  if (w.bad_constraint_bounds) return;
  w.lbA = lbA;
  w.ubA = ubA;
}

void QpSolver::update_constraint_matrix(const Eigen::MatrixXd& A) {
  if (!w_ || !w_->ready) return;
  Workspace& w = *w_;
  w.bad_matrix = A.rows() != w.m || (w.m > 0 && A.cols() != w.n) || !A.allFinite();
  if (w.bad_matrix) return;
  if (w.m == 0) return;
  w.At = A.transpose();
  w.scale_rows();
  w.split_columns(false);
  w.factors_valid = false;  // the working set is kept and refactored on the next warm start
}

int QpSolver::add_row_basis(const Eigen::MatrixXd& basis) {
  if (!w_ || !w_->ready) return -1;
  Workspace& w = *w_;
  if (basis.cols() != w.n || basis.rows() == 0 || !basis.allFinite()) return -1;
  Workspace::RowBasis b;
  b.bt = basis.transpose();
  b.w = Eigen::MatrixXd(w.n, basis.rows());
  b.w.noalias() = w.Linv.triangularView<Eigen::Lower>() * b.bt;
  w.bases.push_back(std::move(b));
  for (Index j = w.n - 1; j >= w.min_dense_cols; --j)
    if (!basis.col(j).isZero(0.0)) {
      w.min_dense_cols = j + 1;
      w.split_columns(true);  // its rows will be replaced: keep their columns dense
      break;
    }
  return static_cast<int>(w.bases.size()) - 1;
}

// Column by column as axpys over the basis' k columns: no temporary, no allocation.
void QpSolver::update_constraint_rows(int basis, const Eigen::Ref<const Eigen::MatrixXd>& mix, Index first) {
  if (!w_ || !w_->ready) return;
  Workspace& w = *w_;
  const Index count = mix.rows();
  if (basis < 0 || basis >= static_cast<int>(w.bases.size()) || first < 0 || first + count > w.m ||
      mix.cols() != w.bases[static_cast<std::size_t>(basis)].bt.cols() || !mix.allFinite()) {
    w.bad_matrix = true;
    return;
  }
  const Workspace::RowBasis& b = w.bases[static_cast<std::size_t>(basis)];
  for (Index r = 0; r < count; ++r) {
    const Index row = first + r;
    auto at = w.At.col(row);
    auto normal = w.W.col(row);
    at.setZero();
    normal.setZero();
    for (Index i = 0; i < b.bt.cols(); ++i) {
      const double c = mix(r, i);
      if (c == 0.0) continue;
      at += c * b.bt.col(i);
      normal += c * b.w.col(i);
    }
    const double nrm = normal.norm();
    w.wnorm[w.n + row] = nrm;
    w.inv_wnorm[w.n + row] = nrm > 0.0 ? 1.0 / nrm : 1.0;
  }
  std::fill_n(w.row_changed.begin() + first, count, static_cast<unsigned char>(1));
  w.rows_changed = true;
  w.check_split(first, count);
}

void QpSolver::update_constraint_rows(const Eigen::MatrixXd& A, Index first, Index count) {
  if (!w_ || !w_->ready) return;
  Workspace& w = *w_;
  // A bad update stays bad (the rows it should have replaced are unknown) until a good
  // update_constraint_matrix() or setup().
  if (first < 0 || count < 0 || first + count > w.m || A.rows() != w.m || (w.m > 0 && A.cols() != w.n) ||
      !A.middleRows(first, count).allFinite()) {
    w.bad_matrix = true;
    return;
  }
  if (count == 0) return;
  w.At.middleCols(first, count) = A.middleRows(first, count).transpose();
  w.scale_rows(first, count);
  w.check_split(first, count);
  // The working set is kept; its entries on these rows are refactored on the next warm start.
  std::fill_n(w.row_changed.begin() + first, count, static_cast<unsigned char>(1));
  w.rows_changed = true;
}

SolveStatus QpSolver::solve(bool warm_start) {
  if (!w_ || !w_->ready) {
    if (w_) w_->info = SolveInfo{};
    return SolveStatus::kNonConvex;
  }
  Workspace& w = *w_;
  const Clock::time_point t0 = Clock::now();
  w.iterations = 0;
  if (w.bad_f || w.bad_bounds || w.bad_constraint_bounds || w.bad_matrix || !w.f.allFinite() || !w.prepare_bounds()) {
    w.info = SolveInfo{};
    w.info.status = SolveStatus::kInvalidInput;
    w.info.solve_time_s = seconds_since(t0);
    return SolveStatus::kInvalidInput;
  }
  w.v0.noalias() = w.Linv.triangularView<Eigen::Lower>() * w.f;
  w.v0 = -w.v0;
  w.start_working_set(warm_start);
  const SolveStatus status = w.iterate(t0);
  w.finish(status, t0);
  return status;
}

const Eigen::VectorXd& QpSolver::solution() const {
  static const Eigen::VectorXd kEmpty;
  return w_ ? w_->x : kEmpty;
}

const Eigen::VectorXd& QpSolver::bound_multipliers() const {
  static const Eigen::VectorXd kEmpty;
  return w_ ? w_->yx : kEmpty;
}

const Eigen::VectorXd& QpSolver::constraint_multipliers() const {
  static const Eigen::VectorXd kEmpty;
  return w_ ? w_->yA : kEmpty;
}

const SolveInfo& QpSolver::info() const {
  static const SolveInfo kNone{};
  return w_ ? w_->info : kNone;
}

void QpSolver::reset_warm_start() {
  if (!w_ || !w_->ready) return;
  w_->clear_working_set();
  w_->factors_valid = false;
}

int QpSolver::variables() const {
  return w_ && w_->ready ? static_cast<int>(w_->n) : 0;
}
int QpSolver::constraints() const {
  return w_ && w_->ready ? static_cast<int>(w_->m) : 0;
}

SolverSettings& QpSolver::settings() {
  if (!w_) w_ = std::make_unique<Workspace>();
  return w_->settings;
}

}  // namespace otolith::qp

// A dense convex QP solver for condensed MPC problems (tens to a few hundred variables):
//
//   minimize ½ xᵀ H x + fᵀ x   subject to   lb ≤ x ≤ ub,   lbA ≤ A x ≤ ubA
//
// Goldfarb–Idnani dual active-set method (Goldfarb & Idnani 1983, Math. Programming 27) with
// factor updates: H = LLᵀ is factored once in setup(); each iteration updates a QR-like factor of
// the active constraints (J = L⁻ᵀQ, R) by Givens rotations instead of refactoring. Warm start from
// the previous active set. API in the OSQP/DAQP shape: setup() and add_row_basis() are the only calls
// that allocate;
// update vectors; solve with an iteration cap and optional time budget; a status and an info struct.
#pragma once

#include <Eigen/Dense>
#include <cstdint>
#include <limits>
#include <memory>

namespace otolith::qp {

enum class SetupStatus : std::uint8_t {
  kOk,
  kDimensionMismatch,    ///< a matrix or vector has the wrong size for n, m
  kNotPositiveDefinite,  ///< H is not symmetric positive definite (Cholesky failed)
  kNotFinite,            ///< NaN or infinity in H or A
};

enum class SolveStatus : std::uint8_t {
  kSolved,
  kMaxIterations,  ///< iteration cap reached; x is the last (dual-feasible) iterate
  kTimeLimit,      ///< time budget exceeded; x is the last iterate
  kInfeasible,     ///< the constraints admit no point (detected by the dual method)
  kNonConvex,      ///< setup did not succeed (H not positive definite): nothing solved
  kInvalidInput,   ///< NaN in the vectors, or a lower bound above its upper bound
};

const char* to_string(SetupStatus status);
const char* to_string(SolveStatus status);

struct SolverSettings {
  int max_iterations = 200;
  double time_limit_s = 0.0;            ///< 0 = none
  double feasibility_tolerance = 1e-9;  ///< constraint violation accepted as satisfied
  double infinity = 1e20;               ///< bounds at or beyond ±infinity are absent
};

struct SolveInfo {
  SolveStatus status = SolveStatus::kNonConvex;
  int iterations = 0;  ///< constraints added + removed by the active-set
                       ///< iterations (re-adding the equalities and the warm-start
                       ///< working set to the factors is not counted)
  double solve_time_s = 0.0;
  double objective = 0.0;        ///< ½xᵀHx + fᵀx at the returned x
  double primal_residual = 0.0;  ///< largest bound/constraint violation at x
  double dual_residual = 0.0;    ///< ‖Hx + f + Aᵀλ_A + λ_x‖∞ at the returned multipliers
  int active_constraints = 0;
};

class QpSolver {
 public:
  /// Allocates for n variables and m general constraints; factors H. A is m×n (may be 0 rows).
  SetupStatus setup(const Eigen::MatrixXd& H, const Eigen::MatrixXd& A, const SolverSettings& settings = {});

  /// Vectors may change between solves without allocation. Missing bounds: ±settings.infinity.
  void update_linear_term(const Eigen::VectorXd& f);
  void update_bounds(const Eigen::VectorXd& lb, const Eigen::VectorXd& ub);
  void update_constraint_bounds(const Eigen::VectorXd& lbA, const Eigen::VectorXd& ubA);
  /// Replaces A (same size) without refactoring H.
  void update_constraint_matrix(const Eigen::MatrixXd& A);
  /// Replaces rows [first, first + count) of A by those of `A` (same size as the setup's A; the
  /// other rows are not read), without refactoring H: O(count·n²) instead of O(m·n²). A row range
  /// outside A, or a non-finite entry in it, makes every later solve kInvalidInput until a good
  /// update_constraint_matrix() or setup(). No allocation.
  void update_constraint_rows(const Eigen::MatrixXd& A, Eigen::Index first, Eigen::Index count);
  /// Rows that are always combinations of a few fixed rows, the k × n `basis` (the MPC's body-rate
  /// rows of the Euler rates, its leg rows of the pose): the solver keeps the basis' scaled normals
  /// L⁻¹Bᵀ, so that replacing such rows costs O(count·k·n). Allocates: call after setup() (which
  /// forgets every basis), before solving. Returns the basis' id (0, 1, … in the order of the
  /// calls), or −1 (and nothing kept) before a successful setup() or for a basis that is not k × n
  /// and finite.
  int add_row_basis(const Eigen::MatrixXd& basis);
  /// Replaces rows [first, first + mix.rows()) of A by mix · basis (mix: count × k), as
  /// update_constraint_rows() would with those rows. A bad id, size or range, or a non-finite mix,
  /// makes every later solve kInvalidInput until a good update_constraint_matrix() or setup(). No
  /// allocation when `mix` is a plain column-major matrix or block of one (an expression — a product,
  /// a transpose, Identity() — makes Ref build a temporary on the heap). An id from before the last
  /// setup() is not detected unless it is out of range: add the bases again after each setup().
  void update_constraint_rows(int basis, const Eigen::Ref<const Eigen::MatrixXd>& mix, Eigen::Index first);

  /// Solves; starts from the previous solve's active set when warm_start is true (and it is still
  /// consistent), else from the unconstrained minimum. No allocation.
  SolveStatus solve(bool warm_start = true);

  const Eigen::VectorXd& solution() const;
  /// Multipliers: y_bounds (n) for lb ≤ x ≤ ub and y_constraints (m) for lbA ≤ Ax ≤ ubA, with the
  /// sign convention of OSQP: positive at an active upper bound, negative at an active lower bound,
  /// so that Hx + f + Aᵀ y_constraints + y_bounds = 0 at the solution.
  const Eigen::VectorXd& bound_multipliers() const;
  const Eigen::VectorXd& constraint_multipliers() const;
  const SolveInfo& info() const;
  void reset_warm_start();

  int variables() const;
  int constraints() const;
  SolverSettings& settings();

  QpSolver();
  ~QpSolver();
  QpSolver(QpSolver&&) noexcept;
  QpSolver& operator=(QpSolver&&) noexcept;

 private:
  struct Workspace;
  std::unique_ptr<Workspace> w_;  // allocated in setup()
};

}  // namespace otolith::qp

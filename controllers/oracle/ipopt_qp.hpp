// Solves an oracle::SparseQp with IPOPT (coinor-libipopt, the MUMPS linear solver), through its
// C++ TNLP interface. A convex QP to IPOPT: constant Jacobian and Hessian, declared as such.
#pragma once

#include <Eigen/Core>
#include <string>

#include "controllers/oracle/oracle_problem.hpp"

namespace otolith::oracle {

struct IpoptOptions {
  double tolerance = 1e-8;    ///< IPOPT `tol` (scaled NLP error)
  int max_iterations = 1000;  ///< IPOPT `max_iter`
  int print_level = 0;        ///< IPOPT `print_level` (0 = silent)
};

struct IpoptResult {
  bool solved = false;  ///< Solve_Succeeded or Solved_To_Acceptable_Level
  std::string status;   ///< IPOPT's return status, e.g. "Solve_Succeeded"
  int iterations = 0;
  double wall_time_s = 0.0;  ///< IPOPT's own wall-clock time
  double objective = 0.0;
  Eigen::VectorXd x;                       ///< primal solution (z)
  Eigen::VectorXd constraint_multipliers;  ///< λ for gl ≤ Jz ≤ gu (IPOPT's sign: ∇f + Jᵀλ − z_L + z_U = 0)
  Eigen::VectorXd lower_bound_multipliers, upper_bound_multipliers;
  long jacobian_nonzeros = 0, hessian_nonzeros = 0;
};

/// Never throws for a failed solve (status says why); throws std::runtime_error only when IPOPT
/// cannot be initialised at all.
IpoptResult solve_with_ipopt(const SparseQp& qp, const IpoptOptions& options = {});

}  // namespace otolith::oracle

#include "controllers/oracle/ipopt_qp.hpp"

#include <IpIpoptApplication.hpp>
#include <IpSolveStatistics.hpp>
#include <IpTNLP.hpp>
#include <algorithm>
#include <stdexcept>

namespace otolith::oracle {
namespace {

using Ipopt::Index;
using Ipopt::Number;

const char* status_name(Ipopt::ApplicationReturnStatus s) {
  switch (s) {
    case Ipopt::Solve_Succeeded:
      return "Solve_Succeeded";
    case Ipopt::Solved_To_Acceptable_Level:
      return "Solved_To_Acceptable_Level";
    case Ipopt::Infeasible_Problem_Detected:
      return "Infeasible_Problem_Detected";
    case Ipopt::Search_Direction_Becomes_Too_Small:
      return "Search_Direction_Becomes_Too_Small";
    case Ipopt::Diverging_Iterates:
      return "Diverging_Iterates";
    case Ipopt::User_Requested_Stop:
      return "User_Requested_Stop";
    case Ipopt::Feasible_Point_Found:
      return "Feasible_Point_Found";
    case Ipopt::Maximum_Iterations_Exceeded:
      return "Maximum_Iterations_Exceeded";
    case Ipopt::Restoration_Failed:
      return "Restoration_Failed";
    case Ipopt::Error_In_Step_Computation:
      return "Error_In_Step_Computation";
    case Ipopt::Maximum_CpuTime_Exceeded:
      return "Maximum_CpuTime_Exceeded";
    case Ipopt::Not_Enough_Degrees_Of_Freedom:
      return "Not_Enough_Degrees_Of_Freedom";
    case Ipopt::Invalid_Problem_Definition:
      return "Invalid_Problem_Definition";
    case Ipopt::Invalid_Option:
      return "Invalid_Option";
    case Ipopt::Invalid_Number_Detected:
      return "Invalid_Number_Detected";
    case Ipopt::Unrecoverable_Exception:
      return "Unrecoverable_Exception";
    case Ipopt::NonIpopt_Exception_Thrown:
      return "NonIpopt_Exception_Thrown";
    case Ipopt::Insufficient_Memory:
      return "Insufficient_Memory";
    case Ipopt::Internal_Error:
      return "Internal_Error";
  }
  return "unknown IPOPT status";
}

// The QP as an IPOPT TNLP: every callback reads the triplets; nothing is nonlinear.
class QpTnlp : public Ipopt::TNLP {
 public:
  QpTnlp(const SparseQp& qp, IpoptResult& result) : qp_(qp), result_(result) {}

  bool get_nlp_info(Index& n, Index& m, Index& nnz_jac_g, Index& nnz_h_lag, IndexStyleEnum& style) override {
    n = qp_.variables;
    m = qp_.constraints;
    nnz_jac_g = static_cast<Index>(qp_.jacobian.size());
    nnz_h_lag = static_cast<Index>(qp_.hessian.size());
    style = C_STYLE;
    return true;
  }
  bool get_bounds_info(Index n, Number* x_l, Number* x_u, Index m, Number* g_l, Number* g_u) override {
    for (Index i = 0; i < n; ++i) {
      x_l[i] = qp_.lower(i);
      x_u[i] = qp_.upper(i);
    }
    for (Index i = 0; i < m; ++i) {
      g_l[i] = qp_.constraint_lower(i);
      g_u[i] = qp_.constraint_upper(i);
    }
    return true;
  }
  bool get_starting_point(Index n, bool init_x, Number* x, bool, Number*, Number*, Index, bool, Number*) override {
    if (init_x)  // the neutral rest, projected into the bounds (IPOPT pushes it inside)
      for (Index i = 0; i < n; ++i) x[i] = std::clamp(0.0, qp_.lower(i), qp_.upper(i));
    return true;
  }
  bool get_constraints_linearity(Index m, LinearityType* types) override {
    for (Index i = 0; i < m; ++i) types[i] = Ipopt::TNLP::LINEAR;
    return true;
  }
  bool eval_f(Index n, const Number* x, bool, Number& f) override {
    f = qp_.objective(Eigen::Map<const Eigen::VectorXd>(x, n));
    return true;
  }
  bool eval_grad_f(Index n, const Number* x, bool, Number* g) override {
    Eigen::Map<Eigen::VectorXd>(g, n) = qp_.gradient(Eigen::Map<const Eigen::VectorXd>(x, n));
    return true;
  }
  bool eval_g(Index n, const Number* x, bool, Index m, Number* g) override {
    Eigen::Map<Eigen::VectorXd> out(g, m);
    out.setZero();
    for (const Triplet& t : qp_.jacobian) out(t.row) += t.value * x[t.col];
    (void)n;
    return true;
  }
  bool eval_jac_g(Index, const Number*, bool, Index, Index, Index* rows, Index* cols, Number* values) override {
    for (std::size_t k = 0; k < qp_.jacobian.size(); ++k) {
      if (values == nullptr) {
        rows[k] = qp_.jacobian[k].row;
        cols[k] = qp_.jacobian[k].col;
      } else {
        values[k] = qp_.jacobian[k].value;
      }
    }
    return true;
  }
  bool eval_h(Index, const Number*, bool, Number obj_factor, Index, const Number*, bool, Index, Index* rows,
              Index* cols, Number* values) override {
    for (std::size_t k = 0; k < qp_.hessian.size(); ++k) {
      if (values == nullptr) {
        rows[k] = qp_.hessian[k].row;
        cols[k] = qp_.hessian[k].col;
      } else {
        values[k] = obj_factor * qp_.hessian[k].value;
      }
    }
    return true;
  }
  void finalize_solution(Ipopt::SolverReturn, Index n, const Number* x, const Number* z_l, const Number* z_u, Index m,
                         const Number*, const Number* lambda, Number obj, const Ipopt::IpoptData*,
                         Ipopt::IpoptCalculatedQuantities*) override {
    result_.x = Eigen::Map<const Eigen::VectorXd>(x, n);
    result_.lower_bound_multipliers = Eigen::Map<const Eigen::VectorXd>(z_l, n);
    result_.upper_bound_multipliers = Eigen::Map<const Eigen::VectorXd>(z_u, n);
    result_.constraint_multipliers = Eigen::Map<const Eigen::VectorXd>(lambda, m);
    result_.objective = obj;
  }

 private:
  const SparseQp& qp_;
  IpoptResult& result_;
};

}  // namespace

IpoptResult solve_with_ipopt(const SparseQp& qp, const IpoptOptions& options) {
  IpoptResult result;
  result.jacobian_nonzeros = static_cast<long>(qp.jacobian.size());
  result.hessian_nonzeros = static_cast<long>(qp.hessian.size());
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = IpoptApplicationFactory();
  Ipopt::OptionsList& o = *app->Options();
  o.SetStringValue("sb", "yes");  // no banner
  o.SetIntegerValue("print_level", options.print_level);
  o.SetNumericValue("tol", options.tolerance);
  o.SetIntegerValue("max_iter", options.max_iterations);
  o.SetStringValue("linear_solver", "mumps");
  o.SetStringValue("hessian_constant", "yes");
  o.SetStringValue("jac_c_constant", "yes");
  o.SetStringValue("jac_d_constant", "yes");
  o.SetStringValue("mehrotra_algorithm", "yes");  // IPOPT's recommendation for convex QPs
  o.SetNumericValue("nlp_lower_bound_inf", -0.5 * SparseQp::kInfinity);
  o.SetNumericValue("nlp_upper_bound_inf", 0.5 * SparseQp::kInfinity);
  // Initialize("") reads no ipopt.opt from the working directory: the options are only these.
  if (app->Initialize("") != Ipopt::Solve_Succeeded) throw std::runtime_error("IPOPT could not be initialised");
  Ipopt::SmartPtr<Ipopt::TNLP> tnlp = new QpTnlp(qp, result);
  const Ipopt::ApplicationReturnStatus status = app->OptimizeTNLP(tnlp);
  result.status = status_name(status);
  result.solved = status == Ipopt::Solve_Succeeded || status == Ipopt::Solved_To_Acceptable_Level;
  if (Ipopt::SmartPtr<Ipopt::SolveStatistics> stats = app->Statistics(); Ipopt::IsValid(stats)) {
    result.iterations = stats->IterationCount();
    result.wall_time_s = stats->TotalWallclockTime();
  }
  if (result.x.size() != qp.variables) result.solved = false;
  return result;
}

}  // namespace otolith::oracle

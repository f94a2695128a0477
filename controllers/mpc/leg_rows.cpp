#include "controllers/mpc/leg_rows.hpp"

#include <algorithm>
#include <stdexcept>

#include "controllers/platform/workspace.hpp"

namespace otolith::mpc {

void LegRows::configure(const Prediction& prediction, const MpcSettings& s, const cueing::CueingContext& context,
                        ConstraintRows& rows) {
  constexpr int kXi = kAugmentedStates;
  const int nu = prediction.variables;
  layout_ = rows.layout();
  hc_ = s.hc;
  enabled_ = layout_.leg_steps > 0;
  all_ = s.leg_rows_all;
  hexapod_ = context.hexapod;
  const int steps = layout_.leg_steps;
  on_.assign(static_cast<std::size_t>(steps), 0);
  basis_.clear();
  leg_j_ = Eigen::MatrixXd::Zero(6, 6 * steps);
  leg_c_ = Eigen::VectorXd::Zero(6 * steps);
  if (enabled_) {
    // The pose rows (x y z φ θ ψ, the hexapod's order) of the prediction over Hc.
    const int pose_outputs[6] = {y::kPx, y::kPy, y::kPz, y::kRoll, y::kPitch, y::kYaw};
    theta_pose_.resize(6 * hc_, nu);
    psi_pose_.resize(6 * hc_, kXi);
    for (int i = 0; i < hc_; ++i)
      for (int k = 0; k < 6; ++k) {
        theta_pose_.row(6 * i + k) = prediction.theta.row(kOutputs * i + pose_outputs[k]);
        psi_pose_.row(6 * i + k) = prediction.psi.row(kOutputs * i + pose_outputs[k]);
      }
    const kinematics::ActuatorLimits& act = hexapod_.actuator;
    leg_min_ = act.mid_length() - s.workspace_margin * act.half_stroke();
    leg_max_ = act.mid_length() + s.workspace_margin * act.half_stroke();
    // The rows at neutral, so that A is complete (and H's setup sees no zero rows) before the first step.
    const kinematics::Mat6 j0 = kinematics::jacobian(hexapod_, kinematics::Vec6::Zero());
    for (int k = 0; k < steps; ++k)
      rows.matrix().block(layout_.leg_row(k), 0, 6, nu) = j0 * theta_pose_.middleRows(6 * layout_.leg_step(k), 6);
  } else {
    theta_pose_.resize(0, nu);
    psi_pose_.resize(0, kXi);
  }
  pose_free_ = Eigen::VectorXd::Zero(6 * (enabled_ ? hc_ : 0));
  plan_xi_ = Eigen::VectorXd::Zero(kXi);
}

void LegRows::add_bases(qp::QpSolver& solver) {
  std::vector<int> ids;
  for (int k = 0; k < layout_.leg_steps; ++k) {
    Eigen::MatrixXd basis = Eigen::MatrixXd::Zero(6, solver.variables());
    basis.leftCols(theta_pose_.cols()) = theta_pose_.middleRows(6 * layout_.leg_step(k), 6);
    ids.push_back(solver.add_row_basis(basis));
    if (ids.back() < 0) throw std::logic_error("mpc: the leg rows' basis was refused");
  }
  if (basis_.empty()) {
    basis_ = ids;
  } else if (basis_ != ids) {
    throw std::logic_error("mpc: the solvers gave the leg rows' bases different ids");
  }
}

void LegRows::reset() {
  have_plan_pose_ = false;
  plan_pose_age_ = 0;
  std::fill(on_.begin(), on_.end(), static_cast<unsigned char>(0));
}

void LegRows::plan_solved(const Eigen::VectorXd& xi) {
  plan_xi_ = xi;
  have_plan_pose_ = true;
  plan_pose_age_ = 0;
}

// Per leg step i (time t + (i+1)·Ts): J(q̄_i)·Θ_i ΔU within [l_min − c_i, l_max − c_i], c_i = l(q̄_i) +
// J(q̄_i)(Ψ_i ξ − q̄_i) the linearized legs at ΔU = 0. J and c are kept for every leg step; the rows
// enter the QP for the steps that are on (all of them with leg_rows all), the others have no bounds
// until add_violated() turns them on.
void LegRows::set_rows(qp::QpSolver& solver, ConstraintRows& rows, const Eigen::VectorXd& xi,
                       const kinematics::Vec6& present_pose, const Eigen::VectorXd& plan) {
  for (int k = 0; k < layout_.leg_steps; ++k) {
    const int i = layout_.leg_step(k);
    pose_free_.segment<6>(6 * i).noalias() = psi_pose_.middleRows<6>(6 * i) * xi;
    kinematics::Vec6 at = present_pose;
    if (have_plan_pose_) {
      // The last plan's pose for this instant, Ψ_s ξ_plan + Θ_s ΔU_plan (only the rows needed).
      const int s = std::min(i + plan_pose_age_, hc_ - 1);
      at.noalias() = psi_pose_.middleRows<6>(6 * s) * plan_xi_;
      at.noalias() += theta_pose_.middleRows<6>(6 * s) * plan;
    }
    kinematics::Vec6 l_at;
    const kinematics::Mat6 j = kinematics::jacobian(hexapod_, at, l_at);
    leg_j_.middleCols<6>(6 * k) = j;
    leg_c_.segment<6>(6 * k) = l_at + j * (pose_free_.segment<6>(6 * i) - at);
    if (all_) {
      set_step_rows(rows, k);
    } else if (on_[static_cast<std::size_t>(k)]) {
      turn_on(solver, rows, k);
    } else {
      rows.lower().segment<6>(layout_.leg_row(k)).setConstant(-ConstraintRows::kNoBound);
      rows.upper().segment<6>(layout_.leg_row(k)).setConstant(ConstraintRows::kNoBound);
    }
  }
  if (all_)
    for (int k = 0; k < layout_.leg_steps; ++k)
      solver.update_constraint_rows(basis_[static_cast<std::size_t>(k)], leg_j_.middleCols<6>(6 * k),
                                    layout_.leg_row(k));
}

void LegRows::set_bounds(ConstraintRows& rows, int k) const {
  const int row = layout_.leg_row(k);
  rows.lower().segment<6>(row) = kinematics::Vec6::Constant(leg_min_) - leg_c_.segment<6>(6 * k);
  rows.upper().segment<6>(row) = kinematics::Vec6::Constant(leg_max_) - leg_c_.segment<6>(6 * k);
}

// Leg step k's rows of A, J(q̄_i)·Θ_i, and their bounds, from the kept J and c.
void LegRows::set_step_rows(ConstraintRows& rows, int k) const {
  rows.matrix().block(layout_.leg_row(k), 0, 6, theta_pose_.cols()).noalias() =
      leg_j_.middleCols<6>(6 * k) * theta_pose_.middleRows(6 * layout_.leg_step(k), 6);
  set_bounds(rows, k);
}

void LegRows::turn_on(qp::QpSolver& solver, ConstraintRows& rows, int k) {
  set_step_rows(rows, k);
  solver.update_constraint_rows(basis_[static_cast<std::size_t>(k)], leg_j_.middleCols<6>(6 * k), layout_.leg_row(k));
  on_[static_cast<std::size_t>(k)] = 1;
}

// leg_rows violated: the leg steps whose linearized legs the solution `plan` breaks (beyond the
// solver's feasibility tolerance) are turned on, their bounds set in the plain bounds too (the
// felt-sign relaxation keeps them). Returns whether any was.
bool LegRows::add_violated(qp::QpSolver& solver, ConstraintRows& rows, const Eigen::VectorXd& plan) {
  const double tol = solver.settings().feasibility_tolerance;
  bool any = false;
  for (int k = 0; k < layout_.leg_steps; ++k) {
    if (on_[static_cast<std::size_t>(k)]) continue;
    const int i = layout_.leg_step(k);
    const kinematics::Vec6 q = theta_pose_.middleRows<6>(6 * i) * plan.head(theta_pose_.cols());
    const kinematics::Vec6 l = leg_c_.segment<6>(6 * k) + leg_j_.middleCols<6>(6 * k) * q;
    if (l.maxCoeff() <= leg_max_ + tol && l.minCoeff() >= leg_min_ - tol) continue;
    turn_on(solver, rows, k);
    rows.keep_plain_rows(layout_.leg_row(k), 6);
    any = true;
  }
  if (any) solver.update_constraint_bounds(rows.lower(), rows.upper());
  return any;
}

// Afterwards a leg step stays on for the next MPC step only if one of its rows is active.
qp::SolveStatus LegRows::solve(qp::QpSolver& solver, ConstraintRows& rows, double& time_s, int& iterations,
                               long& rounds) {
  qp::SolveStatus status = solver.solve(true);
  const double time_before = time_s;
  time_s += solver.info().solve_time_s;
  iterations += solver.info().iterations;
  if (enabled_ && !all_) {
    const double budget = solver.settings().time_limit_s;
    for (int round = 0; status == qp::SolveStatus::kSolved && round < layout_.leg_steps; ++round) {
      if (!add_violated(solver, rows, solver.solution())) break;
      ++rounds;
      const double spent = time_s - time_before;
      if (budget > 0.0) solver.settings().time_limit_s = std::max(budget - spent, 1e-9);
      status = solver.solve(true);
      time_s += solver.info().solve_time_s;
      iterations += solver.info().iterations;
    }
    solver.settings().time_limit_s = budget;
    const Eigen::VectorXd& y = solver.constraint_multipliers();
    for (int k = 0; k < layout_.leg_steps; ++k)
      if (on_[static_cast<std::size_t>(k)] && y.segment<6>(layout_.leg_row(k)).cwiseAbs().maxCoeff() == 0.0)
        on_[static_cast<std::size_t>(k)] = 0;
  }
  return status;
}

}  // namespace otolith::mpc

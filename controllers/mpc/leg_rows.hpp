// The MPC's leg rows (workspace actuators or both; docs/design/mpc.md): at leg step i (every
// leg_constraint_interval_s over Hc) the six leg lengths, linearized about q̄_i, l(q̄_i) +
// J(q̄_i)(q_i − q̄_i) within the stroke shrunk to workspace_margin of its half length about its
// middle; q_i = (x y z φ θ ψ) the predicted pose (linear in ΔU), q̄_i the pose the last solved plan
// predicted for that instant (its last step held beyond its end), or the present pose when there is
// none. Re-linearized at every MPC step (QpSolver::update_constraint_rows, no allocation). With
// leg_rows violated a leg step's rows are in the QP only while they bind: left out until the
// solution without them breaks one, then set and the QP solved again until none is broken — the
// full QP's optimum (a relaxation's optimum that satisfies every row is the full problem's), at the
// cost of the rows that bind; a step stays in while one of its rows is active.
#pragma once

#include <Eigen/Dense>
#include <vector>

#include "controllers/kinematics/hexapod.hpp"
#include "controllers/mpc/constraints.hpp"
#include "controllers/qp/qp_solver.hpp"

namespace otolith::mpc {

class LegRows {
 public:
  /// The pose rows of the prediction, the stroke and the rows of A at neutral (so A is complete
  /// before the first step). Does nothing without leg rows (layout().leg_steps == 0).
  void configure(const Prediction& prediction, const MpcSettings& settings, const cueing::CueingContext& context,
                 ConstraintRows& rows);
  bool enabled() const { return enabled_; }
  /// Gives `solver` (set up, with A's columns the moves then the slacks) each leg step's pose rows
  /// as a row basis (QpSolver::add_row_basis): its rows J·Θ_i are replaced at O(36·n), not O(6·n²).
  /// Called for each solver in turn; the ids are the same for each (throws std::logic_error if not).
  void add_bases(qp::QpSolver& solver);
  /// activate(): no plan to linearize about; every leg step out of the QP.
  void reset();

  /// The rows (A and bounds) linearized for the present ξ and pose, in `rows` and `solver`.
  void set_rows(qp::QpSolver& solver, ConstraintRows& rows, const Eigen::VectorXd& xi,
                const kinematics::Vec6& present_pose, const Eigen::VectorXd& plan);
  /// Solves the step's QP (leg_rows violated: again with the broken leg steps turned on until none
  /// is broken; each round turns at least one on). The time budget, if any, covers every round.
  /// Adds each solve's time and iterations to `time_s` and `iterations`, and its extra rounds to
  /// `rounds`.
  qp::SolveStatus solve(qp::QpSolver& solver, ConstraintRows& rows, double& time_s, int& iterations, long& rounds);
  /// The plan just solved from `xi` is the one to linearize about from the next MPC step on.
  void plan_solved(const Eigen::VectorXd& xi);
  /// One more MPC step since the plan was solved.
  void age_plan() {
    if (have_plan_pose_) ++plan_pose_age_;
  }

 private:
  void set_bounds(ConstraintRows& rows, int k) const;
  void set_step_rows(ConstraintRows& rows, int k) const;
  void turn_on(qp::QpSolver& solver, ConstraintRows& rows, int k);
  bool add_violated(qp::QpSolver& solver, ConstraintRows& rows, const Eigen::VectorXd& plan);

  bool enabled_ = false, all_ = false;
  RowLayout layout_;
  int hc_ = 0;
  kinematics::HexapodGeometry hexapod_;
  double leg_min_ = 0.0, leg_max_ = 0.0;   // the MPC's leg-length bounds [m]
  std::vector<unsigned char> on_;          // leg_rows violated: the leg steps whose rows are in the QP
  std::vector<int> basis_;                 // per leg step its pose rows' basis id in the solvers
  Eigen::MatrixXd leg_j_;                  // (6 × 6·leg_steps): J(q̄_i) per leg step
  Eigen::VectorXd leg_c_;                  // (6·leg_steps): c_i per leg step
  Eigen::MatrixXd theta_pose_, psi_pose_;  // the pose (x y z φ θ ψ) over Hc: (6Hc × n), (6Hc × 34)
  Eigen::VectorXd pose_free_;              // its free response Ψ ξ now (at the leg steps)
  Eigen::VectorXd plan_xi_;                // ξ when the plan was solved: its poses are Ψ ξ_plan + Θ ΔU_plan
  bool have_plan_pose_ = false;
  int plan_pose_age_ = 0;  // MPC steps since the plan was solved
};

}  // namespace otolith::mpc

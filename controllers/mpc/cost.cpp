#include "controllers/mpc/cost.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "controllers/lti/discretize.hpp"
#include "controllers/riccati/riccati.hpp"

namespace otolith::mpc {

CondensedCost condense_cost(const Prediction& p, const MpcSettings& s, const Eigen::Matrix<double, kOutputs, 1>& qv) {
  constexpr int kXi = kAugmentedStates;
  const int hp = s.hp, hu = s.hu, nu = p.variables;
  CondensedCost cost;
  Eigen::MatrixXd& h = cost.h;
  Eigen::MatrixXd& fxi = cost.f_xi;
  Eigen::MatrixXd& fref = cost.f_ref;
  Eigen::MatrixXd& fu = cost.f_u;
  Eigen::VectorXd qbar(kOutputs * hp), sbar(nu), rbar(nu);
  for (int i = 0; i < hp; ++i) qbar.segment(kOutputs * i, kOutputs) = qv;
  // Move blocking: move j is held for block_j steps, so its ‖u‖²_S counts block_j times (as Q counts
  // every step); it changes the input once, so its ‖Δu‖²_R counts once (the per-step sum of the
  // unblocked cost for the same input profile). With unit blocks this is the thesis' cost.
  for (int j = 0; j < hu; ++j)
    for (int k = 0; k < kInputs; ++k) {
      sbar(kInputs * j + k) = s.s(k) * s.blocks[static_cast<std::size_t>(j)];
      rbar(kInputs * j + k) = s.r(k);
    }
  const Eigen::MatrixXd theta_q = p.theta.transpose() * qbar.asDiagonal();
  h = theta_q * p.theta + p.lambda.transpose() * sbar.asDiagonal() * p.lambda;
  h.diagonal() += rbar;
  h = 0.5 * (h + h.transpose()).eval();
  fxi = theta_q * p.psi;
  fref.resize(nu, 6 * hp);
  for (int i = 0; i < hp; ++i) fref.middleCols(6 * i, 6) = theta_q.middleCols(kOutputs * i, 6);
  fu = p.lambda.transpose() * sbar.asDiagonal() * p.ones;

  // Terminal cost (see the header): ξ(Hp) = Aξ^Hp ξ + Σ_j Aξ^(Hp−1−s_j) Bξ Δu_j; its kinematic part z
  // (angle parts, positions, velocities, u) is weighed with w·P, P from the Riccati equation of
  // z⁺ = A_z z + B_z Δu with the stage cost ‖C_z z‖²_Q + ‖u‖²_S + ‖Δu‖²_R, u = E z + Δu.
  if (s.terminal_weight > 0.0) {
    constexpr int kKin = 5 + 6 + kInputs;
    std::vector<int> kin;
    for (int i = x::kRollRotation; i < kStates; ++i) kin.push_back(i);
    for (int i = 0; i < kInputs; ++i) kin.push_back(kStates + i);
    Eigen::MatrixXd az(kKin, kKin), bz(kKin, kInputs), cz(kConstrainedOutputs, kKin), tx(kKin, kXi);
    for (int r = 0; r < kKin; ++r) {
      for (int c = 0; c < kKin; ++c)
        az(r, c) = p.a_xi(kin[static_cast<std::size_t>(r)], kin[static_cast<std::size_t>(c)]);
      bz.row(r) = p.b_xi.row(kin[static_cast<std::size_t>(r)]);
      tx.row(r) = p.a_xi_power[static_cast<std::size_t>(hp)].row(kin[static_cast<std::size_t>(r)]);
    }
    for (int r = 0; r < kConstrainedOutputs; ++r)
      for (int c = 0; c < kKin; ++c) cz(r, c) = p.c_xi(kFirstConstrainedOutput + r, kin[static_cast<std::size_t>(c)]);
    Eigen::MatrixXd e = Eigen::MatrixXd::Zero(kInputs, kKin);
    e.rightCols(kInputs).setIdentity();
    Eigen::VectorXd qz = qv.segment<kConstrainedOutputs>(kFirstConstrainedOutput);
    Eigen::VectorXd s_diag(kInputs), r_diag(kInputs);
    for (int k = 0; k < kInputs; ++k) {
      s_diag(k) = s.s(k);
      r_diag(k) = s.r(k);
    }
    Eigen::MatrixXd qd = cz.transpose() * qz.asDiagonal() * cz + e.transpose() * s_diag.asDiagonal() * e;
    // The split of roll and pitch into rotation and tilt parts is not weighted (only their sum
    // moves the platform); a small weight on the rotation parts makes the split detectable.
    const double split = 1e-3 * std::max({qz(0), qz(1), 1e-3});
    qd(0, 0) += split;
    qd(1, 1) += split;
    const Eigen::MatrixXd rd = Eigen::MatrixXd(s_diag.asDiagonal()) + Eigen::MatrixXd(r_diag.asDiagonal());
    const Eigen::MatrixXd nd = e.transpose() * s_diag.asDiagonal();
    Eigen::MatrixXd pz;
    try {
      pz = riccati::solve_discrete(az, bz, qd, rd, nd, 1e-6).x;
    } catch (const std::exception& ex) {
      throw ParameterError("terminal_weight", std::string("no terminal cost for these weights: ") + ex.what() +
                                                  " (weigh the angles, positions and velocities, or set 0)");
    }
    Eigen::MatrixXd tu = Eigen::MatrixXd::Zero(kKin, nu);
    for (int j = 0; j < hu; ++j) {
      const int start = s.move_start[static_cast<std::size_t>(j)];
      const Eigen::MatrixXd g = p.a_xi_power[static_cast<std::size_t>(hp - 1 - start)] * p.b_xi;
      for (int r = 0; r < kKin; ++r) tu.block(r, kInputs * j, 1, kInputs) = g.row(kin[static_cast<std::size_t>(r)]);
    }
    const Eigen::MatrixXd tu_p = s.terminal_weight * tu.transpose() * pz;
    h += tu_p * tu;
    h = 0.5 * (h + h.transpose()).eval();
    fxi += tu_p * tx;
  }

  // The false-cue slacks (see the header): slack 3k + a is axis a's (x, y, z) at false_cue_steps[k].
  const int ns = s.slacks();
  cost.f_const = Eigen::VectorXd::Zero(nu + ns);
  if (ns > 0) {
    h.conservativeResize(nu + ns, nu + ns);
    h.rightCols(ns).setZero();
    h.bottomRows(ns).setZero();
    for (int k = 0; k < ns; ++k) {
      const double tau = s.otolith_threshold(k % 3), w = s.false_cue_weight * s.false_cue_axis_weight(k % 3);
      h(nu + k, nu + k) = 2.0 * w / (tau * tau);
      cost.f_const(nu + k) = w / tau;
    }
    for (Eigen::MatrixXd* m : {&fxi, &fref, &fu}) {
      m->conservativeResize(nu + ns, Eigen::NoChange);
      m->bottomRows(ns).setZero();
    }
  }
  return cost;
}

// The closed loop is checked at Ts: ξ⁺ = (Aξ − Bξ K) ξ (the plant's input ramp is what the loop
// integrates, so the model is exact). Modes on the unit circle are allowed (the split of an angle
// into its rotation and tilt parts is not weighted and does not move the platform), and so are
// modes that grow more slowly than a doubling in 10 s (the workspace constraints and the limiter
// bound them); faster growth, or a Nyquist ringing, is rejected.
void check_closed_loop(const Prediction& prediction, const CondensedCost& cost, double ts) {
  Eigen::MatrixXd f = cost.f_xi;
  f.rightCols(kInputs) += cost.f_u;
  const Eigen::MatrixXd k = Eigen::MatrixXd(cost.h.ldlt().solve(f)).topRows(kInputs);  // Δu = −K ξ
  const Eigen::MatrixXd m = prediction.a_xi - prediction.b_xi * k;
  const lti::DiscreteStability s = lti::discrete_stability(m);
  // Well-behaved horizons leave a few modes within ~1e-4 of the unit circle (the unweighted angle
  // split, slow drifts the workspace constraints hold): only growth that doubles within 10 s counts.
  const double growth_limit = std::exp(std::log(2.0) * ts / 10.0);
  if (s.spectral_radius > growth_limit || s.nyquist_ringing > 0.5) {
    char radius[32];
    std::snprintf(radius, sizeof radius, "%.6f",
                  s.spectral_radius > growth_limit ? s.spectral_radius : s.nyquist_ringing);
    throw ParameterError("prediction_horizon",
                         "the unconstrained closed loop at Ts = " + short_number(ts) + " s " +
                             (s.spectral_radius > growth_limit ? "is unstable (doubles within 10 s"
                                                               : "rings at the Nyquist frequency (") +
                             ", pole |z| = " + radius + "); lengthen the horizons or raise r_weights");
  }
}

}  // namespace otolith::mpc

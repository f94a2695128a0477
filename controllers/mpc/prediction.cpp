#include "controllers/mpc/prediction.hpp"

namespace otolith::mpc {

Prediction build_prediction(const lti::StateSpaceMatrices& plant, const MpcSettings& s) {
  Prediction p;
  // Every input ramps from u(k−1) to u(k) over the first L loop ticks of the interval (Tr = L·dt)
  // and is held for the rest: ẋ = A x + B u, u̇ = w with w = Δu/Tr over Tr, discretized exactly
  // (ZOH on w of [[A, B], [0, 0]]): after Tr, x = Ad_r x + Bd_r u(k−1) + Γ_r w; then ZOH over
  // Ts − Tr. So x⁺ = Ad x + Bd u(k−1) + B1 Δu with B1 = Ad_h Γ_r/Tr + Bd_h.
  {
    const double tr = s.ramp_ticks * s.dt, th = s.ts - tr;
    lti::StateSpaceMatrices ramp;
    ramp.a = Eigen::MatrixXd::Zero(kStates + kInputs, kStates + kInputs);
    ramp.a.topLeftCorner(kStates, kStates) = plant.a;
    ramp.a.topRightCorner(kStates, kInputs) = plant.b;
    ramp.b = Eigen::MatrixXd::Zero(kStates + kInputs, kInputs);
    ramp.b.bottomRows(kInputs).setIdentity();
    ramp.c = Eigen::MatrixXd::Zero(1, kStates + kInputs);
    ramp.d = Eigen::MatrixXd::Zero(1, kInputs);
    const lti::StateSpaceMatrices ramp_d = lti::discretize_zoh(ramp, tr);
    Eigen::MatrixXd ah = Eigen::MatrixXd::Identity(kStates, kStates), bh = Eigen::MatrixXd::Zero(kStates, kInputs);
    if (th > 1e-12) {
      const lti::StateSpaceMatrices hold = lti::discretize_zoh(plant, th);
      ah = hold.a;
      bh = hold.b;
    }
    p.ad = ah * ramp_d.a.topLeftCorner(kStates, kStates);
    p.bd = ah * ramp_d.a.topRightCorner(kStates, kInputs) + bh;
    p.b1 = ah * ramp_d.b.topRows(kStates) / tr + bh;
  }

  // Augmented model ξ = (x, u(k−1)): ξ⁺ = Aξ ξ + Bξ Δu, y = Cξ ξ [T eq. 3.68–3.70].
  constexpr int kXi = kAugmentedStates;
  p.a_xi = Eigen::MatrixXd::Zero(kXi, kXi);
  p.b_xi = Eigen::MatrixXd::Zero(kXi, kInputs);
  p.c_xi = Eigen::MatrixXd::Zero(kOutputs, kXi);
  p.a_xi.topLeftCorner(kStates, kStates) = p.ad;
  p.a_xi.topRightCorner(kStates, kInputs) = p.bd;
  p.a_xi.bottomRightCorner(kInputs, kInputs).setIdentity();
  p.b_xi.topRows(kStates) = p.b1;
  p.b_xi.bottomRows(kInputs).setIdentity();
  // y at step i + 1 is C x(i+1) + D u_i, and u_i is ξ(i+1)'s last part: Cξ = [C D].
  p.c_xi.leftCols(kStates) = plant.c;
  p.c_xi.rightCols(kInputs) = plant.d;

  // Aξ^t and P_t = Cξ Aξ^t, t = 0..Hp.
  const int hp = s.hp, hu = s.hu;
  std::vector<Eigen::MatrixXd>& full = p.a_xi_power;
  std::vector<Eigen::MatrixXd> power(static_cast<std::size_t>(hp + 1));
  full.resize(static_cast<std::size_t>(hp + 1));
  full[0] = Eigen::MatrixXd::Identity(kXi, kXi);
  for (int t = 1; t <= hp; ++t) full[static_cast<std::size_t>(t)] = full[static_cast<std::size_t>(t - 1)] * p.a_xi;
  for (int t = 0; t <= hp; ++t) power[static_cast<std::size_t>(t)] = p.c_xi * full[static_cast<std::size_t>(t)];
  std::vector<Eigen::MatrixXd> pb(static_cast<std::size_t>(hp));
  for (int t = 0; t < hp; ++t) pb[static_cast<std::size_t>(t)] = power[static_cast<std::size_t>(t)] * p.b_xi;

  const int nu = kInputs * hu;
  p.variables = nu;
  p.theta = Eigen::MatrixXd::Zero(kOutputs * hp, nu);
  p.psi.resize(kOutputs * hp, kXi);
  for (int i = 1; i <= hp; ++i) {
    p.psi.middleRows(kOutputs * (i - 1), kOutputs) = power[static_cast<std::size_t>(i)];
    for (int j = 0; j < hu; ++j) {
      const int start = s.move_start[static_cast<std::size_t>(j)];
      if (start <= i - 1)
        p.theta.block(kOutputs * (i - 1), kInputs * j, kOutputs, kInputs) = pb[static_cast<std::size_t>(i - 1 - start)];
    }
  }
  p.lambda = Eigen::MatrixXd::Zero(nu, nu);
  p.ones = Eigen::MatrixXd::Zero(nu, kInputs);
  for (int j = 0; j < hu; ++j) {
    p.ones.block(kInputs * j, 0, kInputs, kInputs).setIdentity();
    for (int l = 0; l <= j; ++l) p.lambda.block(kInputs * j, kInputs * l, kInputs, kInputs).setIdentity();
  }
  return p;
}

}  // namespace otolith::mpc

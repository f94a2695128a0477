#include "controllers/mpc/cueing_plant.hpp"

namespace otolith::mpc {

namespace {
// N (3 × 8): ω̇ × r = −[r]× ω̇ with ω = (φ̇_r + φ̇_a, θ̇_r + θ̇_a, ψ̇) the rate inputs' sums, so the
// tangential term is N u̇.
Eigen::Matrix<double, 3, kInputs> tangential_map(const Eigen::Vector3d& r) {
  Eigen::Matrix3d cross;  // [r]×
  cross << 0.0, -r.z(), r.y(), r.z(), 0.0, -r.x(), -r.y(), r.x(), 0.0;
  Eigen::Matrix<double, 3, kInputs> rates = Eigen::Matrix<double, 3, kInputs>::Zero();
  rates(0, u::kRollRate) = rates(0, u::kRollTiltRate) = 1.0;
  rates(1, u::kPitchRate) = rates(1, u::kPitchTiltRate) = 1.0;
  rates(2, u::kYawRate) = 1.0;
  return -cross * rates;
}
}  // namespace

Eigen::MatrixXd head_state_shift(const vestibular::VestibularParameters& p, const Eigen::Vector3d& head_offset_m) {
  Eigen::MatrixXd s = Eigen::MatrixXd::Zero(kStates, kInputs);
  const Eigen::Matrix<double, 3, kInputs> n = tangential_map(head_offset_m);
  for (int axis = 0; axis < 3; ++axis) {
    const lti::StateSpaceMatrices o = vestibular::otolith_state_space(p.otolith[static_cast<std::size_t>(axis)]);
    s.block(x::kOtoliths + 2 * axis, 0, 2, kInputs) = o.b * n.row(axis);
  }
  return s;
}

lti::StateSpaceMatrices cueing_plant(const vestibular::VestibularParameters& p, const Eigen::Vector3d& head_offset_m) {
  lti::StateSpaceMatrices m;
  m.a = Eigen::MatrixXd::Zero(kStates, kStates);
  m.b = Eigen::MatrixXd::Zero(kStates, kInputs);
  m.c = Eigen::MatrixXd::Zero(kOutputs, kStates);
  m.d = Eigen::MatrixXd::Zero(kOutputs, kInputs);
  // The canals feel the total Euler rates: φ̇_r + φ̇_a, θ̇_r + θ̇_a, ψ̇
  // (docs/design/mpc.md#total-rates).
  const int rotation_input[3] = {u::kRollRate, u::kPitchRate, u::kYawRate};
  const int tilt_input[3] = {u::kRollTiltRate, u::kPitchTiltRate, -1};
  for (int axis = 0; axis < 3; ++axis) {
    const lti::StateSpaceMatrices c = vestibular::canal_state_space(p.canal[static_cast<std::size_t>(axis)]);
    const int s = x::kCanals + 3 * axis;
    m.a.block(s, s, 3, 3) = c.a;
    m.b.block(s, rotation_input[axis], 3, 1) = c.b;
    if (tilt_input[axis] >= 0) m.b.block(s, tilt_input[axis], 3, 1) = c.b;
    m.c.block(y::kFeltRollRate + axis, s, 1, 3) = c.c;
  }
  // Otolith inputs: f_x = a_x + g(θ_r + θ_a), f_y = a_y − g(φ_r + φ_a), f_z = a_z.
  for (int axis = 0; axis < 3; ++axis) {
    const lti::StateSpaceMatrices o = vestibular::otolith_state_space(p.otolith[static_cast<std::size_t>(axis)]);
    const int s = x::kOtoliths + 2 * axis;
    m.a.block(s, s, 2, 2) = o.a;
    m.b.block(s, u::kAx + axis, 2, 1) = o.b;
    if (axis == 0) {
      m.a.block(s, x::kPitchRotation, 2, 1) += kGravity * o.b;
      m.a.block(s, x::kPitchTilt, 2, 1) += kGravity * o.b;
    } else if (axis == 1) {
      m.a.block(s, x::kRollRotation, 2, 1) -= kGravity * o.b;
      m.a.block(s, x::kRollTilt, 2, 1) -= kGravity * o.b;
    }
    m.c.block(y::kFeltForceX + axis, s, 1, 2) = o.c;
    // The head offset's ω̇ × r = N u̇ in the states x_o − B_o N u (see the header).
    const Eigen::Matrix<double, 1, kInputs> n = tangential_map(head_offset_m).row(axis);
    m.b.block(s, 0, 2, kInputs) += o.a * o.b * n;
    m.d.row(y::kFeltForceX + axis) += o.c * o.b * n;
  }
  // Angles integrate their rates.
  m.b(x::kRollRotation, u::kRollRate) = 1.0;
  m.b(x::kPitchRotation, u::kPitchRate) = 1.0;
  m.b(x::kYaw, u::kYawRate) = 1.0;
  m.b(x::kRollTilt, u::kRollTiltRate) = 1.0;
  m.b(x::kPitchTilt, u::kPitchTiltRate) = 1.0;
  m.c(y::kRoll, x::kRollRotation) = m.c(y::kRoll, x::kRollTilt) = 1.0;
  m.c(y::kPitch, x::kPitchRotation) = m.c(y::kPitch, x::kPitchTilt) = 1.0;
  m.c(y::kYaw, x::kYaw) = 1.0;
  // Positions and velocities.
  for (int axis = 0; axis < 3; ++axis) {
    const int pos = x::kPx + 2 * axis;
    m.a(pos, pos + 1) = 1.0;
    m.b(pos + 1, u::kAx + axis) = 1.0;
    m.c(y::kPx + 2 * axis, pos) = 1.0;
    m.c(y::kPx + 2 * axis + 1, pos + 1) = 1.0;
  }
  return m;
}

lti::StateSpaceMatrices vestibular_plant(const vestibular::VestibularParameters& p) {
  lti::StateSpaceMatrices m;
  m.a = Eigen::MatrixXd::Zero(15, 15);
  m.b = Eigen::MatrixXd::Zero(15, 6);
  m.c = Eigen::MatrixXd::Zero(6, 15);
  m.d = Eigen::MatrixXd::Zero(6, 6);
  for (int axis = 0; axis < 3; ++axis) {
    const lti::StateSpaceMatrices o = vestibular::otolith_state_space(p.otolith[static_cast<std::size_t>(axis)]);
    m.a.block(2 * axis, 2 * axis, 2, 2) = o.a;
    m.b.block(2 * axis, axis, 2, 1) = o.b;
    m.c.block(axis, 2 * axis, 1, 2) = o.c;
    const lti::StateSpaceMatrices c = vestibular::canal_state_space(p.canal[static_cast<std::size_t>(axis)]);
    m.a.block(6 + 3 * axis, 6 + 3 * axis, 3, 3) = c.a;
    m.b.block(6 + 3 * axis, 3 + axis, 3, 1) = c.b;
    m.c.block(3 + axis, 6 + 3 * axis, 1, 3) = c.c;
  }
  return m;
}

}  // namespace otolith::mpc

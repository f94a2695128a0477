// The MPC's plant [T §3.2.5.3–3.2.5.4, eq. 3.57, 3.66–3.74], docs/design/mpc.md#plant: the linear
// vestibular system driven by the platform's motion, plus the platform's kinematics.
//   inputs u (8):   φ̇_r θ̇_r ψ̇ a_x a_y a_z φ̇_a θ̇_a   (rotation rates, accelerations, tilt rates)
//   states x (26):  canals 3×3, otoliths 3×2, angles φ_r θ_r ψ φ_a θ_a, (p, v) for x y z
//   outputs y (15): ω̂x ω̂y ω̂z f̂x f̂y f̂z φ θ ψ px vx py vy pz vz   (φ = φ_r + φ_a, θ = θ_r + θ_a)
// The canals are driven by the total Euler rates (φ̇_r + φ̇_a, θ̇_r + θ̇_a, ψ̇): the driver feels the
// sum, a tilt rate under threshold on top of a rotation is felt. The tilt angles drive the
// otoliths: f = (a_x + g θ, a_y − g φ, a_z) (small angles, −g removed).
// With a head offset r (the simulator driver's head vs the platform origin, body axes) the otoliths
// feel f + ω̇ × r as the evaluator does (controllers/evaluation/perception.cpp; the centripetal
// ω × (ω × r) is second order and left out), ω ≈ the total Euler rates, which are inputs: with the
// otolith x_o' = A_o x_o + B_o f and f = f0 + N u̇ (N = −[r]× · the rates' rows), the otolith states
// are x_o − B_o N u (head_state_shift), driven by A_o B_o N u, and f̂ gains D = C_o B_o N
// (docs/design/mpc.md#head-offset). r = 0: D = 0, the thesis' plant.
#pragma once

#include <Eigen/Dense>

#include "controllers/lti/discretize.hpp"
#include "controllers/vestibular/vestibular_model.hpp"

namespace otolith::mpc {

inline constexpr int kInputs = 8;
inline constexpr int kStates = 26;
inline constexpr int kOutputs = 15;
/// The seven outputs that are bounded by the workspace: φ θ ψ px vx py vy pz vz (indices 6..14).
inline constexpr int kFirstConstrainedOutput = 6;
inline constexpr int kConstrainedOutputs = 9;

namespace u {  // input indices
inline constexpr int kRollRate = 0, kPitchRate = 1, kYawRate = 2, kAx = 3, kAy = 4, kAz = 5, kRollTiltRate = 6,
                     kPitchTiltRate = 7;
}
namespace x {  // state indices
inline constexpr int kCanals = 0, kOtoliths = 9, kRollRotation = 15, kPitchRotation = 16, kYaw = 17, kRollTilt = 18,
                     kPitchTilt = 19, kPx = 20, kVx = 21, kPy = 22, kVy = 23, kPz = 24, kVz = 25;
}
namespace y {  // output indices
inline constexpr int kFeltRollRate = 0, kFeltForceX = 3, kRoll = 6, kPitch = 7, kYaw = 8, kPx = 9, kVx = 10, kPy = 11,
                     kVy = 12, kPz = 13, kVz = 14;
}

/// Continuous plant (A, B, C, D; D ≠ 0 on f̂ from the rates when head_offset_m ≠ 0).
lti::StateSpaceMatrices cueing_plant(const vestibular::VestibularParameters& p,
                                     const Eigen::Vector3d& head_offset_m = Eigen::Vector3d::Zero());

/// S of the plant's change of variables: the otoliths' states of the platform's motion are the
/// plant's x + S u (zero but for the otolith rows; zero for r = 0).
Eigen::MatrixXd head_state_shift(const vestibular::VestibularParameters& p, const Eigen::Vector3d& head_offset_m);

/// The vestibular system alone (15 states; inputs f − f_rest (3) then ω (3); outputs f̂ (3), ω̂ (3)),
/// the model through which the vehicle's motion is felt for the references.
lti::StateSpaceMatrices vestibular_plant(const vestibular::VestibularParameters& p);

}  // namespace otolith::mpc

// Reference frames and the kinematics of specific force [T §3.2.1], docs/design/frames.md.
// Axes x forward, y right, z down; Euler angles (roll φ, pitch θ, yaw ψ).
#pragma once

#include <Eigen/Dense>

#include "controllers/core/types.hpp"

namespace otolith::frames {

using Mat3 = Eigen::Matrix3d;

/// Elementary rotations of [T eq. 3.5-3.7]: they map inertial components to the rotated frame.
Mat3 rotation_x(double roll_rad);
Mat3 rotation_y(double pitch_rad);
Mat3 rotation_z(double yaw_rad);

/// L = Rx(φ)·Ry(θ)·Rz(ψ): inertial -> body components [T eq. 3.8].
Mat3 inertial_to_body(const Vec3& euler);

/// R(φ, θ) of [T eq. 3.11]: body rates ω = R·β̇ from Euler rates β̇.
Mat3 euler_rate_to_body_rate(const Vec3& euler);

/// Body rates from Euler rates, ω = R(φ,θ)·β̇.
Vec3 body_rates(const Vec3& euler, const Vec3& euler_rate);

/// Euler rates from body rates, β̇ = R⁻¹ω (singular at θ = ±90°, far outside any platform).
Vec3 euler_rates(const Vec3& euler, const Vec3& body_rate);

/// Body angular acceleration ω̇ = d/dt(R(β)·β̇) = R·β̈ + Ṙ·β̇.
Vec3 body_angular_acceleration(const Vec3& euler, const Vec3& euler_rate, const Vec3& euler_acceleration);

/// Specific force f = L·(a − g) in body axes, from the inertial acceleration a and the attitude
/// (exact form of [T eq. 3.13]: f = (a_x + g sinθ, a_y − g cosθ sinφ, a_z − g cosθ cosφ) when a is
/// already in body axes and ψ = 0).
Vec3 specific_force(const Vec3& inertial_acceleration, const Vec3& euler);

/// Small-angle specific force [T eq. 3.14]: f ≈ (a_x + gθ, a_y − gφ, a_z − g).
Vec3 specific_force_small_angle(const Vec3& acceleration, const Vec3& euler);

/// Specific force at a point displaced by r (body axes) from the reference point:
/// f_head = f_ref + ω̇ × r + ω × (ω × r).
Vec3 transfer_specific_force(const Vec3& specific_force_ref, const Vec3& angular_velocity,
                             const Vec3& angular_acceleration, const Vec3& offset);

}  // namespace otolith::frames

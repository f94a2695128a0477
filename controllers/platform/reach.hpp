// What a hexapod reaches, against a per-DOF box: single-DOF reach, the box's tightest corner, and
// the actuator limits that make the legs contain a box (the default rig's derivation). No I/O.
#pragma once

#include "controllers/kinematics/hexapod.hpp"
#include "controllers/platform/workspace.hpp"

namespace otolith::platform {

/// Smallest distance of any leg to a stroke end at `pose`, as a fraction of the stroke
/// (negative outside), and which leg.
struct StrokeMargin {
  double fraction = 0.0;
  std::size_t leg = 0;  ///< 0-based
  bool at_max = false;  ///< the nearest end is the extended one
};
StrokeMargin stroke_margin(const kinematics::HexapodGeometry& g, const kinematics::Vec6& pose);

/// The largest single-DOF excursion from neutral (others at zero) with every leg within its
/// stroke, by bisection, in the given direction (+1 or −1); capped at `cap` (m or rad).
double single_dof_reach(const kinematics::HexapodGeometry& g, Dof dof, int direction, double cap);

/// The box's corner (64 of them: every DOF at its min or max) with the smallest stroke margin.
struct CornerReport {
  kinematics::Vec6 pose = kinematics::Vec6::Zero();
  StrokeMargin margin;
};
CornerReport tightest_corner(const kinematics::HexapodGeometry& g, const WorkspaceLimits& box);

/// Worst leg length range over the box: corners and a 5⁶ grid of its interior.
struct LengthRange {
  double min_m = 0.0, max_m = 0.0;
};
LengthRange box_length_range(const kinematics::HexapodGeometry& g, const WorkspaceLimits& box);

/// Worst leg speed and acceleration when every DOF may use its box rate and acceleration limits,
/// over the box's corners and the neutral pose: max_i Σ_j |J_ij|·v_j and
/// max_i (Σ_j |J_ij|·a_j + max over the rate corners |J̇q̇|_i).
struct RateNeed {
  double velocity_m_s = 0.0, acceleration_m_s2 = 0.0;
};
RateNeed box_rate_need(const kinematics::HexapodGeometry& g, const WorkspaceLimits& box);

/// Actuator limits that contain `box`: stroke from box_length_range() with `end_margin` of the
/// stroke added at each end, speed and acceleration from box_rate_need().
kinematics::ActuatorLimits fit_actuator(const kinematics::HexapodGeometry& joints, const WorkspaceLimits& box,
                                        double end_margin = 0.01);

}  // namespace otolith::platform

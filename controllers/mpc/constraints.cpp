#include "controllers/mpc/constraints.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include "controllers/kinematics/hexapod.hpp"
#include "controllers/platform/safety_limiter.hpp"

namespace otolith::mpc {
namespace {
constexpr double kDeg = 3.14159265358979323846 / 180.0;
// The felt-sign bound before the car's felt onset, as a share of the threshold: 1 / (1 − e⁻¹).
constexpr double kRunUpShare = 1.0 / (1.0 - 0.36787944117144233);

// The largest s (workspace_margin ≤ s ≤ 20) for which J stays conditioned (reciprocal condition ≥
// 1.25 × the limiter's guard) at every corner of the box with its translations scaled by s and its
// angles by workspace_margin: beyond it, the leg-space limiter refuses steps that condition J
// worse (measured: the shipped weights drove sway to 2.3 m in steady-corner, where it froze).
// Bisection; the corners of the translation box are where its worst conditioning was found (a
// random search over the box's interior found none worse).
double conditioned_translation_scale(const cueing::CueingContext& context, double margin) {
  const double floor = 1.25 * platform::kLegSpaceMinRcond;
  auto worst = [&](double scale) {
    double w = 1.0;
    for (int corner = 0; corner < 64; ++corner) {
      kinematics::Vec6 q;
      for (int d = 0; d < 6; ++d) {
        const platform::DofLimits& lim = context.limits.dof[static_cast<std::size_t>(d)];
        q(d) = (d < 3 ? scale : margin) * ((corner >> d) & 1 ? lim.position_max : lim.position_min);
      }
      w = std::min(w, kinematics::jacobian(context.hexapod, q).partialPivLu().rcond());
    }
    return w;
  };
  double lo = margin, hi = 20.0;
  if (worst(lo) < floor) return margin;
  if (worst(hi) >= floor) return hi;
  for (int i = 0; i < 40; ++i) {
    const double mid = 0.5 * (lo + hi);
    (worst(mid) >= floor ? lo : hi) = mid;
  }
  return lo;
}

}  // namespace

void ConstraintRows::configure(const Prediction& prediction, const MpcSettings& s,
                               const cueing::CueingContext& context) {
  settings_ = &s;
  const auto& l = context.limits;
  const int hc = s.hc, hu = s.hu, nu = prediction.variables;
  const bool legs = platform::enforces_legs(context.workspace);
  RowLayout& layout = layout_;
  layout = RowLayout{};
  actuator_translation_scale_ = 0.0;

  // Workspace rows of one step: the nine constrained outputs, then the tilt octagon's faces.
  const int octagon_rows = s.vertical_tilt_radius > 0.0 ? 4 : 0;
  layout.rows_per_step = kConstrainedOutputs + octagon_rows;
  Eigen::MatrixXd g = Eigen::MatrixXd::Zero(layout.rows_per_step, kOutputs);
  for (int r = 0; r < kConstrainedOutputs; ++r) g(r, kFirstConstrainedOutput + r) = 1.0;
  for (int r = kConstrainedOutputs; r < layout.rows_per_step; ++r) {
    const double angle = (22.5 + 45.0 * (r - kConstrainedOutputs)) * kDeg;
    g(r, y::kRoll) = std::cos(angle);
    g(r, y::kPitch) = std::sin(angle);
  }
  // Braking rows v + s_i·p per translation and secant i of the limiter's braking curve (see their
  // bounds below).
  const int braking_segments = s.braking_segments;
  layout.braking_rows = 3 * braking_segments;
  const int position_outputs[3] = {y::kPx, y::kPy, y::kPz}, velocity_outputs[3] = {y::kVx, y::kVy, y::kVz};
  std::array<std::vector<platform::BrakingSecant>, 3> secants;
  Eigen::MatrixXd gb = Eigen::MatrixXd::Zero(layout.braking_rows, kOutputs);
  for (int axis = 0; axis < 3 && braking_segments > 0; ++axis) {
    secants[static_cast<std::size_t>(axis)] = platform::braking_secants(
        s.y_max(4 + 2 * axis), context.limiter.braking_fraction * l.dof[static_cast<std::size_t>(axis)].acceleration,
        braking_segments);
    for (int i = 0; i < braking_segments; ++i) {
      const int r = braking_segments * axis + i;
      gb(r, velocity_outputs[axis]) = 1.0;
      gb(r, position_outputs[axis]) = secants[static_cast<std::size_t>(axis)][static_cast<std::size_t>(i)].slope;
    }
  }
  // Input rows of one move: the inputs, then the total roll and pitch rates, then the body rates
  // (set by set_body_rate_rows; at neutral the total Euler rates).
  Eigen::MatrixXd gu = Eigen::MatrixXd::Zero(RowLayout::kInputRows, kInputs);
  gu.topRows(kInputs).setIdentity();
  gu(kInputs, u::kRollRate) = gu(kInputs, u::kRollTiltRate) = 1.0;
  gu(kInputs + 1, u::kPitchRate) = gu(kInputs + 1, u::kPitchTiltRate) = 1.0;
  Eigen::MatrixXd gt = Eigen::MatrixXd::Zero(3, kInputs);  // the total Euler rates (φ̇, θ̇, ψ̇)
  gt(0, u::kRollRate) = gt(0, u::kRollTiltRate) = 1.0;
  gt(1, u::kPitchRate) = gt(1, u::kPitchTiltRate) = 1.0;
  gt(2, u::kYawRate) = 1.0;
  gu.bottomRows(3) = gt;

  // The layout.
  layout.workspace_first = 0;
  layout.workspace_steps = hc;
  layout.inputs_first = layout.rows_per_step * hc;
  layout.moves = hu;
  layout.braking_first = layout.inputs_first + RowLayout::kInputRows * hu;
  layout.braking_stride = std::max(1, static_cast<int>(std::lround(s.braking_interval_s / s.ts)));
  layout.braking_steps = layout.braking_rows > 0 ? hc / layout.braking_stride : 0;
  if (layout.braking_rows > 0 && layout.braking_steps < 1)
    throw ParameterError("braking_constraint_interval_s",
                         "must not exceed the constraint horizon (" + short_number(hc * s.ts) + " s)");
  layout.legs_first = layout.braking_first + layout.braking_rows * layout.braking_steps;
  layout.leg_stride = std::max(1, static_cast<int>(std::lround(s.leg_interval_s / s.ts)));
  layout.leg_steps = legs ? hc / layout.leg_stride : 0;
  if (legs && layout.leg_steps < 1)
    throw ParameterError("leg_constraint_interval_s",
                         "must not exceed the constraint horizon (" + short_number(hc * s.ts) + " s)");
  layout.false_cue_first = layout.legs_first + 6 * layout.leg_steps;
  layout.false_cue_steps = s.slacks() / 3;
  layout.total = layout.false_cue_first + 6 * layout.false_cue_steps;

  // A: the workspace and braking rows from Θ, their free response from Ψ; the input rows from Λ.
  // (The leg rows are set by LegRows.)
  constexpr int kXi = kAugmentedStates;
  const Eigen::MatrixXd& theta = prediction.theta;
  const Eigen::MatrixXd& psi = prediction.psi;
  // The moves are A's first nu columns, the false-cue slacks the rest.
  a_ = Eigen::MatrixXd::Zero(layout.total, nu + s.slacks());
  Eigen::MatrixXd psi_c(layout.inputs_first, kXi);
  for (int i = 1; i <= hc; ++i) {
    a_.block(layout.workspace_row(i - 1), 0, layout.rows_per_step, nu) =
        g * theta.middleRows(kOutputs * (i - 1), kOutputs);
    psi_c.middleRows(layout.workspace_row(i - 1), layout.rows_per_step) =
        g * psi.middleRows(kOutputs * (i - 1), kOutputs);
  }
  psi_workspace_rows_.assign(psi_c);
  {
    Eigen::MatrixXd psi_b(layout.braking_rows * layout.braking_steps, kXi);
    for (int k = 0; k < layout.braking_steps; ++k) {
      const int step = layout.braking_step(k);
      a_.block(layout.braking_row(k), 0, layout.braking_rows, nu) = gb * theta.middleRows(kOutputs * step, kOutputs);
      psi_b.middleRows(layout.braking_rows * k, layout.braking_rows) = gb * psi.middleRows(kOutputs * step, kOutputs);
    }
    psi_brake_rows_.assign(psi_b);
    psi_brake_xi_ = Eigen::VectorXd::Zero(layout.braking_rows * layout.braking_steps);
  }
  euler_rates_.resize(3 * hu, nu);
  body_map_.assign(static_cast<std::size_t>(hu), Eigen::Matrix3d::Identity());
  for (int j = 0; j < hu; ++j) {
    a_.block(layout.input_row(j, 0), 0, RowLayout::kInputRows, nu) =
        gu * prediction.lambda.middleRows(kInputs * j, kInputs);
    euler_rates_.middleRows(3 * j, 3) = gt * prediction.lambda.middleRows(kInputs * j, kInputs);
  }
  // The false-cue rows: f̂ at the step, ∓ its slack.
  psi_false_cue_.resize(3 * layout.false_cue_steps, kXi);
  psi_false_cue_xi_ = Eigen::VectorXd::Zero(3 * layout.false_cue_steps);
  for (int k = 0; k < layout.false_cue_steps; ++k) {
    const int step = s.false_cue_steps[static_cast<std::size_t>(k)];
    for (int axis = 0; axis < 3; ++axis) {
      const Eigen::Index out = prediction.row(step, y::kFeltForceX + axis);
      const int row = layout.false_cue_row(k, axis), slack = nu + 3 * k + axis;
      a_.block(row, 0, 2, nu) = theta.row(out).replicate(2, 1);
      a_(row, slack) = -1.0;
      a_(row + 1, slack) = 1.0;
      psi_false_cue_.row(3 * k + axis) = psi.row(out);
    }
  }

  // One workspace step's bounds.
  step_min_.resize(layout.rows_per_step);
  step_max_.resize(layout.rows_per_step);
  step_min_.head<kConstrainedOutputs>() = s.y_min;
  step_max_.head<kConstrainedOutputs>() = s.y_max;
  if (!platform::enforces_box(context.workspace)) {
    // actuators: the positions within the box's scaled by actuator_translation_scale_
    // (docs/design/mpc.md), the angles and velocities within the box's.
    actuator_translation_scale_ = conditioned_translation_scale(context, s.workspace_margin);
    const int pose_rows[3] = {3, 5, 7};  // px py pz among the constrained outputs
    for (int k = 0; k < 3; ++k) {
      step_min_(pose_rows[k]) = actuator_translation_scale_ * l.dof[static_cast<std::size_t>(k)].position_min;
      step_max_(pose_rows[k]) = actuator_translation_scale_ * l.dof[static_cast<std::size_t>(k)].position_max;
    }
  }
  const double face = s.vertical_tilt_radius * std::cos(22.5 * kDeg);
  for (int r = kConstrainedOutputs; r < layout.rows_per_step; ++r) {
    step_min_(r) = -face;
    step_max_(r) = face;
  }
  // The safety limiter's braking curve (safety_limiter.cpp): after each tick the velocity towards a
  // bound must let the axis stop before it at b = braking_fraction·a_max from the farthest point the
  // tick can reach, v ≤ √(2b·(p_max − p − v·dt − ½a_max·dt²)). Here, every
  // braking_constraint_interval_s over Hc, with the MPC's own position bound (inside the limiter's
  // by workspace_margin) less a_max·dt² as P: v² ≤ 2b·(P − p), the parabola replaced by its secants
  // (platform::braking_secants), v ≤ v_i + s_i·(P − p − d_i), i.e. v + s_i·p ≤ v_i + s_i·(P − d_i),
  // and towards the lower bound the same row ≥ −v_i + s_i·(P_min + d_i). Secants of a concave curve
  // lie under it: inside the limiter's law wherever they bind (the velocity bound covers the rest);
  // at rest anywhere within the bounds every row holds.
  brake_min_.resize(layout.braking_rows);
  brake_max_.resize(layout.braking_rows);
  for (int axis = 0; axis < 3; ++axis) {
    const double reach = l.dof[static_cast<std::size_t>(axis)].acceleration * s.dt * s.dt;
    const double top = step_max_(3 + 2 * axis) - reach, bottom = step_min_(3 + 2 * axis) + reach;
    for (int i = 0; i < braking_segments; ++i) {
      const platform::BrakingSecant& c = secants[static_cast<std::size_t>(axis)][static_cast<std::size_t>(i)];
      const int r = braking_segments * axis + i;
      brake_max_(r) = c.v0 + c.slope * (top - c.d0);
      brake_min_(r) = -c.v0 + c.slope * (bottom + c.d0);
    }
  }

  lower_ = Eigen::VectorXd::Zero(layout.total);
  upper_ = Eigen::VectorXd::Zero(layout.total);
  lower_plain_ = Eigen::VectorXd::Zero(layout.total);
  upper_plain_ = Eigen::VectorXd::Zero(layout.total);
  psi_xi_ = Eigen::VectorXd::Zero(layout.inputs_first);
}

void ConstraintRows::set_state_bounds(const Eigen::VectorXd& xi, const Input& u_applied) {
  const MpcSettings& s = *settings_;
  const RowLayout& layout = layout_;
  const int per_step = layout.rows_per_step;
  psi_workspace_rows_.multiply(xi, psi_xi_);
  for (int i = 0; i < layout.workspace_steps; ++i) {
    lower_.segment(layout.workspace_row(i), per_step) = step_min_ - psi_xi_.segment(per_step * i, per_step);
    upper_.segment(layout.workspace_row(i), per_step) = step_max_ - psi_xi_.segment(per_step * i, per_step);
  }
  if (layout.braking_steps > 0) {
    psi_brake_rows_.multiply(xi, psi_brake_xi_);
    for (int k = 0; k < layout.braking_steps; ++k) {
      const int row = layout.braking_row(k), n = layout.braking_rows;
      lower_.segment(row, n) = brake_min_ - psi_brake_xi_.segment(n * k, n);
      upper_.segment(row, n) = brake_max_ - psi_brake_xi_.segment(n * k, n);
    }
  }
  for (int j = 0; j < layout.moves; ++j) {
    lower_.segment<kInputs>(layout.input_row(j, 0)) = s.u_min - u_applied;
    upper_.segment<kInputs>(layout.input_row(j, 0)) = s.u_max - u_applied;
  }
}

void ConstraintRows::set_body_rate_rows(const Eigen::VectorXd& attitude) {
  for (int j = 0; j < layout_.moves; ++j) {
    const double phi = attitude(2 * j), theta = attitude(2 * j + 1);
    Eigen::Matrix3d& r = body_map_[static_cast<std::size_t>(j)];
    // R(φ, θ) (docs/design/frames.md#body-rates)
    r << 1.0, 0.0, -std::sin(theta), 0.0, std::cos(phi), std::sin(phi) * std::cos(theta), 0.0, -std::sin(phi),
        std::cos(phi) * std::cos(theta);
    a_.block(layout_.body_rate_row(j, 0), 0, 3, euler_rates_.cols()).noalias() = r * euler_rates_.middleRows<3>(3 * j);
  }
}

// A yaw while the cab is tilted is felt in roll and pitch (ω_x = φ̇ − ψ̇ sin θ, ω_y = θ̇ cos φ +
// ψ̇ sin φ cos θ). The body-rate rows make the tilts take that share back while the yaw lasts, but
// when the yaw stops at its bound (200 °/s²: 0.18 s from 36 °/s) the share goes with it faster
// than the tilts (15 °/s²) can follow, and the three rows of a move, sharing the yaw, left no
// feasible point: the step was solved with the rows about neutral and the share was felt (issue 24:
// held-out braking-into-turn with a real car's pedal lags, 11 samples in roll and pitch;
// docs/design/mpc.md#the-yaws-share-of-roll-and-pitch).
void ConstraintRows::set_yaw_leak_bounds(const Input& u_applied) {
  const MpcSettings& s = *settings_;
  if (!(s.yaw_tilt_leak > 0.0)) return;
  const double present = u_applied(u::kYawRate), step = s.du_max(u::kYawRate);
  for (int j = 0; j < layout_.moves; ++j) {
    const Eigen::Matrix3d& r = body_map_[static_cast<std::size_t>(j)];
    const double coupling = std::max(std::abs(r(0, 2)), std::abs(r(1, 2)));
    if (coupling * s.u_max(u::kYawRate) <= s.yaw_tilt_leak) continue;  // the inputs' own bound is tighter
    const double cap = s.yaw_tilt_leak / coupling, reach = (j + 1) * step;
    const int row = layout_.input_row(j, u::kYawRate);
    lower_(row) = std::max(lower_(row), std::min(-cap, present + reach) - present);
    upper_(row) = std::min(upper_(row), std::max(cap, present - reach) - present);
  }
}

Eigen::MatrixXd ConstraintRows::euler_rate_rows(int move) const {
  Eigen::MatrixXd rows = Eigen::MatrixXd::Zero(3, a_.cols());
  rows.leftCols(euler_rates_.cols()) = euler_rates_.middleRows<3>(3 * move);
  return rows;
}

// Bounds of the total roll and pitch rates at each move (rows after the inputs'): within the tilt
// limit where the vehicle's own rate over the move's steps stays under the canal threshold (no
// rotation may be felt), else between zero and the vehicle's rate widened by that limit. Then the
// felt rotation (rotation_felt_fraction, docs/design/mpc.md): the body rates ω_j = R(φ̄_j, θ̄_j)·β̇_j
// of each move (issue 24: with the cab pitched a yaw is felt in roll, ω_x = φ̇ − ψ̇ sin θ) within
// what the canal guard of that axis allows (held from now, and held for Ts then stopped), for the
// felt band the car's felt rate over the move's steps gives:
// ±rotation_felt_fraction·threshold where the car's is under the threshold,
// [−rotation_felt_fraction·threshold, rotation_cue_fraction·the car's] where it is perceived
// positive (and mirrored).
// The present canal state is the guard's (the platform's body rates at the loop rate), so a canal
// adapted to one direction narrows the other side. The first move's band also holds over the loop
// ticks it commits, before the guard's first instant (`ticks`, tick_canals.hpp). Everything relaxed by what the moves
// can change from the present rate on that row (for a body rate, R_j's row against each Euler rate's reach).
void ConstraintRows::set_rate_bounds(const Input& u_applied, const Eigen::VectorXd& vehicle_rate,
                                     const Eigen::VectorXd& reference,
                                     const std::array<vestibular::CanalTiltGuard, 3>& canals, const TickCanals* ticks) {
  const MpcSettings& s = *settings_;
  has_tick_bounds_ = ticks != nullptr && s.rotation_felt_fraction > 0.0;
  const Eigen::Vector3d euler_present(u_applied(u::kRollRate) + u_applied(u::kRollTiltRate),
                                      u_applied(u::kPitchRate) + u_applied(u::kPitchTiltRate), u_applied(u::kYawRate));
  const Eigen::Vector3d euler_reach(s.du_max(u::kRollRate) + s.du_max(u::kRollTiltRate),
                                    s.du_max(u::kPitchRate) + s.du_max(u::kPitchTiltRate), s.du_max(u::kYawRate));
  for (int axis = 0; axis < 3; ++axis) {
    const int rot = axis == 0 ? u::kRollRate : axis == 1 ? u::kPitchRate : u::kYawRate;
    const int tilt = axis == 0 ? u::kRollTiltRate : axis == 1 ? u::kPitchTiltRate : -1;
    const double present = u_applied(rot) + (tilt >= 0 ? u_applied(tilt) : 0.0);
    const double reach = s.du_max(rot) + (tilt >= 0 ? s.du_max(tilt) : 0.0);
    const double threshold = s.canal_threshold(axis), felt_limit = s.rotation_felt_fraction * threshold;
    for (int j = 0; j < s.hu; ++j) {
      const int first = s.move_start[static_cast<std::size_t>(j)];
      const int end = j + 1 < s.hu ? s.move_start[static_cast<std::size_t>(j + 1)] : s.hp;
      if (tilt >= 0) {
        const double limit = s.total_rate_limit(axis), platform = s.u_max(rot) + s.u_max(tilt);
        double w_lo = 0.0, w_hi = 0.0, peak = 0.0;
        for (int i = first; i < end; ++i) {
          const double w = vehicle_rate(3 * i + axis);
          w_lo = std::min(w_lo, w);
          w_hi = std::max(w_hi, w);
          peak = std::max(peak, std::abs(w));
        }
        if (peak <= threshold) w_lo = w_hi = 0.0;
        double lo = std::max(w_lo - limit, -platform), hi = std::min(w_hi + limit, platform);
        lo = std::min(lo, present + (j + 1) * reach);
        hi = std::max(hi, present - (j + 1) * reach);
        lower_(layout_.total_rate_row(j, axis)) = lo - present;
        upper_(layout_.total_rate_row(j, axis)) = hi - present;
      }
      // The body rate ω_axis of move j.
      const int body_row = layout_.body_rate_row(j, axis);
      double b_lo = -kNoBound, b_hi = kNoBound;
      if (s.rotation_felt_fraction > 0.0) {
        double felt_lo = -1e300, felt_hi = 1e300;
        for (int i = first; i < end; ++i) {
          const double car = reference(6 * i + axis);
          felt_lo = std::max(felt_lo, std::min(-felt_limit, s.rotation_cue_fraction * car));
          felt_hi = std::min(felt_hi, std::max(felt_limit, s.rotation_cue_fraction * car));
        }
        vestibular::CanalTiltGuard::Interval band =
            canals[static_cast<std::size_t>(axis)].rate_interval(0.0, felt_lo, felt_hi);
        const Eigen::Matrix3d& r = body_map_[static_cast<std::size_t>(j)];
        const double body_present =
            r(axis, 0) * euler_present(0) + r(axis, 1) * euler_present(1) + r(axis, 2) * euler_present(2);
        const double body_reach = std::abs(r(axis, 0)) * euler_reach(0) + std::abs(r(axis, 1)) * euler_reach(1) +
                                  std::abs(r(axis, 2)) * euler_reach(2);
        b_lo = std::min(band.lo, body_present + (j + 1) * body_reach) - body_present;
        b_hi = std::max(band.hi, body_present - (j + 1) * body_reach) - body_present;
        if (j == 0 && has_tick_bounds_) {
          // The loop ticks this move commits, before the guard's first instant (tick_canals.hpp).
          const TickCanals::Interval near = ticks->rate_interval(axis, body_present, felt_lo, felt_hi);
          guard_lower_(axis) = b_lo;
          guard_upper_(axis) = b_hi;
          tick_lower_(axis) = std::min(std::max(band.lo, near.lo), body_present + body_reach) - body_present;
          tick_upper_(axis) = std::max(std::min(band.hi, near.hi), body_present - body_reach) - body_present;
        }
      }
      lower_(body_row) = b_lo;
      upper_(body_row) = b_hi;
    }
  }
}

bool ConstraintRows::tick_bounds_hold(const Eigen::VectorXd& x) const {
  if (!has_tick_bounds_) return true;
  constexpr double kTolerance = 1e-9;
  for (int axis = 0; axis < 3; ++axis) {
    const double rate = a_.row(layout_.body_rate_row(0, axis)).dot(x);
    if (tick_lower_(axis) > guard_lower_(axis) && rate < tick_lower_(axis) - kTolerance) return false;
    if (tick_upper_(axis) < guard_upper_(axis) && rate > tick_upper_(axis) + kTolerance) return false;
  }
  return true;
}

void ConstraintRows::apply_tick_bounds(bool on) {
  if (!has_tick_bounds_) return;
  for (int axis = 0; axis < 3; ++axis) {
    const int row = layout_.body_rate_row(0, axis);
    lower_(row) = on ? tick_lower_(axis) : guard_lower_(axis);
    upper_(row) = on ? tick_upper_(axis) : guard_upper_(axis);
  }
}

void ConstraintRows::keep_plain() {
  lower_plain_ = lower_;
  upper_plain_ = upper_;
}

void ConstraintRows::keep_plain_rows(int first, int count) {
  lower_plain_.segment(first, count) = lower_.segment(first, count);
  upper_plain_.segment(first, count) = upper_.segment(first, count);
}

// The false-cue rows (see the header): row 1 f̂ − s ≤ hi, row 2 f̂ + s ≥ lo, the free response taken
// off; a side without a bound (the car feels that direction: no false cue) gets none. The car's cue
// counts as felt beyond (1 + false_cue_margin)·τ: measured on bumpy-road (issue 24), a bump predicted
// at −0.31 m/s² 0.1 s ahead peaked at −0.27 under the 0.28 threshold, and the platform, free on that
// side, rendered −0.28; where a felt bump ends the platform's felt force lags the car's by 30 ms.
void ConstraintRows::set_false_cue_bounds(const Eigen::VectorXd& xi, const Eigen::VectorXd& reference) {
  const MpcSettings& s = *settings_;
  if (layout_.false_cue_steps == 0) return;
  psi_false_cue_xi_.noalias() = psi_false_cue_ * xi;
  for (int k = 0; k < layout_.false_cue_steps; ++k) {
    const int step = s.false_cue_steps[static_cast<std::size_t>(k)];
    for (int axis = 0; axis < 3; ++axis) {
      const double tau = s.otolith_threshold(axis), band = s.false_cue_fraction * tau,
                   car = reference(6 * step + 3 + axis), free = psi_false_cue_xi_(3 * k + axis);
      const double perceived = (1.0 + s.false_cue_margin(axis)) * tau;
      const int row = layout_.false_cue_row(k, axis);
      lower_(row) = -kNoBound;
      upper_(row) = car > perceived ? kNoBound : band - free;
      lower_(row + 1) = car < -perceived ? -kNoBound : -band - free;
      upper_(row + 1) = kNoBound;
    }
  }
}

void ConstraintRows::relax() {
  lower_ = lower_plain_;
  upper_ = upper_plain_;
}

// Felt-sign bounds on the surge and sway accelerations at each move: where the car's felt f̂x (f̂y)
// over the move's steps is beyond its threshold on one side, the platform's acceleration on that
// axis may not exceed felt_sign_fraction × the threshold on the other side (a cab accelerating
// against what the car does is felt as a wrong-sign cue: measured, the cab moving forward while the
// car brakes, to compensate the tilt its own rotation cue of the dive predicts over the horizon).
// Where the car's felt force over the move is still under the threshold on both sides, the test
// looks on over the next felt_sign_lag_steps (the otolith's τ_S): an acceleration is felt that long
// after it, so a run-up just before the car's onset is felt the wrong way once the car's cue is
// perceived (measured: full-throttle, the cab pre-positioned 0.17 m back at −1.3 m/s², felt
// −0.22 m/s² while the car's felt +0.4; issue 24).
// There the bound is the threshold / (1 − e⁻¹) (kRunUpShare): an acceleration held for at most τ_S
// before the car's onset is felt at most (1 − e⁻¹) of itself by then (the otolith's lag, mid-band gain
// ≈ 1), so the run-up stays under the threshold.
// Relaxed by what the moves can change from the present acceleration; where they still make the QP
// infeasible (the workspace needs that acceleration), the step is solved again without them.
bool ConstraintRows::set_felt_sign_bounds(const Input& u_applied, const Eigen::VectorXd& reference) {
  const MpcSettings& s = *settings_;
  if (s.felt_sign_fraction <= 0.0) return false;
  bool any = false;
  for (int axis = 0; axis < 2; ++axis) {
    const int in = u::kAx + axis;
    const double present = u_applied(in), threshold = s.otolith_threshold(axis),
                 allowed = s.felt_sign_fraction * threshold;
    auto extent = [&](int from, int to, double& lo, double& hi) {
      for (int i = from; i < to; ++i) {
        lo = std::min(lo, reference(6 * i + 3 + axis));
        hi = std::max(hi, reference(6 * i + 3 + axis));
      }
    };
    for (int j = 0; j < s.hu; ++j) {
      const int first = s.move_start[static_cast<std::size_t>(j)];
      const int end = j + 1 < s.hu ? s.move_start[static_cast<std::size_t>(j + 1)] : s.hp;
      double lo = 0.0, hi = 0.0, limit = allowed;
      extent(first, end, lo, hi);
      if (lo >= -threshold && hi <= threshold) {
        extent(end, std::min(s.hp, end + s.felt_sign_lag_steps(axis)), lo, hi);
        limit = std::max(allowed, kRunUpShare * threshold);
      }
      const int row = layout_.input_row(j, in);
      const double reach = (j + 1) * s.du_max(in);
      if (lo < -threshold && hi <= threshold) {
        upper_(row) = std::min(upper_(row), std::max(limit, present - reach) - present);
        any = true;
      }
      if (hi > threshold && lo >= -threshold) {
        lower_(row) = std::max(lower_(row), std::min(-limit, present + reach) - present);
        any = true;
      }
    }
  }
  return any;
}

}  // namespace otolith::mpc

#include "controllers/platform/reach.hpp"

#include <algorithm>
#include <cmath>

namespace otolith::platform {
using namespace kinematics;  // the hexapod's types and functions, below this room

StrokeMargin stroke_margin(const HexapodGeometry& g, const Vec6& pose) {
  const Vec6 l = leg_lengths(g, pose);
  const ActuatorLimits& a = g.actuator;
  const double stroke = a.max_length_m - a.min_length_m;
  StrokeMargin m;
  m.fraction = INFINITY;
  for (std::size_t i = 0; i < kLegCount; ++i) {
    const double li = l(static_cast<Eigen::Index>(i));
    const double up = (a.max_length_m - li) / stroke, down = (li - a.min_length_m) / stroke;
    const double here = std::min(up, down);
    if (!(here >= m.fraction)) m = {here, i, up < down};
  }
  return m;
}

double single_dof_reach(const HexapodGeometry& g, Dof dof, int direction, double cap) {
  auto inside = [&](double x) {
    Vec6 pose = Vec6::Zero();
    pose(static_cast<Eigen::Index>(dof)) = direction * x;
    return stroke_margin(g, pose).fraction >= 0.0;
  };
  // Walk out from neutral to the first pose outside the stroke, then bisect (the leg lengths are
  // not monotonic in a rotation far from neutral).
  constexpr int kSteps = 400;
  double lo = 0.0, hi = cap;
  for (int k = 1; k <= kSteps; ++k) {
    const double x = cap * k / kSteps;
    if (!inside(x)) {
      hi = x;
      break;
    }
    lo = x;
    if (k == kSteps) return cap;
  }
  for (int k = 0; k < 60; ++k) {
    const double mid = 0.5 * (lo + hi);
    (inside(mid) ? lo : hi) = mid;
  }
  return lo;
}

namespace {
Vec6 corner(const platform::WorkspaceLimits& box, unsigned bits) {
  Vec6 pose;
  for (std::size_t j = 0; j < kDofCount; ++j)
    pose(static_cast<Eigen::Index>(j)) = (bits >> j) & 1U ? box.dof[j].position_max : box.dof[j].position_min;
  return pose;
}
}  // namespace

CornerReport tightest_corner(const HexapodGeometry& g, const platform::WorkspaceLimits& box) {
  CornerReport worst;
  worst.margin.fraction = INFINITY;
  for (unsigned bits = 0; bits < 64; ++bits) {
    const Vec6 pose = corner(box, bits);
    const StrokeMargin m = stroke_margin(g, pose);
    if (m.fraction < worst.margin.fraction) worst = {pose, m};
  }
  return worst;
}

LengthRange box_length_range(const HexapodGeometry& g, const platform::WorkspaceLimits& box) {
  LengthRange r{INFINITY, -INFINITY};
  auto visit = [&](const Vec6& pose) {
    const Vec6 l = leg_lengths(g, pose);
    r.min_m = std::min(r.min_m, l.minCoeff());
    r.max_m = std::max(r.max_m, l.maxCoeff());
  };
  for (unsigned bits = 0; bits < 64; ++bits) visit(corner(box, bits));
  constexpr int n = 5;
  for (int k = 0; k < n * n * n * n * n * n; ++k) {
    Vec6 pose;
    int rest = k;
    for (std::size_t j = 0; j < kDofCount; ++j, rest /= n) {
      const double s = (rest % n) / double(n - 1);
      pose(static_cast<Eigen::Index>(j)) =
          box.dof[j].position_min + s * (box.dof[j].position_max - box.dof[j].position_min);
    }
    visit(pose);
  }
  return r;
}

RateNeed box_rate_need(const HexapodGeometry& g, const platform::WorkspaceLimits& box) {
  Vec6 v_max, a_max;
  for (std::size_t j = 0; j < kDofCount; ++j) {
    v_max(static_cast<Eigen::Index>(j)) = box.dof[j].velocity;
    a_max(static_cast<Eigen::Index>(j)) = box.dof[j].acceleration;
  }
  RateNeed need;
  auto visit = [&](const Vec6& pose) {
    const Mat6 j_abs = jacobian(g, pose).cwiseAbs();
    need.velocity_m_s = std::max(need.velocity_m_s, (j_abs * v_max).maxCoeff());
    Vec6 bias = Vec6::Zero();
    for (unsigned bits = 0; bits < 64; ++bits) {
      Vec6 rate;
      for (Eigen::Index j = 0; j < 6; ++j) rate(j) = (bits >> j) & 1U ? v_max(j) : -v_max(j);
      bias = bias.cwiseMax(velocity_product(g, pose, rate).cwiseAbs());
    }
    need.acceleration_m_s2 = std::max(need.acceleration_m_s2, (j_abs * a_max + bias).maxCoeff());
  };
  visit(Vec6::Zero());
  for (unsigned bits = 0; bits < 64; ++bits) visit(corner(box, bits));
  return need;
}

ActuatorLimits fit_actuator(const HexapodGeometry& joints, const platform::WorkspaceLimits& box, double end_margin) {
  const LengthRange range = box_length_range(joints, box);
  const double stroke = (range.max_m - range.min_m) / (1.0 - 2.0 * end_margin);
  const RateNeed need = box_rate_need(joints, box);
  return {range.min_m - end_margin * stroke, range.max_m + end_margin * stroke, need.velocity_m_s,
          need.acceleration_m_s2};
}

}  // namespace otolith::platform

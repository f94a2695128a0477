#include "controllers/vehicle/bicycle_model.hpp"

#include <algorithm>
#include <cmath>

namespace otolith::vehicle {

namespace {
// What a step holds constant, computed once per step: the steering angle's cosine and sine (the
// inputs are held over it) and the inverse mass and yaw inertia.
struct Held {
  double cd, sd, inv_mass, inv_inertia;
  Held(const BicycleParameters& p, const BicycleInputs& in)
      : cd(std::cos(in.steering_rad)),
        sd(std::sin(in.steering_rad)),
        inv_mass(1.0 / p.mass_kg),
        inv_inertia(1.0 / p.yaw_inertia_kg_m2) {}
};

BicycleMotion motion(const BicycleParameters& p, const BicycleState& s, const BicycleInputs& in, const Held& h,
                     BicycleState* derivative) {
  const double cd = h.cd, sd = h.sd;
  double fyf = 0.0, fyr = 0.0;
  const bool moving = s.vx > 1.0;
  if (moving) {
    const double inv_vx = 1.0 / s.vx;
    const double alpha_f = in.steering_rad - (s.vy + p.cog_to_front_m * s.yaw_rate) * inv_vx;
    const double alpha_r = -(s.vy - p.cog_to_rear_m * s.yaw_rate) * inv_vx;
    fyf = p.cornering_stiffness_front_n_rad * alpha_f;
    fyr = p.cornering_stiffness_rear_n_rad * alpha_r;
  }
  BicycleMotion m;
  m.ax = (in.force_front_n * cd - fyf * sd + in.force_rear_n) * h.inv_mass;
  m.ay = moving ? (in.force_front_n * sd + fyf * cd + fyr) * h.inv_mass : 0.0;
  m.yaw_rate = s.yaw_rate;
  if (derivative != nullptr) {
    derivative->vx = m.ax + s.yaw_rate * s.vy;
    derivative->vy = moving ? m.ay - s.yaw_rate * s.vx : 0.0;
    derivative->yaw_rate =
        moving ? (p.cog_to_front_m * (in.force_front_n * sd + fyf * cd) - p.cog_to_rear_m * fyr) * h.inv_inertia : 0.0;
  }
  return m;
}
}  // namespace

BicycleMotion bicycle_motion(const BicycleParameters& p, const BicycleState& s, const BicycleInputs& in,
                             BicycleState* derivative) {
  return motion(p, s, in, Held(p, in), derivative);
}

BicycleState bicycle_step(const BicycleParameters& p, const BicycleState& s, const BicycleInputs& in, double dt,
                          int substeps) {
  BicycleState x = s;
  const Held held(p, in);
  if (s.vx > 1.0) {
    // The lateral modes are stiff at low speed (eigenvalues about −(C_f + C_r)/(m v_x)): at least
    // as many substeps as keep h·ρ ≤ 1/2, ρ the largest absolute row sum of the (v_y, r) Jacobian (a
    // bound on its spectral radius; RK2 is stable for real hλ ≥ −2).
    const double cf = p.cornering_stiffness_front_n_rad, cr = p.cornering_stiffness_rear_n_rad;
    const double a = p.cog_to_front_m, b = p.cog_to_rear_m, v = s.vx, inv_v = 1.0 / v;
    const double coupling = std::abs(a * cf - b * cr) * inv_v;
    const double rho = std::max(((cf + cr) * inv_v + coupling) * held.inv_mass + v,
                                (coupling + (a * a * cf + b * b * cr) * inv_v) * held.inv_inertia);
    const double needed = std::ceil(2.0 * std::abs(dt) * rho);
    if (needed > substeps) substeps = static_cast<int>(std::min(needed, 1000.0));
  }
  const double h = dt / substeps;
  for (int i = 0; i < substeps; ++i) {
    BicycleState k1, k2;
    motion(p, x, in, held, &k1);
    const BicycleState mid{x.vx + 0.5 * h * k1.vx, x.vy + 0.5 * h * k1.vy, x.yaw_rate + 0.5 * h * k1.yaw_rate};
    motion(p, mid, in, held, &k2);
    x.vx = std::max(0.0, x.vx + h * k2.vx);
    x.vy += h * k2.vy;
    x.yaw_rate += h * k2.yaw_rate;
  }
  return x;
}

}  // namespace otolith::vehicle

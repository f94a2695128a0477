#include "controllers/mpc/tick_canals.hpp"

#include <algorithm>
#include <stdexcept>

#include "controllers/lti/discretize.hpp"

namespace otolith::mpc {

void TickCanals::configure(const vestibular::VestibularParameters& vestibular, double dt, int ticks, int ramp_ticks) {
  if (ticks < 1 || ramp_ticks < 1 || ramp_ticks > ticks)
    throw std::invalid_argument("TickCanals: 1 <= ramp_ticks <= ticks");
  for (std::size_t axis = 0; axis < 3; ++axis) {
    canal_[axis].assign(lti::discretize_zoh(vestibular::canal_state_space(vestibular.canal[axis]), dt));
    const Eigen::Matrix3d a = canal_[axis].a();
    const Eigen::Vector3d b = canal_[axis].b();
    const Eigen::Matrix<double, 1, 3> c = canal_[axis].c();
    std::vector<Tick>& out = ticks_[axis];
    out.assign(static_cast<std::size_t>(ticks), Tick{});
    // After k ticks: x_k = A^k x + Σ_{m<k} A^(k−1−m) B w_m; the impulse response C·A^j·B is advanced
    // from the newest tick backwards.
    Eigen::Matrix<double, 1, 3> c_a = c;
    for (int k = 1; k <= ticks; ++k) {
      c_a = (c_a * a).eval();
      Tick& t = out[static_cast<std::size_t>(k - 1)];
      t.c_a = c_a;
      Eigen::Matrix<double, 1, 3> c_aj = c;  // C·A^(k−1−m) for m = k − 1, k − 2, …
      for (int m = k - 1; m >= 0; --m) {
        const double impulse = c_aj.dot(b);
        t.held += impulse;
        t.ramp += impulse * std::min(1.0, static_cast<double>(m + 1) / ramp_ticks);
        c_aj = (c_aj * a).eval();
      }
      // The canal's response is positive over its first ticks (a band-pass whose fast pole is far
      // below the others): the division in rate_interval relies on it.
      if (!(t.ramp > 0.0)) throw std::invalid_argument("TickCanals: the canal's response to a ramp is not positive");
    }
  }
}

TickCanals::Interval TickCanals::rate_interval(int axis, double present, double felt_lo, double felt_hi) const {
  const auto a = static_cast<std::size_t>(axis);
  const Eigen::Vector3d& x = canal_[a].state();
  Interval r{-1e300, 1e300};
  for (const Tick& t : ticks_[a]) {
    const double without = t.c_a.dot(x) + present * (t.held - t.ramp);  // felt after the tick with r = 0
    const double lo = std::min(std::min(felt_lo, 0.0), without), hi = std::max(std::max(felt_hi, 0.0), without);
    r.lo = std::max(r.lo, (lo - without) / t.ramp);
    r.hi = std::min(r.hi, (hi - without) / t.ramp);
  }
  return r;  // each tick's interval contains 0, so their intersection does
}

void TickCanals::advance(const Eigen::Vector3d& body_rate) {
  if (!body_rate.allFinite()) return;  // the caller reports the error; the canals stay valid
  for (std::size_t axis = 0; axis < 3; ++axis) {
    Eigen::Matrix<double, 1, 1> u;
    u(0) = body_rate(static_cast<Eigen::Index>(axis));
    canal_[axis].step(u);
  }
}

void TickCanals::reset() {
  for (auto& c : canal_) c.reset();
}

double TickCanals::felt(int axis) const {
  return canal_[static_cast<std::size_t>(axis)].output(Eigen::Matrix<double, 1, 1>::Zero())(0);
}

}  // namespace otolith::mpc

#include "controllers/vestibular/canal_guard.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "controllers/frames/frames.hpp"
#include "controllers/lti/discretize.hpp"

namespace otolith::vestibular {

CanalTiltGuard::CanalTiltGuard(const CanalParameters& canal, double sample_time_s, double fraction) {
  if (!(fraction > 0.0)) throw std::invalid_argument("CanalTiltGuard: the fraction must be positive");
  const auto [num, den] = canal_transfer_function(canal);
  const lti::StateSpaceMatrices continuous = lti::transfer_function(num, den);
  continuous_ = continuous;
  canal_.assign(lti::discretize_zoh(continuous, sample_time_s));
  for (int j = 0; j < kPredictions; ++j) {
    // The held-rate response over τ_j is the exact ZOH step of length τ_j.
    const lti::StateSpaceMatrices held = lti::discretize_zoh(continuous, kHorizons[static_cast<std::size_t>(j)]);
    // Fixed-size products: the same bits whatever the addresses (Eigen's dynamic-size reductions
    // peel by alignment, so their last bit can depend on where the matrices sit).
    const Eigen::Matrix<double, 1, 3> c = continuous.c;
    const Eigen::Matrix3d a = held.a;
    const Eigen::Vector3d b = held.b;
    c_a_[static_cast<std::size_t>(j)] = c * a;
    gain_[static_cast<std::size_t>(j)] = c.dot(b) + continuous.d(0, 0);
    // The canal's response to a held rate is positive over its first second (a band-pass whose
    // fast pole T_S is well below T_L and T_A): the division below relies on it.
    if (!(gain_[static_cast<std::size_t>(j)] > 0.0))
      throw std::invalid_argument("CanalTiltGuard: the canal's held-rate response is not positive");
  }
  limit_ = fraction * canal.threshold_rad_s;
  threshold_ = canal.threshold_rad_s;
}

CanalTiltGuard::Interval CanalTiltGuard::tilt_rate_interval(double other_rate) const {
  return rate_interval(other_rate, -limit_, limit_);
}

CanalTiltGuard::Interval CanalTiltGuard::rate_interval(double other_rate, double felt_lo, double felt_hi) const {
  Interval r{-1e300, 1e300};
  const auto& x = canal_.state();
  for (std::size_t j = 0; j < static_cast<std::size_t>(kPredictions); ++j) {
    const double without = (c_a_[j] * x)(0) + gain_[j] * other_rate;  // felt at τ_j with r = 0
    const double lo_felt = std::min(std::min(felt_lo, 0.0), without),
                 hi_felt = std::max(std::max(felt_hi, 0.0), without);
    r.lo = std::max(r.lo, (lo_felt - without) / gain_[j]);
    r.hi = std::min(r.hi, (hi_felt - without) / gain_[j]);
  }
  if (stop_check_) {
    for (std::size_t j = 0; j < static_cast<std::size_t>(kStopPredictions); ++j) {
      const double without = (stop_c_a_[j] * x)(0);  // felt τ_j after the stop with r = 0
      const double lo_felt = std::min(std::min(felt_lo, 0.0), without),
                   hi_felt = std::max(std::max(felt_hi, 0.0), without);
      // The stop's after-effect has the sign opposite to r: the gain is negative.
      if (stop_gain_[j] < 0.0) {
        r.lo = std::max(r.lo, (hi_felt - without) / stop_gain_[j]);
        r.hi = std::min(r.hi, (lo_felt - without) / stop_gain_[j]);
      } else if (stop_gain_[j] > 0.0) {
        r.lo = std::max(r.lo, (lo_felt - without) / stop_gain_[j]);
        r.hi = std::min(r.hi, (hi_felt - without) / stop_gain_[j]);
      }
    }
  }
  return r;  // each j's interval contains 0, so their intersection does
}

CanalTiltGuard::Interval CanalTiltGuard::rate_interval(double other_rate, const HorizonBands& felt) const {
  Interval r{-1e300, 1e300};
  const auto& x = canal_.state();
  for (std::size_t j = 0; j < static_cast<std::size_t>(kPredictions); ++j) {
    const double without = (c_a_[j] * x)(0) + gain_[j] * other_rate;  // felt at τ_j with r = 0
    const double lo_felt = std::min(std::min(felt[j].lo, 0.0), without),
                 hi_felt = std::max(std::max(felt[j].hi, 0.0), without);
    r.lo = std::max(r.lo, (lo_felt - without) / gain_[j]);
    r.hi = std::min(r.hi, (hi_felt - without) / gain_[j]);
  }
  return r;  // each j's interval contains 0, so their intersection does
}

std::array<double, CanalTiltGuard::kPredictions> CanalTiltGuard::predicted(double rate, double acceleration) const {
  std::array<double, kPredictions> felt{};
  const auto& x = canal_.state();
  for (std::size_t j = 0; j < static_cast<std::size_t>(kPredictions); ++j)
    felt[j] = (c_a_[j] * x)(0) + gain_[j] * rate + ramp_gain_[j] * acceleration;
  return felt;
}

namespace {
// The felt rate τ after rest of a unit ramp input (u(s) = s): the canal with an integrator on its
// input, ZOH-exact over τ with the integrator's input held at 1.
double ramp_response(const lti::StateSpaceMatrices& canal, double tau) {
  if (!(tau > 0.0)) return 0.0;
  const Eigen::Index n = canal.a.rows();
  lti::StateSpaceMatrices ramp;
  ramp.a = Eigen::MatrixXd::Zero(n + 1, n + 1);
  ramp.a.topLeftCorner(n, n) = canal.a;
  ramp.a.topRightCorner(n, 1) = canal.b;
  ramp.b = Eigen::MatrixXd::Zero(n + 1, 1);
  ramp.b(n, 0) = 1.0;
  ramp.c = Eigen::MatrixXd::Zero(1, n + 1);
  ramp.c.leftCols(n) = canal.c;
  ramp.c(0, n) = canal.d(0, 0);
  ramp.d = Eigen::MatrixXd::Zero(1, 1);
  const lti::StateSpaceMatrices held = lti::discretize_zoh(ramp, tau);
  return (ramp.c * held.b)(0, 0);
}
}  // namespace

void CanalTiltGuard::set_ramp(double ramp_s) {
  if (!(ramp_s >= 0.0)) throw std::invalid_argument("CanalTiltGuard: the ramp's span must not be negative");
  for (std::size_t j = 0; j < static_cast<std::size_t>(kPredictions); ++j) {
    const double tau = kHorizons[j];
    // A ramp capped at ramp_s is the ramp less the ramp delayed by ramp_s.
    ramp_gain_[j] = ramp_s > 0.0 ? ramp_response(continuous_, tau) - ramp_response(continuous_, tau - ramp_s) : 0.0;
  }
}

void CanalTiltGuard::set_stop_check(double hold_s) {
  if (!(hold_s > 0.0)) throw std::invalid_argument("CanalTiltGuard: the hold time must be positive");
  const lti::StateSpaceMatrices held = lti::discretize_zoh(continuous_, hold_s);
  const Eigen::Matrix<double, 1, 3> c = continuous_.c;
  const Eigen::Matrix3d a_h = held.a;
  const Eigen::Vector3d b_h = held.b;
  for (std::size_t j = 0; j < static_cast<std::size_t>(kStopPredictions); ++j) {
    const Eigen::Matrix3d a_tau = lti::discretize_zoh(continuous_, kStopHorizons[j]).a;
    stop_c_a_[j] = c * a_tau * a_h;
    stop_gain_[j] = (c * a_tau).dot(b_h);
  }
  stop_check_ = true;
}

void CanalTiltGuard::advance(double total_rate) {
  if (!std::isfinite(total_rate)) return;  // the caller reports the error; the canal stays valid
  Eigen::Matrix<double, 1, 1> u;
  u(0) = total_rate;
  canal_.step(u);
}

BodyRateTiltGuard::BodyRateTiltGuard(const VestibularParameters& vestibular, double sample_time_s, double fraction) {
  for (std::size_t axis = 0; axis < 3; ++axis) {
    canal_[axis] = CanalTiltGuard(vestibular.canal[axis], sample_time_s, fraction);
    car_[axis] = canal_[axis];
    car_[axis].set_ramp(kCarRampSpan_s);
  }
}

namespace {
// The Euler rates r with coefficient·r inside the body-rate interval `body` (which contains 0).
CanalTiltGuard::Interval through(const CanalTiltGuard::Interval& body, double coefficient) {
  // A coefficient this small moves the body rate by less than 1e-9 of the Euler rate: no bound.
  if (std::abs(coefficient) < 1e-9) return {-1e300, 1e300};
  const double a = body.lo / coefficient, b = body.hi / coefficient;
  return {std::min(a, b), std::max(a, b)};
}
}  // namespace

BodyRateTiltGuard::Bands BodyRateTiltGuard::tilt_rate_intervals(const Vec3& euler, const Vec3& other_euler_rate) const {
  const Vec3 other = frames::body_rates(euler, other_euler_rate);
  const double cphi = std::cos(euler.x()), sphi = std::sin(euler.x());
  Bands b;
  b.roll = canal_[0].tilt_rate_interval(other.x());  // ω_x = r_φ + ω_x,other
  const Interval y = through(canal_[1].tilt_rate_interval(other.y()), cphi);
  const Interval z = through(canal_[2].tilt_rate_interval(other.z()), -sphi);
  b.pitch = {std::max(y.lo, z.lo), std::min(y.hi, z.hi)};  // both contain 0: so does their intersection
  return b;
}

void BodyRateTiltGuard::advance(const Vec3& euler, const Vec3& euler_rate) {
  const Vec3 omega = frames::body_rates(euler, euler_rate);
  for (std::size_t axis = 0; axis < 3; ++axis) canal_[axis].advance(omega(static_cast<Eigen::Index>(axis)));
}

void BodyRateTiltGuard::reset() {
  for (auto& c : canal_) c.reset();
  for (auto& c : car_) c.reset();
  car_rate_.setZero();
  car_acceleration_.setZero();
}

BodyRateTiltGuard::Interval BodyRateTiltGuard::euler_rate_interval(int axis, const Vec3& euler,
                                                                   const Vec3& other_euler_rate,
                                                                   const FeltBands& felt) const {
  const Eigen::Matrix3d r = frames::euler_rate_to_body_rate(euler);
  const Vec3 other = r * other_euler_rate;
  Interval band{-1e300, 1e300};
  for (std::size_t b = 0; b < 3; ++b) {
    const auto e = static_cast<Eigen::Index>(b);
    const double coefficient = r(e, axis);
    if (std::abs(coefficient) < 1e-9) continue;  // through() would give no bound
    const Interval i = through(canal_[b].rate_interval(other(e), felt[b]), coefficient);
    band = {std::max(band.lo, i.lo), std::min(band.hi, i.hi)};  // each contains 0: so does the intersection
  }
  return band;
}

void BodyRateTiltGuard::observe_car(const Vec3& car_body_rate, const Vec3& car_body_acceleration) {
  if (!car_body_rate.allFinite()) return;  // the caller reports the error; the canals stay valid
  for (std::size_t axis = 0; axis < 3; ++axis) car_[axis].advance(car_body_rate(static_cast<Eigen::Index>(axis)));
  car_rate_ = car_body_rate;
  car_acceleration_ = car_body_acceleration.allFinite() ? car_body_acceleration : Vec3::Zero();
}

BodyRateTiltGuard::FeltBands BodyRateTiltGuard::car_bands() const {
  FeltBands bands;
  for (std::size_t axis = 0; axis < 3; ++axis) {
    const double limit = canal_[axis].limit(), threshold = canal_[axis].threshold();
    const double now = car_[axis].felt();
    const auto e = static_cast<Eigen::Index>(axis);
    const auto car = car_[axis].predicted(car_rate_(e), car_acceleration_(e));
    for (std::size_t j = 0; j < car.size(); ++j) {
      // Perceived now and then, the same way: no further than the smaller of the two (the platform
      // neither leads the car's onset nor outlasts its decay).
      const bool perceived = std::abs(now) > threshold && std::abs(car[j]) > threshold && (now > 0) == (car[j] > 0);
      const double edge = now > 0 ? std::min(now, car[j]) : std::max(now, car[j]);
      bands[axis][j] = {perceived ? std::min(-limit, edge) : -limit, perceived ? std::max(limit, edge) : limit};
    }
  }
  return bands;
}

}  // namespace otolith::vestibular

#include "controllers/vestibular/vestibular_model.hpp"

#include <cmath>
#include <stdexcept>

namespace otolith::vestibular {
namespace {
constexpr double kDegToRad = 3.14159265358979323846 / 180.0;

void check_positive(double v, const char* what) {
  if (!(v > 0.0) || !std::isfinite(v))
    throw std::invalid_argument(std::string("vestibular model: ") + what + " must be > 0");
}
}  // namespace

VestibularParameters reid_nahon_parameters() {
  VestibularParameters p{};
  // [T Table 3.1]: T_L, T_S, T_A, threshold.
  p.canal[0] = {6.1, 0.1, 30.0, 3.0 * kDegToRad};
  p.canal[1] = {5.3, 0.1, 30.0, 3.6 * kDegToRad};
  p.canal[2] = {10.2, 0.1, 30.0, 2.6 * kDegToRad};
  // [T Table 3.2]: τ_L = 5.33, τ_S = 0.66, τ_A = 13.2, K = 0.4; thresholds 0.17 (x,y), 0.28 (z).
  p.otolith[0] = {5.33, 0.66, 13.2, 0.4, 0.17};
  p.otolith[1] = {5.33, 0.66, 13.2, 0.4, 0.17};
  p.otolith[2] = {5.33, 0.66, 13.2, 0.4, 0.28};
  return p;
}

std::pair<std::vector<double>, std::vector<double>> canal_transfer_function(const CanalParameters& p) {
  check_positive(p.t_long_s, "canal T_L");
  check_positive(p.t_short_s, "canal T_S");
  check_positive(p.t_adapt_s, "canal T_A");
  std::vector<double> den =
      lti::poly_multiply(lti::poly_multiply({p.t_adapt_s, 1.0}, {p.t_long_s, 1.0}), {p.t_short_s, 1.0});
  return {{p.t_long_s * p.t_adapt_s, 0.0, 0.0}, den};
}

std::pair<std::vector<double>, std::vector<double>> otolith_transfer_function(const OtolithParameters& p) {
  check_positive(p.tau_long_s, "otolith tau_L");
  check_positive(p.tau_short_s, "otolith tau_S");
  check_positive(p.tau_adapt_s, "otolith tau_A");
  check_positive(p.gain, "otolith K");
  return {{p.gain * p.tau_adapt_s, p.gain}, lti::poly_multiply({p.tau_long_s, 1.0}, {p.tau_short_s, 1.0})};
}

lti::StateSpaceMatrices canal_state_space(const CanalParameters& p) {
  const auto [num, den] = canal_transfer_function(p);
  return lti::transfer_function(num, den);
}

lti::StateSpaceMatrices otolith_state_space(const OtolithParameters& p) {
  const auto [num, den] = otolith_transfer_function(p);
  return lti::transfer_function(num, den);
}

double dead_zone(double value, double threshold) {
  if (value > threshold) return value - threshold;
  if (value < -threshold) return value + threshold;
  return 0.0;
}

SemicircularCanal::SemicircularCanal(const CanalParameters& p, double sample_time_s, bool with_threshold)
    : with_threshold_(with_threshold), threshold_(p.threshold_rad_s) {
  const auto [num, den] = canal_transfer_function(p);
  linear_ = lti::discrete_transfer_function<3>(num, den, sample_time_s);
  mechanical_ = lti::discrete_transfer_function<2>(
      {p.t_long_s, 0.0}, lti::poly_multiply({p.t_long_s, 1.0}, {p.t_short_s, 1.0}), sample_time_s);
  adaptation_ = lti::discrete_transfer_function<1>({p.t_adapt_s, 0.0}, {p.t_adapt_s, 1.0}, sample_time_s);
}

double SemicircularCanal::step(double angular_velocity) {
  if (!with_threshold_) return linear_.step(Eigen::Matrix<double, 1, 1>(angular_velocity))(0);
  const double mechanical = mechanical_.step(Eigen::Matrix<double, 1, 1>(angular_velocity))(0);
  excess_ = dead_zone(mechanical, threshold_);
  return adaptation_.step(Eigen::Matrix<double, 1, 1>(excess_))(0);
}

void SemicircularCanal::reset() {
  excess_ = 0.0;
  linear_.reset();
  mechanical_.reset();
  adaptation_.reset();
}

Otolith::Otolith(const OtolithParameters& p, double sample_time_s, bool with_threshold)
    : with_threshold_(with_threshold), threshold_(p.threshold_m_s2), gain_(p.gain), tau_adapt_(p.tau_adapt_s) {
  const auto [num, den] = otolith_transfer_function(p);
  linear_ = lti::discrete_transfer_function<2>(num, den, sample_time_s);
  const lti::StateSpaceMatrices mech_c =
      lti::transfer_function({1.0}, lti::poly_multiply({p.tau_long_s, 1.0}, {p.tau_short_s, 1.0}));
  mechanical_ = lti::DiscreteSystem<2>(lti::discretize_zoh(mech_c, sample_time_s));
  mechanical_rate_ = mech_c.c * mech_c.a;
}

double Otolith::step(double specific_force) {
  if (!with_threshold_) return linear_.step(Eigen::Matrix<double, 1, 1>(specific_force))(0);
  // The improper neural stage K(τ_A s + 1) acts on the dead-zoned mechanical output y. Because the
  // mechanical stage has relative degree 2, ẏ = C·A·x exactly, and d/dt dz(y) = ẏ outside the zone.
  const double y = mechanical_.output(Eigen::Matrix<double, 1, 1>(specific_force))(0);
  const double y_rate = mechanical_rate_ * mechanical_.state();
  mechanical_.step(Eigen::Matrix<double, 1, 1>(specific_force));
  excess_ = dead_zone(y, threshold_);
  const double outside = std::abs(y) > threshold_ ? 1.0 : 0.0;
  return gain_ * (tau_adapt_ * y_rate * outside + dead_zone(y, threshold_));
}

void Otolith::reset() {
  excess_ = 0.0;
  linear_.reset();
  mechanical_.reset();
}

VestibularSystem::VestibularSystem(const VestibularParameters& p, double sample_time_s, bool with_threshold)
    : parameters_(p) {
  for (std::size_t i = 0; i < 3; ++i) {
    canals_[i] = SemicircularCanal(p.canal[i], sample_time_s, with_threshold);
    otoliths_[i] = Otolith(p.otolith[i], sample_time_s, with_threshold);
  }
}

Sensation VestibularSystem::step(const Vec3& specific_force, const Vec3& angular_velocity) {
  const Vec3 deviation = specific_force - Vec3(0.0, 0.0, -kGravity);
  Sensation s;
  for (Eigen::Index i = 0; i < 3; ++i) {
    const auto k = static_cast<std::size_t>(i);
    s.specific_force(i) = otoliths_[k].step(deviation(i));
    s.angular_velocity(i) = canals_[k].step(angular_velocity(i));
    s.specific_force_excess(i) = otoliths_[k].excess();
    s.angular_velocity_excess(i) = canals_[k].excess();
  }
  return s;
}

void VestibularSystem::reset() {
  for (auto& c : canals_) c.reset();
  for (auto& o : otoliths_) o.reset();
}

}  // namespace otolith::vestibular

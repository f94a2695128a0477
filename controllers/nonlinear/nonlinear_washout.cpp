#include "controllers/nonlinear/nonlinear_washout.hpp"

#include <algorithm>
#include <cmath>

namespace otolith::cueing {
namespace {
ParameterSpec& find(std::vector<ParameterSpec>& specs, const std::string& name) {
  for (auto& s : specs)
    if (s.name == name) return s;
  throw std::logic_error("nonlinear washout: no parameter " + name);
}
}  // namespace

// The optimal filter's parameters with a lighter R_d0, plus the α schedule. Defaults chosen with
// evaluation::evaluate on every built-in scenario, see config/otolith.yaml.
const std::vector<ParameterSpec>& NonlinearWashout::specs() {
  static const std::vector<ParameterSpec> kSpecs = [] {
    std::vector<ParameterSpec> s = OptimalWashout::specs();
    find(s, "displacement_weight").default_value = {12.0, 8.0, 12.0};
    find(s, "displacement_weight").description = "R_d0 on x, y, z (at α = 0)";
    find(s, "velocity_weight").default_value = {5.0, 2.5, 5.0};
    find(s, "velocity_weight").description = "R_d0 on ẋ, ẏ, ż (at α = 0)";
    s.push_back(number_parameter("alpha_gain", 100.0, 0.0, 1e4, "-", "k: slope of α in Σ (q/q_max)² at neutral"));
    s.push_back(number_parameter("alpha_max", 8.0, 0.0, 1e3, "-", "α_max: R_d never exceeds R_d0·(1 + α_max)"));
    s.push_back(number_parameter("alpha_tolerance", 0.01, 0.0, 10.0, "-",
                                 "re-solve a channel's Riccati equation when α moved more"));
    ParameterSpec iterations =
        number_parameter("newton_iterations_per_tick", 1.0, 1.0, 10.0, "-",
                         "Newton–Hewer steps per channel and tick at most (bounds the work per tick)");
    iterations.type = ParameterType::kInteger;
    s.push_back(iterations);
    return s;
  }();
  return kSpecs;
}

NonlinearWashout::NonlinearWashout() = default;

const std::vector<ParameterSpec>& NonlinearWashout::parameter_specs() const {
  return specs();
}

template <int N, int M>
void NonlinearWashout::Scheduler<N, M>::setup(const lq::ChannelDesign& d, const Eigen::MatrixXd& x) {
  q_sensation = d.q_sensation;
  q_platform = d.q_platform;
  r_sensation = d.r_sensation;
  r_platform = d.r_platform;
  s_sensation = d.s_sensation;
  s_platform = d.s_platform;
  refiner.set_problem(d.a, d.b, q_sensation + q_platform, r_sensation + r_platform, s_sensation + s_platform);
  refiner.warm_start(x);
  alpha_solved = 0.0;
}

template <int N, int M>
int NonlinearWashout::Scheduler<N, M>::retune(double alpha, int iterations, double& residual) {
  const double scale = 1.0 + alpha;
  refiner.set_cost(q_sensation + scale * q_platform, r_sensation + scale * r_platform,
                   s_sensation + scale * s_platform);
  const auto info = refiner.refine(iterations, 1e-12);
  residual = info.relative_residual;
  if (info.accepted) alpha_solved = alpha;
  return info.iterations;
}

void NonlinearWashout::configure(const CueingContext& context, const ParameterValues& p) {
  configured_ = false;
  alpha_gain_ = p.number("alpha_gain");
  alpha_max_ = p.number("alpha_max");
  alpha_tolerance_ = p.number("alpha_tolerance");
  newton_iterations_ = p.integer("newton_iterations_per_tick");
  const double tolerance = p.number("riccati_residual_tolerance");
  // Both ends of the α range must have a stabilizing solution (SLICOT, residual checked).
  configure_channels(context, p, alpha_max_);
  configure_channels(context, p, 0.0);
  for (std::size_t c = 0; c < 4; ++c) {
    const riccati::RiccatiSolution sol = lq::solve_channel(designs_[c], 0.0, tolerance);
    if (c < 2)
      coupled_scheduler_[c].setup(designs_[c], sol.x);
    else if (c == 2)
      heave_scheduler_.setup(designs_[c], sol.x);
    else
      yaw_scheduler_.setup(designs_[c], sol.x);
    online_residual_[c] = sol.relative_residual;
  }
  alpha_.fill(0.0);
  newton_steps_ = 0;
  configured_ = true;
  activate(PlatformState{}, CueInput{});
}

void NonlinearWashout::activate(const PlatformState& current, const CueInput& input) {
  OptimalWashout::activate(current, input);
  // The gains continue from their last solution and follow α from the next tick on.
}

double NonlinearWashout::alpha_of(double s) const {
  if (alpha_max_ <= 0.0) return 0.0;
  return alpha_max_ * std::tanh(alpha_gain_ * s / alpha_max_);
}

double NonlinearWashout::normalized(double q, Dof dof) const {
  const platform::DofLimits& l = context_.limits[dof];
  const double bound = q >= 0.0 ? l.position_max : -l.position_min;
  return bound > 0.0 ? q / bound : 0.0;
}

void NonlinearWashout::update_gains() {
  const double sx = normalized(coupled_[0].z(6), Dof::kSurge);
  const double sy = normalized(coupled_[1].z(6), Dof::kSway);
  const double sz = normalized(heave_.z(3), Dof::kHeave);
  const double sp = normalized(yaw_.z(4), Dof::kYaw);
  alpha_ = {alpha_of(sx * sx), alpha_of(sy * sy), alpha_of(sz * sz), alpha_of(sp * sp)};
  for (std::size_t c = 0; c < 2; ++c) {
    auto& s = coupled_scheduler_[c];
    if (std::abs(alpha_[c] - s.alpha_solved) <= alpha_tolerance_) continue;
    newton_steps_ += s.retune(alpha_[c], newton_iterations_, online_residual_[c]);
    coupled_[c].k = s.refiner.k();
  }
  if (std::abs(alpha_[2] - heave_scheduler_.alpha_solved) > alpha_tolerance_) {
    newton_steps_ += heave_scheduler_.retune(alpha_[2], newton_iterations_, online_residual_[2]);
    heave_.k = heave_scheduler_.refiner.k();
  }
  if (std::abs(alpha_[3] - yaw_scheduler_.alpha_solved) > alpha_tolerance_) {
    newton_steps_ += yaw_scheduler_.retune(alpha_[3], newton_iterations_, online_residual_[3]);
    yaw_.k = yaw_scheduler_.refiner.k();
  }
}

}  // namespace otolith::cueing

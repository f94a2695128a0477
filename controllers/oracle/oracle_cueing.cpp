#include "controllers/oracle/oracle_cueing.hpp"

#include <chrono>
#include <cmath>
#include <ctime>
#include <string>

namespace otolith::oracle {

const std::vector<ParameterSpec>& OracleCueing::specs() {
  static const std::vector<ParameterSpec> kSpecs = {
      number_parameter("sample_time_s", 0.05, 0.001, 0.05, "s",
                       "QP step Ts (piecewise-constant accelerations), an integer multiple of the loop "
                       "period; the plan is integrated exactly to the loop rate"),
      number_parameter("regularization", 1e-4, 0.0, 1.0, "-",
                       "weight of the mean (u/a_max)^2 against the mean (felt error/threshold)^2"),
      number_parameter("margin", 0.005, 0.0, 0.2, "-",
                       "every workspace limit (positions, velocities, accelerations, braking) shrunk "
                       "by this fraction, so that the safety limiter never acts"),
      integer_parameter("braking_segments", 4, 1, 16, "secants approximating each braking parabola from inside"),
      vector_parameter("head_offset_m", {0.0, 0.0, -1.0}, -5.0, 5.0, "m",
                       "simulator driver's head vs the platform origin, body axes (eval sets it from "
                       "simulator_head_offset_m); its tangential term enters the plant linearly",
                       {"x", "y", "z"}),
      number_parameter("rotation_felt_fraction", 0.0, 0.0, 1.0, "-",
                       "> 0: no false rotation cue — the felt roll, pitch and yaw rates (the model's canals, "
                       "at every loop tick) within this fraction of the threshold where the car's are under it, "
                       "and not beyond it the other way where the car's are perceived (the oracle of a "
                       "zero-false-rotation-cue target); 0: unconstrained, the yardstick of gap_closed"),
      number_parameter("vertical_tilt_fraction", 0.0, 0.0, 1.0, "-",
                       "> 0: the tilt pair (roll, pitch) inside the MPC's octagon, inscribed in the circle of "
                       "radius r with g(1 − cos r) = this fraction of the z otolith threshold (combined tilt "
                       "is felt vertically); 0: none, the yardstick of gap_closed"),
      number_parameter("force_felt_fraction", 0.0, 0.0, 1.0, "-",
                       "> 0: no false specific-force cue — the felt f_x, f_y, f_z (the model's otoliths, at every "
                       "loop tick) within this fraction of the threshold where the car's are under it, and not "
                       "beyond it the other way where the car's are perceived (the rotation rule's twin); 0: none, "
                       "as the rules oracle"),
      integer_parameter("rotation_relinearizations", 1, 0, 5,
                        "the canals feel body rates ω = R(φ, θ)·β̇ (yaw in a pitch tilt is felt in roll): solved "
                        "first with ω ≈ β̇, then this many times again with ω linearised about the previous "
                        "solution's attitude and rates (0: the small-angle model only)"),
      number_parameter("tolerance", 1e-8, 1e-12, 1e-2, "-", "IPOPT convergence tolerance (tol)"),
      integer_parameter("max_iterations", 1000, 1, 100000, "IPOPT iteration limit (max_iter)"),
  };
  return kSpecs;
}

void OracleCueing::configure(const cueing::CueingContext& context, const ParameterValues& p) {
  configured_ = planned_ = false;
  OracleSettings s;
  s.sample_time_s = p.number("sample_time_s");
  s.regularization = p.number("regularization");
  s.margin = p.number("margin");
  s.braking_fraction = context.limiter.braking_fraction;  // the plan inside the limiter's braking envelope
  s.braking_segments = p.integer("braking_segments");
  s.rotation_felt_fraction = p.number("rotation_felt_fraction");
  s.vertical_tilt_fraction = p.number("vertical_tilt_fraction");
  s.force_felt_fraction = p.number("force_felt_fraction");
  relinearizations_ = p.integer("rotation_relinearizations");
  const std::vector<double>& r = p.vector("head_offset_m");
  s.head_offset_m = Vec3(r[0], r[1], r[2]);
  const double ratio = s.sample_time_s / context.sample_time_s;
  if (std::lround(ratio) < 1 || std::abs(ratio - std::round(ratio)) > 1e-9 * ratio)
    throw ParameterError("sample_time_s", "must be an integer multiple of the loop period (" +
                                              std::to_string(context.sample_time_s) + " s)");
  IpoptOptions o;
  o.tolerance = p.number("tolerance");
  o.max_iterations = p.integer("max_iterations");
  context_ = context;
  settings_ = s;
  ipopt_ = o;
  configured_ = true;
}

void OracleCueing::set_known_drive(std::shared_ptr<const std::vector<cueing::CueInput>> drive) {
  if (!configured_) throw std::logic_error("oracle: set_known_drive() before configure()");
  if (!drive || drive->empty()) throw OracleError("oracle: the drive is empty");
  if (planned_ && same_drive(*drive)) return;  // already solved (eval reports the solve first)
  planned_ = false;
  using Clock = std::chrono::steady_clock;
  report_ = {};
  // Solve about rest (ω ≈ β̇), then again about each solution (the body rates linearised about its
  // attitude and rates): each pass is a convex QP; the last one is the plan.
  std::vector<Eigen::Matrix<double, 5, 1>> about;
  for (int pass = 0; pass <= relinearizations_; ++pass) {
    const auto t0 = Clock::now();
    problem_ = build_problem(*drive, context_.sample_time_s, context_.limits, context_.vestibular, settings_, &about);
    const auto t1 = Clock::now();
    const std::clock_t cpu0 = std::clock();
    const IpoptResult r = solve_with_ipopt(problem_.qp, ipopt_);
    const auto t2 = Clock::now();
    const std::clock_t cpu1 = std::clock();
    report_.variables = problem_.qp.variables;
    report_.constraints = problem_.qp.constraints;
    report_.jacobian_nonzeros = r.jacobian_nonzeros;
    report_.hessian_nonzeros = r.hessian_nonzeros;
    report_.iterations += r.iterations;
    report_.passes = pass + 1;
    report_.build_time_s += std::chrono::duration<double>(t1 - t0).count();
    report_.solve_time_s += std::chrono::duration<double>(t2 - t1).count();
    report_.solve_cpu_time_s += static_cast<double>(cpu1 - cpu0) / CLOCKS_PER_SEC;
    report_.status = r.status;
    if (!r.solved)
      throw OracleError(
          "oracle: IPOPT did not solve the drive's QP (" + r.status + " after " + std::to_string(r.iterations) +
          " iterations" + (pass > 0 ? ", pass " + std::to_string(pass + 1) : "") + "; " +
          std::to_string(report_.variables) + " variables, " + std::to_string(report_.constraints) + " constraints)");
    solution_ = r.x;
    if (pass < relinearizations_) about = rotation_reference(problem_, solution_);
  }
  report_.model_felt_score = std::sqrt(problem_.model_felt_mean_square(solution_));
  plan_ = interpolate_plan(problem_, solution_, drive->size());
  drive_ = drive;
  planned_ = true;
}

bool OracleCueing::same_drive(const std::vector<cueing::CueInput>& drive) const {
  if (!drive_ || drive_->size() != drive.size()) return false;
  for (std::size_t k = 0; k < drive.size(); ++k) {
    const cueing::CueInput& a = (*drive_)[k];
    const cueing::CueInput& b = drive[k];
    if (a.t != b.t || a.specific_force != b.specific_force || a.angular_velocity != b.angular_velocity) return false;
  }
  return true;
}

void OracleCueing::activate(const PlatformState& current, const cueing::CueInput&) {
  tick_ = 0;
  at_rest_ = current.pose.cwiseAbs().maxCoeff() <= 1e-9 && current.velocity.cwiseAbs().maxCoeff() <= 1e-9;
}

cueing::StepResult OracleCueing::update(const cueing::CueInput&, double, PlatformState& command) {
  if (!planned_ || !at_rest_) return cueing::StepResult::kError;
  command = tick_ < plan_.size() ? plan_[tick_] : PlatformState{};
  ++tick_;
  return cueing::StepResult::kOk;
}

}  // namespace otolith::oracle

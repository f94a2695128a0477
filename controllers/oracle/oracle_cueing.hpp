// The oracle (docs/design/oracle.md): the physical limit of a drive on a platform.
// Offline evaluation only (`otolith eval --algorithm oracle`; never offered by `serve` or the HTTP
// API, not in cueing::algorithm_names()): in set_known_drive() it solves one sparse QP over the
// whole drive (oracle_problem.hpp) with IPOPT, then update() replays the plan tick by tick. It is
// not causal: its felt score is a bound no causal algorithm can beat on that drive and rig, the
// yardstick of `gap_closed`.
#pragma once

#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "controllers/algorithm/motion_cueing_algorithm.hpp"
#include "controllers/oracle/ipopt_qp.hpp"
#include "controllers/oracle/oracle_problem.hpp"

namespace otolith::oracle {

/// Thrown by set_known_drive() when IPOPT does not solve the drive's QP (the message says why).
class OracleError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// What the last solve did (for `eval` to report; sizes of the QP, IPOPT's effort).
struct OracleSolveReport {
  int variables = 0, constraints = 0;
  long jacobian_nonzeros = 0, hessian_nonzeros = 0;
  int iterations = 0;                             ///< IPOPT's, over every pass
  int passes = 0;                                 ///< solves: 1 + rotation_relinearizations
  double build_time_s = 0.0, solve_time_s = 0.0;  ///< wall clock, over every pass
  double solve_cpu_time_s = 0.0;                  ///< CPU time of this process during the solve
  std::string status;
  double model_felt_score = 0.0;  ///< √ of the QP's felt mean square (the oracle's own model)
};

class OracleCueing final : public cueing::MotionCueingAlgorithm {
 public:
  static constexpr const char* kName = "oracle";
  std::string_view name() const override { return kName; }
  const std::vector<ParameterSpec>& parameter_specs() const override { return specs(); }
  static const std::vector<ParameterSpec>& specs();
  void configure(const cueing::CueingContext& context, const ParameterValues& parameters) override;
  /// Solves the whole drive (seconds for a minute of driving). Throws OracleError when IPOPT fails.
  void set_known_drive(std::shared_ptr<const std::vector<cueing::CueInput>> drive) override;
  /// The plan starts at neutral rest: activate() from any other state makes update() fail.
  void activate(const PlatformState& current, const cueing::CueInput& input) override;
  /// Command k (k-th update since activate) is the planned state at t_(k+1); neutral after the end.
  cueing::StepResult update(const cueing::CueInput& input, double dt, PlatformState& command) override;

  const OracleSolveReport& report() const { return report_; }
  const OracleProblem& problem() const { return problem_; }
  const Eigen::VectorXd& solution() const { return solution_; }
  const std::vector<PlatformState>& plan() const { return plan_; }

 private:
  bool configured_ = false, planned_ = false, at_rest_ = false;
  cueing::CueingContext context_;
  OracleSettings settings_;
  int relinearizations_ = 1;  // solves about the previous solution's attitude after the first
  IpoptOptions ipopt_;
  OracleProblem problem_;
  Eigen::VectorXd solution_;
  std::vector<PlatformState> plan_;
  std::shared_ptr<const std::vector<cueing::CueInput>> drive_;  // the drive solved
  bool same_drive(const std::vector<cueing::CueInput>& drive) const;
  std::size_t tick_ = 0;
  OracleSolveReport report_;
};

}  // namespace otolith::oracle

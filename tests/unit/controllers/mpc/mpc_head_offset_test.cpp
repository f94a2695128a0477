// The MPC's plant with the simulator driver's head offset (controllers/mpc/cueing_plant.hpp): the
// otoliths feel the tangential ω̇ × r through a change of variables and a direct term D on f̂. Checked
// against the evaluator's own perception at the head (controllers/evaluation/perception.cpp), run on
// the same motion independently of the plant.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <string>

#include "controllers/evaluation/perception.hpp"
#include "controllers/mpc/cueing_plant.hpp"
#include "controllers/mpc/mpc_cueing.hpp"
#include "controllers/mpc/prediction.hpp"
#include "controllers/vestibular/vestibular_model.hpp"

using namespace otolith;
namespace m = otolith::mpc;

namespace {
// One pitch-tilt move δ from rest as the MPC applies it: the rate ramps 0 → δ over the first
// ramp_ticks loop ticks (θ̈ = δ/Tr), then is held. The prediction's f̂x at every step of the horizon
// (Θ's rows; ξ = 0) for the plant with head offset `model`, against the evaluator's felt f̂x at the
// head 1 m above the origin (r = (0, 0, −1), the evaluator's default): a stand-alone otolith driven by
// platform_head_motion at 1/200 of a loop tick. Returns the worst difference; `peak` the largest
// felt |f̂x|, `tangential` the felt f̂x at the first step (where ω̇ × r dominates).
double worst_difference(const Eigen::Vector3d& model, double& peak, double& tangential) {
  cueing::CueingContext c;
  std::map<std::string, ParameterValue> o;
  o["head_offset_m"].numbers = {model.x(), model.y(), model.z()};
  const m::MpcSettings s = m::read_mpc_settings(c, ParameterValues::resolve(m::MpcCueing::specs(), o));
  const m::Prediction p = m::build_prediction(m::cueing_plant(c.vestibular, s.head_offset_m), s);
  const double delta = 0.05;  // rad/s
  Eigen::VectorXd moves = Eigen::VectorXd::Zero(p.variables);
  moves(m::u::kPitchTiltRate) = delta;

  const int sub = 200;
  const double h = s.dt / sub, tr = s.ramp_ticks * s.dt;
  vestibular::Otolith otolith(c.vestibular.otolith[0], h, false);
  double worst = 0.0;
  peak = 0.0;
  tangential = 0.0;
  const long steps = std::lround(s.hp * s.ts / h);
  for (long k = 0; k <= steps; ++k) {
    const double t = (k + 0.5) * h;  // the sub-step's middle
    PlatformState q;
    q.pose(4) = t < tr ? 0.5 * delta * t * t / tr : delta * (t - 0.5 * tr);
    q.velocity(4) = t < tr ? delta * t / tr : delta;
    q.acceleration(4) = t < tr ? delta / tr : 0.0;
    // (step returns the felt force at the sub-step's start, k·h, then advances)
    const double felt = otolith.step(evaluation::platform_head_motion(q, Vec3(0.0, 0.0, -1.0)).specific_force.x());
    if (k == 0 || k % std::lround(s.ts / h) != 0) continue;
    const int i = static_cast<int>(std::lround(k * h / s.ts)) - 1;  // step i ends at (i + 1)·Ts
    const double predicted = p.theta.row(p.row(i, m::y::kFeltForceX)).dot(moves);
    worst = std::max(worst, std::abs(predicted - felt));
    peak = std::max(peak, std::abs(felt));
    if (i == 0) tangential = felt;
  }
  return worst;
}
}  // namespace

TEST(MpcHeadOffset, APitchTiltMoveIsPredictedAsTheEvaluatorFeelsItAtTheHead) {
  double peak = 0.0, tangential = 0.0;
  // GIVEN the plant with the evaluator's head offset 1 m above the origin
  const double with = worst_difference(Eigen::Vector3d(0.0, 0.0, -1.0), peak, tangential);
  // THEN (the premise) the onset is felt backwards at the head (ω̇ × r = −θ̈·1 m for Tr) before the
  // tilt's g·θ takes over, and the prediction follows the head's felt force over the whole horizon
  EXPECT_LT(tangential, -0.02) << "m/s²";
  EXPECT_GT(peak, 0.1) << "m/s²";
  EXPECT_LT(with, 2e-3 * peak) << "m/s²";
  // (measured: 3.6e-5 m/s² with, 0.071 without, the first step's felt −0.070, the peak 0.17)
  // AND without the offset in the plant the prediction misses the tangential term by far more
  const double without = worst_difference(Eigen::Vector3d::Zero(), peak, tangential);
  EXPECT_GT(without, 10.0 * with) << "m/s²";
  EXPECT_GT(without, 0.02) << "m/s²";
}

TEST(MpcHeadOffset, NoOffsetIsTheThesisPlant) {
  // GIVEN the plant with and without a zero offset: THEN the same matrices, D = 0
  const auto p = vestibular::reid_nahon_parameters();
  const auto a = m::cueing_plant(p), b = m::cueing_plant(p, Eigen::Vector3d::Zero());
  EXPECT_EQ((a.a - b.a).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ((a.b - b.b).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(b.d.cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(m::head_state_shift(p, Eigen::Vector3d::Zero()).cwiseAbs().maxCoeff(), 0.0);
}

TEST(MpcHeadOffset, TheDirectTermIsTheOtolithsHighFrequencyGainTimesTheLeverArm) {
  // Hand derivation: f̂ = C_o x_o, x_o = x' + B_o N u, so D = C_o B_o N; the otolith
  // K(τ_A s + 1)/((τ_L s + 1)(τ_S s + 1)) has C_o B_o = K τ_A/(τ_L τ_S) (its impulse response at 0+).
  // With r = (0, 0, −1): (ω̇ × r)_x = −ω̇_y, (ω̇ × r)_y = ω̇_x, so D(f̂x, θ̇) = −K τ_A/(τ_L τ_S) and
  // D(f̂y, φ̇) = +K τ_A/(τ_L τ_S), for the rotation and the tilt rate alike; f̂z none.
  const auto p = vestibular::reid_nahon_parameters();
  const auto& o = p.otolith[0];
  const double cb = o.gain * o.tau_adapt_s / (o.tau_long_s * o.tau_short_s);
  const auto d = m::cueing_plant(p, Eigen::Vector3d(0.0, 0.0, -1.0)).d;
  EXPECT_NEAR(d(m::y::kFeltForceX, m::u::kPitchRate), -cb, 1e-9);
  EXPECT_NEAR(d(m::y::kFeltForceX, m::u::kPitchTiltRate), -cb, 1e-9);
  EXPECT_NEAR(d(m::y::kFeltForceX + 1, m::u::kRollRate), cb, 1e-9);
  EXPECT_NEAR(d(m::y::kFeltForceX + 1, m::u::kRollTiltRate), cb, 1e-9);
  EXPECT_EQ(d.row(m::y::kFeltForceX + 2).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(d.topRows(m::y::kFeltForceX).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(d.bottomRows(m::kOutputs - m::y::kFeltForceX - 3).cwiseAbs().maxCoeff(), 0.0);
}

namespace {
cueing::CueInput car(double f_x) {
  cueing::CueInput in;
  in.specific_force = Vec3(f_x, 0.0, -kGravity);
  return in;
}

// In the loop: the MPC (code defaults, the false-cue rows at every step only to read the predicted
// f̂x at t + Ts off them, as MpcFalseCueCost does) with head offset `model` on a car braking at 4 m/s²
// for 3 s then accelerating at 3 m/s² (tilt onsets both ways); the worst difference between the rows'
// f̂x at t + Ts and what the evaluator's otolith feels at the head 1 m above the origin, fed at the
// loop rate with evaluation::platform_head_motion of the commands.
double worst_loop_difference(const Eigen::Vector3d& model) {
  cueing::CueingContext c;
  std::map<std::string, ParameterValue> o;
  o["head_offset_m"].numbers = {model.x(), model.y(), model.z()};
  o["false_cue_weight"].numbers = {1e-6};
  o["false_cue_interval_s"].numbers = {0.05};
  m::MpcCueing dut;
  dut.configure(c, ParameterValues::resolve(m::MpcCueing::specs(), o));
  const double band = 0.9 * c.vestibular.otolith[0].threshold_m_s2;
  const int moves = 6 * m::kInputs;
  double predicted = 0.0;
  bool have = false;
  dut.set_qp_observer([&](const m::QpRecord& q) {
    if (q.info.status != qp::SolveStatus::kSolved) return;
    const int n = static_cast<int>(q.solution->size()),
              first_row = static_cast<int>(q.constraint_matrix->rows()) - 2 * (n - moves);
    // the first false-cue step's f̂x row (step 0: t + Ts): f̂ less its free response, plus the free response
    const double part = q.constraint_matrix->row(first_row).head(moves).dot(q.solution->head(moves));
    const double hi = (*q.constraint_upper)(first_row), lo = (*q.constraint_lower)(first_row + 1);
    predicted = part + (hi < 1e19 ? band - hi : -band - lo);
    have = true;
  });
  vestibular::Otolith otolith(c.vestibular.otolith[0], 0.01, false);
  dut.activate(PlatformState{}, car(0.0));
  PlatformState cmd;
  double worst = 0.0;
  for (int k = 0; k < 600; ++k) {
    const bool check = k % 5 == 4 && have;  // the 5th tick after a solve ends at t + Ts
    const double expected = predicted;
    EXPECT_EQ(dut.update(car(k < 300 ? -4.0 : 3.0), 0.01, cmd), cueing::StepResult::kOk) << k;
    const double felt = otolith.step(evaluation::platform_head_motion(cmd, Vec3(0.0, 0.0, -1.0)).specific_force.x());
    if (check) worst = std::max(worst, std::abs(felt - expected));
  }
  return worst;
}
}  // namespace

TEST(MpcHeadOffset, InTheLoopTheRowsPredictTheForceFeltAtTheHead) {
  // GIVEN the plant with and without the evaluator's head offset, the loop's own model states
  const double with = worst_loop_difference(Eigen::Vector3d(0.0, 0.0, -1.0));
  const double without = worst_loop_difference(Eigen::Vector3d::Zero());
  // THEN with it the rows' f̂x at t + Ts is what is felt at the head up to the evaluator's holding of
  // each tick's end value (measured 0.0071 m/s² with, 0.0158 without; the threshold is 0.17)
  EXPECT_LT(with, 0.01) << "m/s²";
  EXPECT_GT(without, 1.5 * with) << "m/s²";
}

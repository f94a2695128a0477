// The MPC with its prediction sources (docs/design/prediction.md): the preview topic's path against
// the known drive, the fallback without a jump, no allocation, nothing changed without sources.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <vector>

#include "controllers/evaluation/evaluation.hpp"
#include "controllers/mpc/mpc_cueing.hpp"
#include "controllers/supervisor/cueing_engine.hpp"
#include "controllers/vehicle/scenarios.hpp"
#include "controllers/vestibular/vestibular_model.hpp"
#include "tests/common/configured_mpc.hpp"
#include "tests/unit/support/allocation_counter.hpp"

using namespace otolith;
using otolith::testing::configured_mpc;

namespace {
std::int64_t stamp(double t) {
  return std::llround(t * 1e9);
}

evaluation::AlgorithmEvaluation run(const std::vector<VehicleSample>& drive,
                                    std::map<std::string, ParameterValue> overrides, double preview_s,
                                    std::shared_ptr<const prediction::RouteLaps> route = nullptr) {
  evaluation::EvaluationSettings s;
  s.context.route = route;
  s.preview_s = preview_s;
  return evaluation::evaluate(drive, configured_mpc(s.context, overrides), s);
}

// One tick of the algorithm with preview `p` extending the state of sequence k + 1 (stamped as p).
cueing::StepResult step_with_preview(mpc::MpcCueing& dut, const prediction::VehiclePreview& p, std::size_t k,
                                     const VehicleSample& present, double dt, PlatformState& cmd) {
  prediction::FutureView view;
  view.preview = &p;
  view.state_sequence = k + 1;
  view.state_stamp_ns = p.stamp_ns;
  dut.observe_future(view);
  return dut.update(present, dt, cmd);
}

ParameterValue number(double v) {
  return ParameterValue{{v}, ""};
}
ParameterValue choice(const std::string& c) {
  return ParameterValue{{}, c};
}
}  // namespace

// On the double lane change, where the car's future is what matters (the lateral channels). It ran
// on step-brake until 2026-12-24 and was disabled: there the known future buys little (10.27
// against the model's 10.32) and the prediction error compared the reference with what the car's
// driver feels although, after the stop, the reference starts from the platform driver's state
// (MpcPrediction.AfterTheCarStandsStillThePredictionIsJudgedAgainstTheCarDriversOwnState).
TEST(MpcPrediction, ThePreviewTopicsPathGivesWhatTheKnownDriveGives) {
  // GIVEN the double lane change, the MPC once with the whole drive known (reference_method
  // preview, eval only) and once fed the drive's own 1.5 s preview through the engine, as
  // `sim --preview` publishes it
  const auto drive = vehicle::generate_scenario("double-lane-change", 100.0);
  const auto known = run(drive, {{"reference_method", choice("preview")}}, 0.0);
  const auto topic = run(drive, {}, 1.5);
  const auto model = run(drive, {}, 0.0);
  // THEN the topic's MPC feels as the known drive's does (its points every 0.05 s, the drive's at
  // every tick: a few percent), far better than the model's
  EXPECT_NEAR(topic.felt_score, known.felt_score, 0.03 * known.felt_score);
  EXPECT_LT(topic.felt_score, model.felt_score - 0.5 * (model.felt_score - known.felt_score));
  ASSERT_TRUE(topic.predictor.has_value());
  EXPECT_EQ(*topic.predictor, prediction::Predictor::kPreview);
  EXPECT_GT(topic.predictor_share[static_cast<std::size_t>(prediction::Predictor::kPreview)], 0.99);
  // and it predicts what the driver feels half a second ahead several times better
  ASSERT_EQ(topic.prediction_error.size(), 4u);
  EXPECT_LT(topic.prediction_error[1].felt_rmse, 0.3 * model.prediction_error[1].felt_rmse);
  EXPECT_EQ(topic.prediction_error[3].samples, 0u);  // 2 s: beyond the 1.5 s horizon
  EXPECT_EQ(topic.violations, 0);
  EXPECT_EQ(topic.limiter_active_samples, 0);
}

TEST(MpcPrediction, AfterTheCarStandsStillThePredictionIsJudgedAgainstTheCarDriversOwnState) {
  // GIVEN step-brake (to a standstill, where the MPC's reference starts from the platform driver's
  // vestibular state from then on) with the whole drive known and no engage fade (the fade feeds the
  // MPC a faded past that the car's driver did not feel)
  const auto drive = vehicle::generate_scenario("step-brake", 100.0);
  evaluation::EvaluationSettings s;
  s.engine.engage_time_s = 0.0;
  const auto known =
      evaluation::evaluate(drive, configured_mpc(s.context, {{"reference_method", choice("preview")}}), s);
  // THEN what it predicts the car's driver to feel 0.25 and 0.5 s ahead is what the evaluator's
  // linear vestibular model of the car's driver then feels: the same model on the same inputs from
  // the same state, to rounding. (Against the reference's own start after the stop: 2.3 and 2.0
  // thresholds RMS.)
  ASSERT_GE(known.prediction_error.size(), 2u);
  for (std::size_t j = 0; j < 2; ++j) {
    EXPECT_GT(known.prediction_error[j].samples, 100u);
    EXPECT_LT(known.prediction_error[j].felt_rmse, 1e-6) << known.prediction_error[j].ahead_s << " s ahead";
  }
}

TEST(MpcPrediction, WithoutAnySourceTheMpcIsTheMpcWithoutPrediction) {
  // GIVEN a drive without the driver's inputs, no preview and no laps
  auto drive = vehicle::generate_scenario("thesis-lane-change-brake", 100.0);
  for (auto& s : drive) s.driver = DriverControls{};
  const auto with = run(drive, {}, 0.0);
  const auto without =
      run(drive, {{"use_preview", number(0)}, {"use_route", number(0)}, {"use_pedals", number(0)}}, 0.0);
  // THEN every command is the same, bit for bit
  ASSERT_EQ(with.samples.size(), without.samples.size());
  for (std::size_t k = 0; k < with.samples.size(); ++k) {
    ASSERT_EQ(with.samples[k].command.pose, without.samples[k].command.pose) << k;
    ASSERT_EQ(with.samples[k].command.acceleration, without.samples[k].command.acceleration) << k;
  }
  EXPECT_EQ(*with.predictor, prediction::Predictor::kModel);
}

TEST(MpcPrediction, APreviewThatLiesNeverTakesTheCommandOutOfItsLimitsOrMakesItJump) {
  // GIVEN step-brake through the engine with a preview that is right until 0.5 s, then the future of
  // 1.5 s later (a wrong future), then from 1.3 s (mid-brake) none at all
  const auto drive = vehicle::generate_scenario("step-brake", 100.0);
  evaluation::EvaluationSettings s;
  cueing::CueingEngine engine(s.context, s.engine, configured_mpc(s.context));
  prediction::VehiclePreview preview;
  PlatformState previous;
  double largest_jerk = 0.0;
  for (std::size_t k = 0; k < drive.size(); ++k) {
    prediction::FutureView view;
    view.state_sequence = k + 1;
    view.state_stamp_ns = stamp(drive[k].t);
    if (drive[k].t < 1.3) {
      const std::size_t from = drive[k].t < 0.5 ? k : std::min(k + 150, drive.size() - 1);
      preview = prediction::preview_of_drive(drive, from, 2.0, 0.05, k + 1, stamp(drive[k].t));
    }
    view.preview = &preview;
    const cueing::EngineOutput& out = engine.step(&drive[k], true, &view);
    // THEN every command is within the limits, the limiter never acts, and the acceleration changes
    // no faster than the MPC's jerk bound allows (40 m/s³, its moves ramped over the interval)
    ASSERT_FALSE(platform::check(out.command, s.context.limits).has_value()) << k;
    EXPECT_FALSE(out.limiter_active) << k;
    if (k > 0)
      largest_jerk =
          std::max(largest_jerk,
                   (out.command.acceleration.head<3>() - previous.acceleration.head<3>()).cwiseAbs().maxCoeff() / 0.01);
    previous = out.command;
  }
  EXPECT_LE(largest_jerk, 40.0 * 0.05 / (3 * 0.01) + 1e-6);  // one move's Δu over its ramp ticks
  EXPECT_NE(engine.mode(), cueing::CueingMode::kFault);
  const auto* status = engine.algorithm().prediction_status();
  ASSERT_NE(status, nullptr);
  EXPECT_GT(status->preview_verdicts[static_cast<std::size_t>(prediction::PreviewVerdict::kInconsistent)], 0u);
  EXPECT_EQ(status->predictor, prediction::Predictor::kPedals);  // back on the model (with the pedals)
}

// A preview shorter than the horizon: beyond its last point the reference is what the MPC's own
// model (method 1) predicts from that point as from a present sample — f_z and the roll and pitch
// rates decaying from it to the model's running mean with reference_vibration_time_s, f_x decaying
// the same way to what the car's acceleration and its mean pitch make, f_y and the yaw rate held —
// not the point held (the defect: a bump's sample held for the rest of the horizon; for f_x, a
// rough road's pitching at the head). Known answer, derived by hand: against the same MPC holding
// everything (reference_vibration_time_s 0), with the preview's whole share (no route, no pedals),
// the reference differs by the vestibular model's zero-state response (a stand-alone model at the
// loop rate) to δw_k = δ·(μ − 1)·(1 − e^(−(τ_k − τ_e)/τ_v)) on those three signals for τ_k beyond
// the preview's end τ_e, 0 before: the present settled at m, the preview m + δ from its first point
// (linear from the present before it), the model's running mean m advanced through the preview's
// ticks 1 … 29 by g = 1 − e^(−dt/T_mean) per tick to m + δ·μ. On f_x δw_k = −δ·(1 − e^(−(τ_k −
// τ_e)/τ_v)): the car's speed is constant and its f_x of 0.3 m/s² is its pitch's, g·sin θ, in the
// present and the preview alike, so beyond the end f_x returns to 0.3 (δ's 0.5 is a bump).
TEST(MpcPrediction, BeyondAShortPreviewsEndTheReferenceIsTheModelsPredictionFromItsLastPoint) {
  const double dt = 0.01, tau_v = 0.1, mean_time = 1.0, tau_e = 0.295;
  VehicleSample settled;
  settled.velocity = Vec3(20.0, 0.0, 0.0);
  settled.specific_force = Vec3(0.3, 1.2, -kGravity);
  settled.euler = Vec3(0.0, std::asin(0.3 / kGravity), 0.0);
  settled.angular_velocity = Vec3(0.0, 0.0, 0.06);
  Eigen::Matrix<double, 6, 1> delta;
  delta << 0.5, 0.4, 0.3, 0.03, 0.05, 0.02;  // (f_x, f_y, f_z, ω_x, ω_y, ω_z) of the preview from 0.05 s
  // The preview: points at 0.05 … 0.25 s and its last at 0.295 s, well inside the 0.9 s horizon.
  auto preview_at = [&](std::size_t k) {
    prediction::VehiclePreview p;
    p.state_sequence_number = k + 1;
    p.sequence_number = k + 1;
    p.stamp_ns = stamp(static_cast<double>(k) * dt);
    const bool last_tick = k == 100;
    for (double t : {0.05, 0.1, 0.15, 0.2, 0.25, tau_e}) {
      prediction::PreviewPoint& q = p.samples[p.count++];
      q.dt_s = t;
      q.specific_force = settled.specific_force + (last_tick ? Vec3(delta.head<3>()) : Vec3::Zero());
      q.angular_velocity = settled.angular_velocity + (last_tick ? Vec3(delta.tail<3>()) : Vec3::Zero());
      q.velocity = settled.velocity;
      q.euler = settled.euler;
    }
    return p;
  };
  auto reference_of = [&](double vibration_time) {
    std::map<std::string, ParameterValue> o;
    o["reference_method"] = choice("1");
    o["profile"] = choice("thesis");
    o["reference_vibration_time_s"] = number(vibration_time);
    o["reference_mean_time_s"] = number(mean_time);
    cueing::CueingContext c;
    auto dut = configured_mpc(c, o);
    dut->activate(PlatformState{}, settled);
    PlatformState cmd;
    for (std::size_t k = 0; k <= 100; ++k) {  // tick 100: an MPC step, the preview's share 1 (0.5 s blend)
      EXPECT_EQ(step_with_preview(*dut, preview_at(k), k, settled, dt, cmd), cueing::StepResult::kOk) << k;
    }
    const auto* status = dut->prediction_status();
    EXPECT_EQ(status->preview_weight, 1.0);
    EXPECT_EQ(status->preview, prediction::PreviewVerdict::kUsed);
    return Eigen::VectorXd(dut->reference());
  };
  const Eigen::VectorXd held = reference_of(0.0), decayed = reference_of(tau_v);
  ASSERT_EQ(held.size(), 6 * 18);
  // The running mean through the preview's ticks 1 … 29 (τ_k = k·dt ≤ τ_e; k = 0 is the present).
  const double g = 1.0 - std::exp(-dt / mean_time);
  double mu = 0.0;
  for (int k = 1; k * dt <= tau_e; ++k) mu += (std::min(1.0, k * dt / 0.05) - mu) * g;
  EXPECT_GT(1.0 - mu, 0.5);  // (the mean far from the preview's last point)
  vestibular::VestibularSystem felt(vestibular::reid_nahon_parameters(), dt, false);
  double largest = 0.0, largest_x = 0.0;
  int k = 0;
  for (int i = 0; i < 18; ++i) {
    for (int t = 0; t < 5; ++t, ++k) {
      Eigen::Matrix<double, 6, 1> dw = Eigen::Matrix<double, 6, 1>::Zero();
      const double ahead = k * dt - tau_e;
      if (ahead > 0.0)
        for (int c : {2, 3, 4}) dw(c) = delta(c) * (mu - 1.0) * (1.0 - std::exp(-ahead / tau_v));
      if (ahead > 0.0) dw(0) = -delta(0) * (1.0 - std::exp(-ahead / tau_v));
      felt.step(Vec3(dw(0), dw(1), dw(2) - kGravity), Vec3(dw(3), dw(4), dw(5)));
    }
    // (the stand-alone model's output at a call is its state after the earlier calls' inputs:
    // reference step i, after the inputs of ticks 0 … 5i + 4, is the next call's, on a copy)
    vestibular::VestibularSystem copy = felt;
    const vestibular::Sensation after = copy.step(Vec3(0.0, 0.0, -kGravity), Vec3::Zero());
    for (int a = 0; a < 3; ++a) {
      EXPECT_NEAR(decayed(6 * i + a) - held(6 * i + a), after.angular_velocity(a), 1e-9) << "step " << i;
      EXPECT_NEAR(decayed(6 * i + 3 + a) - held(6 * i + 3 + a), after.specific_force(a), 1e-9) << "step " << i;
    }
    largest = std::max({largest, std::abs(after.specific_force.x()), std::abs(after.specific_force.z()),
                        std::abs(after.angular_velocity.y())});
    largest_x = std::max(largest_x, std::abs(after.specific_force.x()));
  }
  EXPECT_GT(largest, 0.005);    // (a difference a held last point would not show)
  EXPECT_GT(largest_x, 0.005);  // (f_x's too)
}

// What persists of a short preview's last f_x is the car's acceleration: a brake that its
// velocities show (falling 5 m/s² per second) is held beyond the end whole, as is one they do not
// explain at all (velocities left constant: a publisher that does not fill them in) — there the
// preview's f_x cannot be split into acceleration and pitching, and holding it is what the MPC did
// before. Known answer: with only f_x changed (−5 m/s² from the preview's first point), the
// reference is the same with reference_vibration_time_s 0 (everything held) and 0.1 s, to 1e-9.
TEST(MpcPrediction, BeyondAShortPreviewsEndABrakeIsHeldWhetherOrNotItsVelocitiesShowIt) {
  const double dt = 0.01, tau_e = 0.295, brake = -5.0;
  VehicleSample settled;
  settled.velocity = Vec3(20.0, 0.0, 0.0);
  auto reference_of = [&](double vibration_time, bool velocities_show_it) {
    std::map<std::string, ParameterValue> o;
    o["reference_method"] = choice("1");
    o["profile"] = choice("thesis");
    o["reference_vibration_time_s"] = number(vibration_time);
    cueing::CueingContext c;
    auto dut = configured_mpc(c, o);
    dut->activate(PlatformState{}, settled);
    PlatformState cmd;
    for (std::size_t k = 0; k <= 100; ++k) {
      prediction::VehiclePreview p;
      p.state_sequence_number = p.sequence_number = k + 1;
      p.stamp_ns = stamp(static_cast<double>(k) * dt);
      for (double t : {0.05, 0.1, 0.15, 0.2, 0.25, tau_e}) {
        prediction::PreviewPoint& q = p.samples[p.count++];
        q.dt_s = t;
        const bool braking = k == 100;
        q.specific_force = Vec3(braking ? brake : 0.0, 0.0, -kGravity);
        q.velocity = Vec3(20.0 + (braking && velocities_show_it ? brake * (t - 0.04) : 0.0), 0.0, 0.0);
      }
      EXPECT_EQ(step_with_preview(*dut, p, k, settled, dt, cmd), cueing::StepResult::kOk) << k;
    }
    EXPECT_EQ(dut->prediction_status()->preview, prediction::PreviewVerdict::kUsed);
    return Eigen::VectorXd(dut->reference());
  };
  for (bool shown : {true, false}) {
    const Eigen::VectorXd held = reference_of(0.0, shown), decayed = reference_of(0.1, shown);
    ASSERT_EQ(held.size(), decayed.size());
    EXPECT_LT((decayed - held).cwiseAbs().maxCoeff(), 1e-9) << (shown ? "velocities show it" : "they do not");
    EXPECT_GT(held.cwiseAbs().maxCoeff(), 0.1);  // (the brake is in the reference)
  }
}

TEST(MpcPrediction, UpdateWithEverySourceDoesNotAllocate) {
  // GIVEN an MPC with a lap in its context, the drive's preview and the driver's inputs
  const auto drive = vehicle::generate_scenario("thesis-lane-change-brake", 100.0);
  cueing::CueingContext c;
  c.route = prediction::make_route_laps({{"lap", drive}});
  auto dut = configured_mpc(c);
  dut->activate(PlatformState{}, drive[0]);
  PlatformState cmd;
  prediction::VehiclePreview preview;
  auto tick = [&](std::size_t k) {
    prediction::FutureView view;
    view.state_sequence = k + 1;
    view.state_stamp_ns = stamp(drive[k].t);
    view.preview = &preview;
    dut->observe_future(view);
    return dut->update(drive[k], 0.01, cmd);
  };
  for (std::size_t k = 0; k < 100; ++k) {
    preview = prediction::preview_of_drive(drive, k, 1.5, 0.05, k + 1, stamp(drive[k].t));
    ASSERT_EQ(tick(k), cueing::StepResult::kOk);
  }
  // WHEN it runs on, the preview (made outside the guard, as the DDS listener makes it) renewed each tick
  std::size_t allocations = 0;
  for (std::size_t k = 100; k < 600; ++k) {
    preview = prediction::preview_of_drive(drive, k, 1.5, 0.05, k + 1, stamp(drive[k].t));
    otolith::testing::AllocationGuard guard;
    ASSERT_EQ(tick(k), cueing::StepResult::kOk);
    allocations += guard.count();
  }
  // THEN it never allocates
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(dut->prediction_status()->predictor, prediction::Predictor::kPreview);
}

// The combination of sources: a scripted scenario's preview against its known future, and the
// fallback to the model (absent, stale, inconsistent, implausible previews) without a jump.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "controllers/prediction/car_future.hpp"
#include "controllers/vehicle/scenarios.hpp"

using namespace otolith;
using prediction::CarFuture;
using prediction::FutureView;
using prediction::PreviewVerdict;

namespace {
constexpr double kDt = 0.01;
std::int64_t stamp(double t) {
  return std::llround(t * 1e9);
}

struct PreviewRun {
  std::vector<VehicleSample> drive = vehicle::generate_scenario("step-brake", 100.0);
  CarFuture dut;
  explicit PreviewRun(prediction::PredictionSettings s = {}) { dut.configure(s, nullptr, kDt); }
  // One tick at sample k with `preview` (or none).
  void tick(std::size_t k, const prediction::VehiclePreview* preview) {
    FutureView v;
    v.preview = preview;
    v.state_sequence = k + 1;
    v.state_stamp_ns = stamp(drive[k].t);
    dut.observe(drive[k], v);
  }
  prediction::VehiclePreview preview(std::size_t k, double horizon = 2.0) const {
    return prediction::preview_of_drive(drive, k, horizon, 0.05, k + 1, stamp(drive[k].t));
  }
};
}  // namespace

TEST(CarFuture, AScriptedScenariosPreviewIsItsKnownFuture) {
  // GIVEN step-brake (0.8 g from 100 km/h at t = 1 s) with its own 2 s preview at every sample
  PreviewRun run;
  for (std::size_t k = 0; k < 50; ++k) {
    const auto p = run.preview(k);
    run.tick(k, &p);
  }
  EXPECT_EQ(run.dut.preview_verdict(), PreviewVerdict::kUsed);
  EXPECT_EQ(run.dut.preview_weight(), 1.0);  // 50 ticks ≥ the 0.5 s blend
  EXPECT_EQ(run.dut.predictor(), prediction::Predictor::kPreview);
  // WHEN the future is filled at the loop rate over 2 s from t = 0.49 s (the brake 0.51 s ahead)
  const std::size_t now = 49;
  Eigen::Matrix<double, 6, Eigen::Dynamic> out(6, 200);
  prediction::FeltInput w_now;
  w_now << run.drive[now].specific_force + Vec3(0, 0, kGravity), run.drive[now].angular_velocity;
  run.dut.fill(w_now, out);
  // THEN at the preview's own instants (every 0.05 s) it is the drive exactly, and in between the
  // straight line between them (the drive sampled every 0.05 s: the simulator's resolution)
  for (int k = 0; k < 200; ++k) {
    const VehicleSample& truth = run.drive[now + static_cast<std::size_t>(k)];
    prediction::FeltInput w;
    w << truth.specific_force + Vec3(0, 0, kGravity), truth.angular_velocity;
    if (k % 5 == 0) {
      EXPECT_LT((out.col(k) - w).cwiseAbs().maxCoeff(), 1e-9) << k;
    } else {
      const VehicleSample& a = run.drive[now + static_cast<std::size_t>(k - k % 5)];
      const VehicleSample& b = run.drive[now + static_cast<std::size_t>(k - k % 5 + 5)];
      const double u = (k % 5) / 5.0;
      EXPECT_LT((out.col(k).head<3>() - ((1 - u) * a.specific_force + u * b.specific_force + Vec3(0, 0, kGravity)))
                    .cwiseAbs()
                    .maxCoeff(),
                1e-9)
          << k;
    }
  }
  // and the braking 0.51 s ahead is in it: f_x below −5 m/s² a second ahead
  EXPECT_LT(out(0, 100), -5.0);
}

TEST(CarFuture, WithoutAPreviewTheModelKeepsTheReference) {
  PreviewRun run;
  for (std::size_t k = 0; k < 100; ++k) run.tick(k, nullptr);
  EXPECT_EQ(run.dut.preview_verdict(), PreviewVerdict::kNone);
  EXPECT_EQ(run.dut.source_weight(), 0.0);
  EXPECT_EQ(run.dut.predictor(), prediction::Predictor::kPedals);  // step-brake has the driver's inputs
  prediction::PredictionSettings no_pedals;
  no_pedals.use_pedals = false;
  PreviewRun plain(no_pedals);
  for (std::size_t k = 0; k < 100; ++k) plain.tick(k, nullptr);
  EXPECT_EQ(plain.dut.predictor(), prediction::Predictor::kModel);
}

TEST(CarFuture, APreviewThatStopsComingBlendsToTheModelWithoutAJump) {
  // GIVEN a preview used for a second, then no new one (a simulator that stopped mid-brake)
  PreviewRun run;
  std::vector<double> weight;
  prediction::VehiclePreview last;
  for (std::size_t k = 0; k < 300; ++k) {
    if (k < 100) last = run.preview(k);
    run.tick(k, &last);  // the newest received stays the one the loop holds
    weight.push_back(run.dut.preview_weight());
  }
  // THEN it is fresh while it comes, stale once the state it extends is 0.1 s old, and its share
  // falls to 0 over the 0.5 s blend, never by more than dt/blend in a tick
  EXPECT_EQ(weight[99], 1.0);
  EXPECT_EQ(run.dut.preview_verdict(), PreviewVerdict::kStale);
  EXPECT_EQ(weight[299], 0.0);
  double largest = 0.0;
  for (std::size_t k = 1; k < weight.size(); ++k) largest = std::max(largest, std::abs(weight[k] - weight[k - 1]));
  EXPECT_LE(largest, kDt / 0.5 + 1e-12);
  // still 1 until the preview's age passes 0.1 s, 0 by 0.1 + 0.5 s later (and a tick or two)
  EXPECT_EQ(weight[108], 1.0);
  EXPECT_EQ(weight[175], 0.0);
}

// A preview of another moment is refused where its start disagrees with the present, and only
// there: from its start alone it cannot be told from a true one where the drive 1 s later looks
// like the present (the steady brake). Was (disabled 2026-12-23): "never used from the brake's
// onset on", which no start check can meet (ticks 114-117 and 136-149 agree within the tolerance);
// what keeps such a lie harmless is MpcPrediction.APreviewThatLiesNeverTakesTheCommandOutOfItsLimits...
// Known answer from the drive: the first point (0.05 s ahead: drive[k + 105]) within 1.5 m/s² +
// 20 m/s³·0.05 s and 0.07 rad/s + 0.5 rad/s²·0.05 s of the present drive[k] on every axis; the
// share ramping by 0.01 s / 0.5 s per tick towards 1 where used and 0 where not.
TEST(CarFuture, APreviewOfAnotherMomentIsUsedOnlyWhereItsStartAgreesWithThePresent) {
  // GIVEN previews that claim to extend the present state but carry the future of 1 s later (the
  // brake already under way) — a wrong future
  PreviewRun run;
  double weight = 0.0;
  std::size_t refused = 0;
  for (std::size_t k = 50; k < 150; ++k) {
    auto p = run.preview(k + 100);
    p.stamp_ns = stamp(run.drive[k].t);
    p.state_sequence_number = k + 1;
    p.sequence_number = k + 1;
    run.tick(k, &p);
    const VehicleSample& first = run.drive[k + 105];
    const VehicleSample& present = run.drive[k];
    const bool agrees = (first.specific_force - present.specific_force).cwiseAbs().maxCoeff() <= 1.5 + 20.0 * 0.05 &&
                        (first.angular_velocity - present.angular_velocity).cwiseAbs().maxCoeff() <= 0.07 + 0.5 * 0.05;
    // THEN it is used exactly where its start agrees, and its share follows
    EXPECT_EQ(run.dut.preview_verdict() == PreviewVerdict::kUsed, agrees) << k;
    if (!agrees) ++refused;
    weight = std::clamp((agrees ? 1.0 : 0.0), weight - 0.02, weight + 0.02);
    EXPECT_NEAR(run.dut.preview_weight(), weight, 1e-9) << k;
    // before the brake (the preview already braking) never
    if (k + 5 < 100) EXPECT_FALSE(agrees) << k;
  }
  EXPECT_GT(refused, 50u);
  EXPECT_LT(weight, 0.5);  // never the predictor
  // and one that refers to the present state with another stamp is an unknown state
  auto p = run.preview(150);
  p.stamp_ns += 5'000'000;
  run.tick(150, &p);
  EXPECT_EQ(run.dut.preview_verdict(), PreviewVerdict::kInconsistent);
}

TEST(CarFuture, AnImplausiblePreviewIsRefused) {
  PreviewRun run;
  auto p = run.preview(10);
  p.samples[3].specific_force.x() = std::nan("");
  run.tick(10, &p);
  EXPECT_EQ(run.dut.preview_verdict(), PreviewVerdict::kImplausible);
  auto q = run.preview(11);
  q.samples[5].dt_s = q.samples[4].dt_s;  // times not increasing
  run.tick(11, &q);
  EXPECT_EQ(run.dut.preview_verdict(), PreviewVerdict::kImplausible);
  auto r = run.preview(12);
  r.count = 81;
  run.tick(12, &r);
  EXPECT_EQ(run.dut.preview_verdict(), PreviewVerdict::kImplausible);
  EXPECT_EQ(run.dut.preview_weight(), 0.0);
  EXPECT_EQ(run.dut.preview_verdicts()[static_cast<std::size_t>(PreviewVerdict::kImplausible)], 3u);
}

// The start check alone refused true previews where the drive changes faster over the first
// point's 0.05 s lead than the allowance (20 m/s³, 0.5 rad/s²): bumpy-road's heave (257 ticks) and
// the stop of five drives (4-7 ticks each); disabled from 2026-12-23 to 2026-12-24. A wider
// allowance lets a lie of that size through. What passes them: the source's own witness, the
// newest preview used that reaches the present predicted it (CarFuture::vouched_for).
TEST(CarFuture, EveryBuiltInDrivesOwnPreviewIsConsistentWithIt) {
  // The tolerance must let a true preview through on every built-in drive (bumps, the brake's
  // onset, the stop), or the preview would flicker off exactly where it pays.
  for (const auto& s : vehicle::builtin_scenarios()) {
    PreviewRun run;
    run.drive = vehicle::generate_scenario(s.name, 100.0);
    std::size_t refused = 0;
    for (std::size_t k = 0; k < run.drive.size(); ++k) {
      const auto p = run.preview(k, 4.0);
      run.tick(k, &p);
      refused += run.dut.preview_verdict() != PreviewVerdict::kUsed;
    }
    EXPECT_EQ(refused, 0u) << s.name;
  }
}

TEST(CarFuture, ASourceThatStartsToLieIsBelievedForOneFirstPointsLeadAtMost) {
  // GIVEN step-brake with its own preview (points every 0.05 s) until t = 1.5 s, mid-brake, and from
  // then on a lie: the future of the cruise before the brake (its first point f_x = 0 against the
  // present's −7.8 m/s², beyond the start check's 1.5 + 20 × 0.05 m/s²)
  PreviewRun run;
  const std::size_t lie_from = 150;
  std::size_t used_lies = 0, refused_after_lead = 0;
  for (std::size_t k = 0; k < lie_from + 100; ++k) {
    auto p = run.preview(k, 2.0);
    if (k >= lie_from) p = prediction::preview_of_drive(run.drive, 0, 2.0, 0.05, k + 1, stamp(run.drive[k].t));
    run.tick(k, &p);
    if (k < lie_from) continue;
    used_lies += run.dut.preview_verdict() == PreviewVerdict::kUsed;
    refused_after_lead += k >= lie_from + 5 && run.dut.preview_verdict() == PreviewVerdict::kInconsistent;
  }
  // THEN the true previews that reached the present vouch for the lie over the first point's lead
  // (5 ticks) at most; from then on the newest witness is the lie, wrong about the present, and
  // every lie is refused
  EXPECT_LE(used_lies, 5u);
  EXPECT_EQ(refused_after_lead, 95u);
}

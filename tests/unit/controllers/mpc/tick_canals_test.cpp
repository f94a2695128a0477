// The first move's canal bounds over the loop ticks it commits (controllers/mpc/tick_canals.hpp),
// against a canal stepped tick by tick through the ramp (the canal guard's own model at the loop
// period, vestibular::CanalTiltGuard, advanced as the MPC's loop advances it).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "controllers/mpc/tick_canals.hpp"
#include "controllers/vestibular/canal_guard.hpp"
#include "controllers/vestibular/vestibular_model.hpp"

using namespace otolith;

namespace {
constexpr double kDt = 0.01;
constexpr double kDeg = 3.14159265358979323846 / 180.0;

// The felt rate after each of `ticks` loop ticks with the roll rate ramped from `present` to `r` over
// `ramp` ticks, then held, from the guard's canal state (copied).
std::vector<double> felt_over_ramp(vestibular::CanalTiltGuard canal, double present, double r, int ticks, int ramp) {
  std::vector<double> felt;
  for (int m = 0; m < ticks; ++m) {
    canal.advance(present + (r - present) * std::min(1.0, static_cast<double>(m + 1) / ramp));
    felt.push_back(canal.felt());
  }
  return felt;
}

struct Rig {
  vestibular::VestibularParameters p = vestibular::reid_nahon_parameters();
  vestibular::CanalTiltGuard canal;
  mpc::TickCanals ticks;
  double threshold;
  Rig(int steps, int ramp) : canal(p.canal[0], kDt, 1.0), threshold(p.canal[0].threshold_rad_s) {
    ticks.configure(p, kDt, steps, ramp);
  }
  // The same roll body rate into both (pitch and yaw at rest).
  void advance(double roll_rate) {
    canal.advance(roll_rate);
    ticks.advance(Eigen::Vector3d(roll_rate, 0.0, 0.0));
  }
};
}  // namespace

TEST(TickCanals, TheIntervalsEdgeBringsTheWorstTickToTheBandsEdge) {
  // GIVEN the shipped MPC's interval (two loop ticks, the move ramped over both) and the thesis' (five
  // ticks, ramped over three), a roll canal after 0.3 s at 2°/s, the rate now 1°/s
  for (const auto [steps, ramp] : {std::pair{2, 2}, std::pair{5, 3}}) {
    Rig rig(steps, ramp);
    for (int k = 0; k < 30; ++k) rig.advance(2.0 * kDeg);
    rig.advance(1.0 * kDeg);
    EXPECT_NEAR(rig.ticks.felt(0), rig.canal.felt(), 1e-15);
    const double present = 1.0 * kDeg, band = 0.9 * rig.threshold;
    const mpc::TickCanals::Interval r = rig.ticks.rate_interval(0, present, -band, band);
    // THEN the interval contains 0, and ramped to either edge the felt rate after the worst tick is the
    // band's edge (to rounding), slightly beyond either edge beyond the band
    ASSERT_LT(r.lo, 0.0);
    ASSERT_GT(r.hi, 0.0);
    for (const double edge : {r.lo, r.hi}) {
      const auto felt = felt_over_ramp(rig.canal, present, edge, steps, ramp);
      const double worst =
          edge > 0 ? *std::max_element(felt.begin(), felt.end()) : *std::min_element(felt.begin(), felt.end());
      EXPECT_NEAR(worst, edge > 0 ? band : -band, 1e-12) << steps;
      const auto beyond = felt_over_ramp(rig.canal, present, edge + (edge > 0 ? 1e-4 : -1e-4), steps, ramp);
      const double worst_beyond =
          edge > 0 ? *std::max_element(beyond.begin(), beyond.end()) : -*std::min_element(beyond.begin(), beyond.end());
      EXPECT_GT(worst_beyond, band) << steps;
    }
  }
}

TEST(TickCanals, AFeltRateBeyondTheBandIsNotHeldThereLongerThanWithTheRateRampedToRest) {
  // GIVEN a roll canal felt beyond the band and falling, as on the held-out braking-into-turn at
  // 12.98 s (docs/results/prediction.md): 0.4 s at 1.5 × the threshold, the rate now 0.06 × it
  Rig rig(2, 2);
  for (int k = 0; k < 40; ++k) rig.advance(1.5 * rig.threshold);
  rig.advance(0.06 * rig.threshold);
  const double present = 0.06 * rig.threshold, band = 0.9 * rig.threshold;
  ASSERT_GT(rig.canal.felt(), 1.05 * rig.threshold);
  const mpc::TickCanals::Interval r = rig.ticks.rate_interval(0, present, -band, band);
  // THEN no positive rate is allowed (both ticks are beyond the band with the rate ramped to zero,
  // and a positive rate holds them further out)
  EXPECT_NEAR(r.hi, 0.0, 1e-15);
  EXPECT_LT(r.lo, 0.0);
  for (const double felt : felt_over_ramp(rig.canal, present, 0.0, 2, 2)) EXPECT_GT(felt, band);
  // while the guard, which looks 0.05 s ahead and later, allows a rate that keeps the felt rate over
  // the threshold at the next tick
  const auto guard = rig.canal.rate_interval(0.0, -band, band);
  ASSERT_GT(guard.hi, 0.0);
  EXPECT_GT(felt_over_ramp(rig.canal, present, guard.hi, 2, 2)[0], rig.threshold);
}

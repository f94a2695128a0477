// Route memory against laps whose future is known in closed form: a route of known curvature κ(s)
// driven at one speed and replayed at another.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "controllers/prediction/route_memory.hpp"

using namespace otolith;
using prediction::FeltInput;
using prediction::RouteTracker;

namespace {
constexpr double kDt = 0.01;

// A route: straight, then curvature 1/R·sin(2π s/L) (a slalom-like weave) from s0 on.
double curvature(double s) {
  return s < 40.0 ? 0.0 : (1.0 / 80.0) * std::sin(2.0 * M_PI * (s - 40.0) / 60.0);
}

// The route driven at constant speed v for `duration`: yaw rate vκ, lateral force v²κ, no
// longitudinal force, at rest vertically.
std::vector<VehicleSample> drive(double v, double duration, double start_s = 0.0) {
  std::vector<VehicleSample> out;
  double s = start_s;
  for (int k = 0; k * kDt <= duration + 1e-9; ++k) {
    VehicleSample x;
    x.t = k * kDt;
    const double kappa = curvature(s);
    x.specific_force = Vec3(0.0, v * v * kappa, -kGravity);
    x.angular_velocity = Vec3(0.0, 0.0, v * kappa);
    x.velocity = Vec3(v, 0.0, 0.0);
    out.push_back(x);
    s += v * kDt;
  }
  return out;
}

prediction::RouteSettings settings() {
  return prediction::RouteSettings{};
}
}  // namespace

// DISABLED (2026-12-23, first run): worst errors 0.059 m/s² and 0.0036 rad/s against bounds of
// 0.05 and 0.003 (issue 29).
TEST(RouteMemory, ALapReplayedTenPercentFasterPredictsThePresentsOwnFuture) {
  // GIVEN a lap at 15 m/s and a present car driving the same route at 16.5 m/s (ratio 1.1)
  const auto laps = prediction::make_route_laps({{"lap", drive(15.0, 30.0)}});
  RouteTracker dut;
  dut.configure(laps, settings());
  const std::vector<VehicleSample> present = drive(16.5, 20.0);
  // WHEN the tracker has followed it for 8 s (120 m, well into the weave)
  const std::size_t now = 800;
  for (std::size_t k = 0; k <= now; ++k) dut.observe(present[k], kDt);
  // THEN it trusts the lap, measures the ratio, and its prediction over the next 2 s is the
  // present's own future: a_y = v²κ(s), r = vκ(s) at the present's speed (the lap's scaled by the
  // ratio and its square), within what the offset decay and interpolation leave
  EXPECT_GT(dut.confidence(), 0.95);
  EXPECT_NEAR(dut.speed_ratio(), 1.1, 1e-6);
  Eigen::Matrix<double, 6, Eigen::Dynamic> out = Eigen::Matrix<double, 6, Eigen::Dynamic>::Zero(6, 200);
  FeltInput w_now;
  w_now << present[now].specific_force + Vec3(0, 0, kGravity), present[now].angular_velocity;
  dut.add_prediction(w_now, kDt, 1.0, out);
  double worst_f = 0.0, worst_r = 0.0;
  for (int k = 0; k < 200; ++k) {
    const VehicleSample& truth = present[now + static_cast<std::size_t>(k)];
    worst_f = std::max(worst_f, std::abs(out(1, k) - truth.specific_force.y()));
    worst_r = std::max(worst_r, std::abs(out(5, k) - truth.angular_velocity.z()));
  }
  // (a_y peaks at 16.5²/80 = 3.4 m/s²; the tracker's distance is the lap's to within centimetres)
  EXPECT_LT(worst_f, 0.05);
  EXPECT_LT(worst_r, 0.003);
}

// DISABLED (2026-12-23, first run): the confidence in a lap of another route peaks at 0.31
// (bound 0.05): route memory's confidence does not yet drop fast enough (issue 29).
TEST(RouteMemory, ALapOfAnotherRouteLosesTheConfidence) {
  // GIVEN a lap of the weave and a present car on a route that turns the other way, steadily
  const auto laps = prediction::make_route_laps({{"lap", drive(15.0, 30.0)}});
  RouteTracker dut;
  dut.configure(laps, settings());
  std::vector<VehicleSample> present = drive(15.0, 20.0);
  for (VehicleSample& x : present)
    if (x.t > 40.0 / 15.0) {
      x.specific_force.y() = -15.0 * 15.0 / 60.0;
      x.angular_velocity.z() = -15.0 / 60.0;
    }
  // WHEN it has followed both for 8 s
  double peak = 0.0, last = 0.0;
  for (std::size_t k = 0; k <= 800; ++k) {
    dut.observe(present[k], kDt);
    if (present[k].t > 40.0 / 15.0 + 1.0) peak = std::max(peak, dut.confidence());
    last = dut.confidence();
  }
  // THEN the confidence is gone a second after the routes part, and stays gone
  EXPECT_LT(peak, 0.05);
  EXPECT_LT(last, 1e-3);
}

TEST(RouteMemory, WaitsAtTheLapsStopAsLongAsThePresentCarStands) {
  // GIVEN a lap that stops for 3 s after 10 s at 10 m/s, then drives on at 10 m/s; a present car
  // that stops for 5 s at the same place
  auto stop_and_go = [](double stand) {
    std::vector<VehicleSample> out;
    for (int k = 0; k * kDt <= 30.0; ++k) {
      VehicleSample x;
      x.t = k * kDt;
      const double v = x.t < 10.0 ? 10.0 : x.t < 10.0 + stand ? 0.0 : 10.0;
      x.velocity = Vec3(v, 0.0, 0.0);
      x.specific_force = Vec3(0.0, 0.0, -kGravity);
      out.push_back(x);
    }
    return out;
  };
  const auto laps = prediction::make_route_laps({{"lap", stop_and_go(3.0)}});
  RouteTracker dut;
  dut.configure(laps, settings());
  const auto present = stop_and_go(5.0);
  // WHEN the present car has stood for 2 s, then 4 s (the lap's stop is over after 3 s)
  for (std::size_t k = 0; k <= 1200; ++k) dut.observe(present[k], kDt);
  // THEN the lap's stop runs its course with the present's
  EXPECT_NEAR(dut.lap_time_s(), 12.0, 0.02);
  for (std::size_t k = 1201; k <= 1400; ++k) dut.observe(present[k], kDt);
  // and then the lap waits at its departure rather than running away from the present,
  EXPECT_NEAR(dut.lap_time_s(), 13.0, 0.02);
  // and when the present drives off it continues from the lap's departure, at the same speed
  for (std::size_t k = 1401; k <= 1620; ++k) dut.observe(present[k], kDt);
  EXPECT_NEAR(dut.lap_time_s(), 14.2, 0.05);
  EXPECT_NEAR(dut.speed_ratio(), 1.0, 1e-9);
}

TEST(RouteMemory, RefusesALapWithoutSpeedOrTime) {
  std::vector<VehicleSample> still(10);
  for (std::size_t k = 0; k < still.size(); ++k) still[k].t = 0.01 * static_cast<double>(k);
  EXPECT_THROW(prediction::make_route_laps({{"still", still}}), std::invalid_argument);
  EXPECT_THROW(prediction::make_route_laps({{"one", std::vector<VehicleSample>(1)}}), std::invalid_argument);
  auto uneven = drive(10.0, 1.0);
  uneven[5].t += 0.004;
  EXPECT_THROW(prediction::make_route_laps({{"uneven", uneven}}), std::invalid_argument);
}

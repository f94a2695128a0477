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

// A straight drive for `duration`: forward speed v(t) and longitudinal force a(t), at rest vertically.
template <class Speed, class Force>
std::vector<VehicleSample> straight(double duration, Speed v, Force a) {
  std::vector<VehicleSample> out;
  for (int k = 0; k * kDt <= duration; ++k) {
    VehicleSample x;
    x.t = k * kDt;
    x.velocity = Vec3(v(x.t), 0.0, 0.0);
    x.specific_force = Vec3(a(x.t), 0.0, -kGravity);
    out.push_back(x);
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
    return straight(
        30.0, [stand](double t) { return t < 10.0 || t >= 10.0 + stand ? 10.0 : 0.0; }, [](double) { return 0.0; });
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

namespace {
// The present as the engine hands it to the algorithm during the engage fade (CueingEngine::faded).
VehicleSample faded(VehicleSample x, double fade) {
  const double w = prediction::fade_weight(fade);
  const Vec3 rest(0.0, 0.0, -kGravity);
  x.specific_force = rest + w * (x.specific_force - rest);
  x.angular_velocity *= w;
  return x;
}

// A straight rough road: heave h(s) = A·sin(2π s/λ) felt as f_z = v²·h''(s) (z̈ = v² h''), pitching
// the car at v·B·cos(2π s/λ), driven at constant speed v.
std::vector<VehicleSample> rough_road(double v, double duration, double wavelength, double phase) {
  std::vector<VehicleSample> out;
  const double k = 2.0 * M_PI / wavelength, a = 0.004, b = 0.003;
  for (int i = 0; i * kDt <= duration + 1e-9; ++i) {
    VehicleSample x;
    x.t = i * kDt;
    const double s = v * x.t;
    x.specific_force = Vec3(0.0, 0.0, -kGravity - v * v * a * k * k * std::sin(k * s + phase));
    x.angular_velocity = Vec3(0.0, v * b * std::cos(k * s + phase), 0.0);
    x.velocity = Vec3(v, 0.0, 0.0);
    out.push_back(x);
  }
  return out;
}
}  // namespace

TEST(RouteMemory, FollowsALapThroughTheEngageFade) {
  // GIVEN a lap of the weave and the present car on it at the same speed from the weave's start,
  // its motion faded in over 2 s as the engine fades it (fade_weight(t/2))
  const auto laps = prediction::make_route_laps({{"lap", drive(15.0, 30.0, 40.0)}});
  RouteTracker dut;
  dut.configure(laps, settings());
  const std::vector<VehicleSample> present = drive(15.0, 10.0, 40.0);
  auto fade_at = [](std::size_t k) { return std::min(1.0, static_cast<double>(k + 1) * kDt / 2.0); };
  // WHEN it has followed it for 1.5 s (fade 0.75: the motion at 84 %)
  const std::size_t now = 150;
  for (std::size_t k = 0; k <= now; ++k) dut.observe(faded(present[k], fade_at(k)), kDt, fade_at(k), 0.5);
  // THEN its prediction is the present's own future faded as it will be (the fade runs on),
  // within what the offset decay leaves (a_y peaks at 15²/80 = 2.8 m/s²; was: the lap unfaded,
  // 16 % of it too much at once and all of it after 0.3 s, and no confidence)
  Eigen::Matrix<double, 6, Eigen::Dynamic> out = Eigen::Matrix<double, 6, Eigen::Dynamic>::Zero(6, 100);
  const VehicleSample p = faded(present[now], fade_at(now));
  FeltInput w_now;
  w_now << p.specific_force + Vec3(0, 0, kGravity), p.angular_velocity;
  dut.add_prediction(w_now, kDt, 1.0, out);
  double worst = 0.0;
  for (std::size_t k = 0; k < 100; ++k) {
    const VehicleSample truth = faded(present[now + k], fade_at(now + k));
    worst = std::max(worst, std::abs(out(1, static_cast<Eigen::Index>(k)) - truth.specific_force.y()));
  }
  EXPECT_LT(worst, 0.05);
  // and it trusts the lap once the fade is over: the agreement of the unfaded present since its
  // weight reached 0.1 (t = 0.37 s), at about the rise time (1 s) of a lap that says something: was 0
  for (std::size_t k = now + 1; k <= 250; ++k) dut.observe(faded(present[k], fade_at(k)), kDt, fade_at(k), 0.5);
  EXPECT_GT(dut.confidence(), 0.8);
}

TEST(RouteMemory, ARoughRoadIsALapThatSaysSomething) {
  // GIVEN a lap of a straight rough road at 15 m/s (f_z up to ±1.4 m/s², pitch rate ±0.045 rad/s)
  const auto laps = prediction::make_route_laps({{"lap", rough_road(15.0, 30.0, 5.0, 0.0)}});
  RouteTracker same, other;
  same.configure(laps, settings());
  other.configure(laps, settings());
  // WHEN the present drives the same road 10 % faster, and another rough road (other bumps at
  // other places), for 3 s
  const auto present = rough_road(16.5, 10.0, 5.0, 0.0), elsewhere = rough_road(15.0, 10.0, 3.7, 1.0);
  for (std::size_t k = 0; k <= 300; ++k) {
    same.observe(present[k], kDt);
    other.observe(elsewhere[k], kDt);
  }
  // THEN the same road is trusted as a lap that says something is (1 − e^(−3/1 s)), the other not
  // at all (was: the road's signals were not compared, a lap that said nothing: 1 − e^(−0.3) both)
  EXPECT_GT(same.confidence(), 1.0 - std::exp(-3.0) - 0.05);
  EXPECT_LT(other.confidence(), 0.05);
  // and the prediction of the same road is the present's own shake (f_z by the ratio's square)
  Eigen::Matrix<double, 6, Eigen::Dynamic> out = Eigen::Matrix<double, 6, Eigen::Dynamic>::Zero(6, 50);
  FeltInput w_now;
  w_now << present[300].specific_force + Vec3(0, 0, kGravity), present[300].angular_velocity;
  same.add_prediction(w_now, kDt, 1.0, out);
  double worst = 0.0;
  for (std::size_t k = 0; k < 50; ++k)
    worst = std::max(worst,
                     std::abs(out(2, static_cast<Eigen::Index>(k)) - (present[300 + k].specific_force.z() + kGravity)));
  EXPECT_LT(worst, 0.1);  // of ±1.7 m/s²
}

TEST(RouteMemory, TrustsALapThatStandsWhereThePresentStands) {
  // GIVEN a lap that stands 1.3 s at its start, then accelerates at 3 m/s²; a present car that
  // stands 1 s at the same start
  auto launch = [](double stand) {
    return straight(
        10.0, [stand](double t) { return t >= stand ? 3.0 * (t - stand) : 0.0; },
        [stand](double t) { return t >= stand ? 3.0 : 0.0; });
  };
  const auto laps = prediction::make_route_laps({{"lap", launch(1.3)}});
  RouteTracker dut;
  dut.configure(laps, settings());
  const auto present = launch(1.0);
  // WHEN the present is about to drive off
  for (std::size_t k = 0; k < 100; ++k) dut.observe(present[k], kDt);
  // THEN the lap is trusted as one that says something where it agrees (a stop at the same place
  // is a place along the route): 1 − e^(−1 s/1 s) (was: a stop said nothing, 1 − e^(−0.1))
  EXPECT_GT(dut.confidence(), 1.0 - std::exp(-1.0) - 0.02);
}

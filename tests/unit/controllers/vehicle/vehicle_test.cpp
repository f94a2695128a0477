// Tests of the vehicle model, driver and built-in scenarios against expectations derived
// independently of the implementation (linear single-track theory, sign conventions, the
// scenario brief).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "controllers/core/types.hpp"
#include "controllers/vehicle/bicycle_model.hpp"
#include "controllers/vehicle/driver.hpp"
#include "controllers/vehicle/scenarios.hpp"
#include "controllers/vehicle/single_track_model.hpp"

namespace {

using otolith::kGravity;
using otolith::VehicleSample;
using otolith::vehicle::Driver;
using otolith::vehicle::generate_scenario;
using otolith::vehicle::LongitudinalMode;
using otolith::vehicle::LongitudinalPhase;
using otolith::vehicle::Path;
using otolith::vehicle::SingleTrackModel;
using otolith::vehicle::VehicleInputs;
using otolith::vehicle::VehicleOutputs;
using otolith::vehicle::VehicleParams;
using otolith::vehicle::VehicleState;

constexpr double kDt = 1e-3;

/// Scenarios generated once per test binary (each is deterministic).
const std::vector<VehicleSample>& scenario(const std::string& name) {
  static std::map<std::string, std::vector<VehicleSample>> cache;
  auto it = cache.find(name);
  if (it == cache.end()) it = cache.emplace(name, generate_scenario(name)).first;
  return it->second;
}

/// A model of the car `p` driving straight ahead at `vx_m_s`, on the flat road.
SingleTrackModel at_speed(double vx_m_s, const VehicleParams& p = {}) {
  SingleTrackModel model(p);
  VehicleState s;
  s.vx_m_s = vx_m_s;
  model.set_state(s);
  return model;
}

/// Runs the model for `duration_s` with a test-side proportional speed hold on the drive force
/// and a fixed steering angle; returns the last outputs.
VehicleOutputs run_constant_steer(SingleTrackModel& model, double speed_m_s, double steering_rad, double duration_s) {
  VehicleInputs u;
  u.steering_angle_rad = steering_rad;
  VehicleOutputs out;
  const int steps = static_cast<int>(duration_s / kDt);
  for (int k = 0; k < steps; ++k) {
    const double error = speed_m_s - model.state().vx_m_s;
    u.drive_force_n = std::max(0.0, 300.0 + 20000.0 * error);
    out = model.outputs(k * kDt, u);
    model.step(u, kDt);
  }
  return model.outputs(steps * kDt, u);
}

// ------------------------------------------------------------------------------------------------
// Model

TEST(VehicleModel, AtRestSpecificForceIsMinusGExactly) {
  SingleTrackModel model;
  const VehicleInputs u{};
  for (int k = 0; k < 1000; ++k) model.step(u, kDt);
  const VehicleSample s = model.outputs(1.0, u).sample;
  EXPECT_EQ(s.specific_force.x(), 0.0);
  EXPECT_EQ(s.specific_force.y(), 0.0);
  EXPECT_EQ(s.specific_force.z(), -kGravity);
  EXPECT_EQ(s.angular_velocity, otolith::Vec3::Zero());
  EXPECT_EQ(s.angular_acceleration, otolith::Vec3::Zero());
  EXPECT_EQ(s.velocity, otolith::Vec3::Zero());
}

TEST(VehicleModel, AtRestWithBrakeAndSteeringStaysPut) {
  SingleTrackModel model;
  VehicleInputs u;
  u.brake_force_n = 15000.0;
  u.steering_angle_rad = 0.3;
  for (int k = 0; k < 2000; ++k) model.step(u, kDt);
  EXPECT_EQ(model.state().vx_m_s, 0.0);
  EXPECT_EQ(model.state().x_m, 0.0);
  EXPECT_EQ(model.outputs(2.0, u).sample.specific_force.z(), -kGravity);
}

TEST(VehicleModel, CoastingDeceleratesByDragAndRollingResistance) {
  const VehicleParams p;
  SingleTrackModel model = at_speed(30.0, p);
  const VehicleInputs u{};
  for (int k = 0; k < 2000; ++k) model.step(u, kDt);  // let pitch settle
  const VehicleOutputs out = model.outputs(2.0, u);
  const double v = model.state().vx_m_s;
  const double expected = -(0.5 * 1.2 * 0.9 * v * v + 0.012 * p.mass_kg * kGravity) / p.mass_kg;
  EXPECT_NEAR(out.accel_x_m_s2, expected, 0.01 * std::abs(expected));
  // The accelerometer also sees the small nose-down pitch: g sinθ, θ ≈ −2°/g · |a|.
  EXPECT_NEAR(out.sample.specific_force.x(), expected * (1.0 + 0.0349), 0.03 * std::abs(expected));
  EXPECT_NEAR(out.sample.specific_force.y(), 0.0, 1e-12);
}

TEST(VehicleModel, StraightCruiseHasZeroSpecificForceAndDriveBalancesDrag) {
  // At constant speed the net force is zero, so f_x = 0; the tire forces equal drag + rolling.
  const VehicleParams p;
  SingleTrackModel model = at_speed(25.0, p);
  Path path;
  path.straight(1000.0);
  LongitudinalPhase cruise;
  cruise.mode = LongitudinalMode::kSpeed;
  cruise.target = 25.0;
  Driver driver(path, {cruise}, p);
  driver.initialize(otolith::vehicle::observe(model.state(), 0.0, 0.0));
  VehicleOutputs out;
  double accel = 0.0;
  for (int k = 0; k <= 10000; ++k) {
    const VehicleInputs u = driver.update(otolith::vehicle::observe(model.state(), k * kDt, accel), kDt);
    out = model.outputs(k * kDt, u);
    accel = out.accel_x_m_s2;
    model.step(u, kDt);
  }
  const double resistance = 0.5 * 1.2 * 0.9 * 25.0 * 25.0 + 0.012 * p.mass_kg * kGravity;
  EXPECT_NEAR(model.state().vx_m_s, 25.0, 0.01);
  EXPECT_NEAR(out.sample.specific_force.x(), 0.0, 1e-3);
  EXPECT_NEAR(out.sample.specific_force.y(), 0.0, 1e-6);
  EXPECT_NEAR(out.sample.specific_force.z(), -kGravity, 1e-3);
  EXPECT_NEAR(out.sample.longitudinal_force_front + out.sample.longitudinal_force_rear + 0.012 * p.mass_kg * kGravity,
              resistance, 0.01 * resistance);
}

TEST(VehicleModel, SteadyCorneringMatchesLinearSingleTrack) {
  const VehicleParams p;
  const double m = 2081.0;
  const double df = 1.3242;
  const double dr = 1.5328;
  const double cf = 2.0 * 46679.0;  // per axle: two tires of [T Table 4.1]'s per-tire value
  const double cr = 2.0 * 52971.0;
  const double wheelbase = df + dr;
  // δ = L/R + K a_y with K = (m/L)(d_r/C_f − d_f/C_r): r = v δ / (L + K v²).
  const double understeer = m / wheelbase * (dr / cf - df / cr);
  EXPECT_NEAR(otolith::vehicle::understeer_gradient(p), understeer, 1e-12);
  for (const double v : {10.0, 15.0, 20.0}) {
    SingleTrackModel model = at_speed(v, p);
    const double delta = 0.012;
    const VehicleOutputs out = run_constant_steer(model, v, delta, 15.0);
    const VehicleSample& sample = out.sample;
    const double vx = model.state().vx_m_s;
    const double expected_r = vx * delta / (wheelbase + understeer * vx * vx);
    const double r = sample.angular_velocity.z();
    ASSERT_LT(vx * r, 2.0) << "not low lateral acceleration";
    EXPECT_NEAR(r, expected_r, 0.03 * expected_r) << "v = " << v;
    // Specific force: a_y = v r, plus the gravity component of the body roll.
    const double phi = sample.euler.x();
    const double theta = sample.euler.y();
    EXPECT_NEAR(sample.specific_force.y(), vx * r - kGravity * std::cos(theta) * std::sin(phi), 0.01 * vx * r);
    EXPECT_NEAR(sample.specific_force.y(), vx * r, 0.1 * vx * r);
    // Steady roll: 4.5°/g of lateral acceleration, outward.
    EXPECT_NEAR(phi, -0.0785398 * vx * r / kGravity, 0.03 * std::abs(phi));
  }
}

TEST(VehicleModel, UndersteerGradientIsTheThesisXC90s) {
  // K = (m/L)(d_r/C_f − d_f/C_r) with the axle stiffnesses 2 × 46679 and 2 × 52971 N/rad:
  // 2081/2.857 · (1.5328/93358 − 1.3242/105942) = 2.855e-3 rad/(m/s²) = 1.60 °/g.
  const double m = 2081.0, df = 1.3242, dr = 1.5328, cf = 93358.0, cr = 105942.0;
  const double k = m / (df + dr) * (dr / cf - df / cr);
  EXPECT_NEAR(k * kGravity * 180.0 / 3.14159265358979323846, 1.60, 0.01);
  EXPECT_NEAR(otolith::vehicle::understeer_gradient(VehicleParams{}), k, 1e-12);
  // The MPC's linear bicycle model has the same car: its steady yaw rate is v δ / (L + K v²).
  const otolith::vehicle::BicycleParameters bp;
  for (const double v : {10.0, 20.0, 30.0}) {
    otolith::vehicle::BicycleState x;
    x.vx = v;
    otolith::vehicle::BicycleInputs in;
    in.steering_rad = 0.01;
    // Hold the speed (the longitudinal force balances the front tire's drag component) and settle.
    for (int i = 0; i < 20000; ++i) {
      x = otolith::vehicle::bicycle_step(bp, x, in, 1e-3);
      x.vx = v;
    }
    const double expected = v * 0.01 / (df + dr + k * v * v);
    EXPECT_NEAR(x.yaw_rate, expected, 2e-3 * expected) << "v = " << v;
  }
}

// The MPC's reference methods 2 and 3 step the bicycle model by its Ts (0.05 s). Its lateral modes
// are stiff at low speed, eigenvalues about −(C_f + C_r)/(m v_x) = −95.8/v_x 1/s, and explicit
// RK2 with two substeps (h = 0.025 s) is stable only for |hλ| ≤ 2, i.e. above 1.2 m/s: at 1.1 m/s
// it grew by about 1.5 per substep (18 steps of the horizon: 10^6). The step now takes as many
// substeps as the lateral Jacobian's size needs. Compared with the same inputs integrated in 1 ms
// steps (an independent, converged solution).
TEST(VehicleModel, BicycleStepAtTheMpcsSampleTimeIsStableAtWalkingPace) {
  const otolith::vehicle::BicycleParameters bp;
  for (const double v : {1.05, 1.1, 1.5, 3.0, 30.0, 60.0}) {
    otolith::vehicle::BicycleInputs in;
    in.steering_rad = 0.3 * 30.0 / (30.0 + 10.0 * v);  // parking-lot lock at walking pace
    otolith::vehicle::BicycleState coarse{v, 0.2, 0.3}, fine = coarse;
    for (int k = 0; k < 18; ++k) {
      coarse = otolith::vehicle::bicycle_step(bp, coarse, in, 0.05);
      for (int i = 0; i < 50; ++i) fine = otolith::vehicle::bicycle_step(bp, fine, in, 1e-3, 1);
      coarse.vx = fine.vx = v;  // the speed held, as a driven car's
      ASSERT_TRUE(std::isfinite(coarse.vy) && std::isfinite(coarse.yaw_rate)) << "v = " << v << ", step " << k;
      EXPECT_NEAR(coarse.vy, fine.vy, 0.02 * std::abs(fine.vy) + 2e-3) << "v = " << v << ", step " << k;
      EXPECT_NEAR(coarse.yaw_rate, fine.yaw_rate, 0.02 * std::abs(fine.yaw_rate) + 2e-3)
          << "v = " << v << ", step " << k;
    }
  }
}

TEST(VehicleModel, RightTurnRollsLeftSideDown) {
  SingleTrackModel model = at_speed(20.0);
  const VehicleSample sample = run_constant_steer(model, 20.0, 0.03, 5.0).sample;
  EXPECT_GT(sample.angular_velocity.z(), 0.0);
  EXPECT_GT(sample.specific_force.y(), 0.0);
  EXPECT_LT(sample.euler.x(), 0.0);
}

TEST(VehicleModel, BrakingDivesAndAcceleratingSquats) {
  const VehicleParams p;
  {
    SingleTrackModel model = at_speed(20.0, p);
    VehicleInputs u;
    u.brake_force_n = 0.5 * p.mass_kg * kGravity;
    for (int k = 0; k < 1000; ++k) model.step(u, kDt);
    const VehicleSample sample = model.outputs(1.0, u).sample;
    EXPECT_LT(sample.specific_force.x(), -0.45 * kGravity);
    EXPECT_LT(sample.euler.y(), 0.0);
    // About 2°/g of nose-down pitch once settled.
    EXPECT_NEAR(sample.euler.y(), -0.0349066 * 0.5, 0.15 * 0.0349066 * 0.5);
  }
  {
    SingleTrackModel model = at_speed(10.0, p);
    VehicleInputs u;
    u.drive_force_n = 0.3 * p.mass_kg * kGravity;
    for (int k = 0; k < 1000; ++k) model.step(u, kDt);
    const VehicleSample sample = model.outputs(1.0, u).sample;
    EXPECT_GT(sample.specific_force.x(), 0.2 * kGravity);
    EXPECT_GT(sample.euler.y(), 0.0);
  }
}

TEST(VehicleModel, LateralForceSaturatesAtFriction) {
  // Full lock at speed: lateral acceleration bounded by μ g, no blow-up.
  SingleTrackModel model = at_speed(25.0);
  VehicleInputs u;
  u.steering_angle_rad = 0.5;
  double peak = 0.0;
  for (int k = 0; k < 5000; ++k) {
    peak = std::max(peak, std::abs(model.outputs(k * kDt, u).accel_y_m_s2));
    model.step(u, kDt);
  }
  EXPECT_LT(peak, 0.9 * kGravity * 1.02);
  EXPECT_GT(peak, 0.7 * kGravity);
}

TEST(VehicleModel, AngularAccelerationIsDerivativeOfAngularVelocity) {
  SingleTrackModel model = at_speed(20.0);
  VehicleInputs u;
  u.steering_angle_rad = 0.05;
  u.brake_force_n = 3000.0;
  for (int k = 0; k < 300; ++k) model.step(u, kDt);
  const VehicleSample a = model.outputs(0.0, u).sample;
  model.step(u, kDt);
  const VehicleSample b = model.outputs(kDt, u).sample;
  const otolith::Vec3 finite = (b.angular_velocity - a.angular_velocity) / kDt;
  const otolith::Vec3 mean = 0.5 * (a.angular_acceleration + b.angular_acceleration);
  EXPECT_LT((finite - mean).norm(), 1e-3 * std::max(1.0, mean.norm()));
}

// ------------------------------------------------------------------------------------------------
// Scenarios

double lateral_displacement(const std::vector<VehicleSample>& samples, double until_s) {
  double y = 0.0;
  for (std::size_t i = 1; i < samples.size() && samples[i].t <= until_s; ++i) {
    const VehicleSample& s = samples[i];
    const double psi = s.euler.z();
    y += (s.t - samples[i - 1].t) * (s.velocity.x() * std::sin(psi) + s.velocity.y() * std::cos(psi));
  }
  return y;
}

TEST(VehicleScenarios, StepBrakePeaksNearPointEightGAndStopsWithoutReversing) {
  const auto& s = scenario("step-brake");
  double peak = 0.0;
  double min_speed = 1e9;
  for (const VehicleSample& x : s) {
    peak = std::max(peak, -x.specific_force.x());
    min_speed = std::min(min_speed, x.velocity.x());
  }
  EXPECT_NEAR(peak, 0.8 * kGravity, 0.1 * kGravity);
  EXPECT_NEAR(s.front().velocity.x(), 100.0 / 3.6, 1e-9);
  EXPECT_GT(min_speed, -1e-3);  // body-axes velocity; the pitch rebound tilts it by ~1e-5
  // Stands for the last ~3 s.
  for (const VehicleSample& x : s) {
    if (x.t > s.back().t - 2.5) {
      EXPECT_LT(std::abs(x.velocity.x()), 1e-3) << x.t;
    }
  }
}

TEST(VehicleScenarios, AccelerateLaneChangeBrakeReachesHundred) {
  const auto& s = scenario("thesis-accelerate-lane-change-brake");
  double top = 0.0;
  for (const VehicleSample& x : s) top = std::max(top, x.velocity.x());
  EXPECT_GE(top * 3.6, 95.0);
  EXPECT_LE(top * 3.6, 105.0);
  EXPECT_EQ(s.front().velocity.x(), 0.0);
  EXPECT_LT(std::abs(s.back().velocity.x()), 1e-3);
  EXPECT_NEAR(std::abs(lateral_displacement(s, 40.0)), 3.5, 0.3);
}

TEST(VehicleScenarios, ThesisLaneChangeBrake) {
  const auto& s = scenario("thesis-lane-change-brake");
  EXPECT_NEAR(s.front().velocity.x() * 3.6, 45.0, 0.5);
  EXPECT_NEAR(s[1000].velocity.x() * 3.6, 45.0, 0.5);  // settled: steady for the first 1.5 s
  EXPECT_NEAR(s[1000].specific_force.x(), 0.0, 0.05);
  EXPECT_NEAR(std::abs(lateral_displacement(s, 10.0)), 3.5, 0.3);
  double peak_brake = 0.0;
  for (const VehicleSample& x : s) peak_brake = std::max(peak_brake, -x.specific_force.x());
  EXPECT_GT(peak_brake, 0.5 * kGravity);
  EXPECT_LT(peak_brake, 0.65 * kGravity);
  EXPECT_LT(std::abs(s.back().velocity.x()), 1e-3);
}

TEST(VehicleScenarios, SteadyCornerHoldsAboutHalfG) {
  const auto& s = scenario("steady-corner");
  // Between 8 s and 18 s the car is on the constant-radius arc.
  double lo = 1e9;
  double hi = -1e9;
  for (const VehicleSample& x : s) {
    if (x.t < 8.0 || x.t > 18.0) continue;
    const double ay = x.velocity.x() * x.angular_velocity.z();
    lo = std::min(lo, ay);
    hi = std::max(hi, ay);
  }
  EXPECT_GT(lo, 0.38 * kGravity);
  EXPECT_LT(hi, 0.52 * kGravity);
}

// braking-into-turn (issue 24): the car yaws while braking hard (the cab pitched nose-down) and,
// the other way, while accelerating (nose-up), each for a while, and every instant stays inside
// what its tyres give (combined horizontal force under 0.7 g).
TEST(VehicleScenarios, BrakingIntoTurnYawsWhileBrakingAndWhileAccelerating) {
  const auto& s = scenario("braking-into-turn");
  EXPECT_NEAR(s.front().velocity.x() * 3.6, 90.0, 0.5);
  double braking_yaw = 0.0, accelerating_yaw = 0.0, peak_brake = 0.0, peak_horizontal = 0.0;
  for (const VehicleSample& x : s) {
    const double yaw_rate = std::abs(x.angular_velocity.z());
    if (x.specific_force.x() < -0.25 * kGravity && yaw_rate > 8.0 * M_PI / 180.0) braking_yaw += 0.001;
    if (x.specific_force.x() > 0.2 * kGravity && yaw_rate > 8.0 * M_PI / 180.0) accelerating_yaw += 0.001;
    peak_brake = std::max(peak_brake, -x.specific_force.x());
    peak_horizontal = std::max(peak_horizontal, x.specific_force.head<2>().norm());
  }
  EXPECT_GT(braking_yaw, 1.0);       // [s] yaw over 8 °/s while braking over 0.25 g
  EXPECT_GT(accelerating_yaw, 1.0);  // [s] yaw over 8 °/s while accelerating over 0.2 g
  EXPECT_GT(peak_brake, 0.3 * kGravity);
  EXPECT_LT(peak_horizontal, 0.7 * kGravity);
  EXPECT_NEAR(s.back().velocity.x() * 3.6, 60.0, 3.0);
}

TEST(VehicleScenarios, BumpyRoadShakesVertically) {
  const auto& s = scenario("bumpy-road");
  double sum_sq = 0.0;
  double pitch_rate_sq = 0.0;
  int n = 0;
  for (const VehicleSample& x : s) {
    if (x.t < 3.0) continue;
    const double az = x.specific_force.z() + kGravity;
    sum_sq += az * az;
    pitch_rate_sq += x.angular_velocity.y() * x.angular_velocity.y();
    ++n;
  }
  const double rms = std::sqrt(sum_sq / n);
  EXPECT_GT(rms, 0.3);
  EXPECT_LT(rms, 3.0);
  EXPECT_GT(std::sqrt(pitch_rate_sq / n), 0.005);
}

TEST(VehicleScenarios, EveryScenarioIsFiniteBoundedTimedAndDeterministic) {
  const auto& infos = otolith::vehicle::builtin_scenarios();
  ASSERT_EQ(infos.size(), 10u);  // the nine and braking-into-turn (issue 24)
  for (const auto& info : infos) {
    SCOPED_TRACE(info.name);
    EXPECT_FALSE(info.description.empty());
    const auto& a = scenario(info.name);
    const auto b = generate_scenario(info.name);
    ASSERT_EQ(a.size(), static_cast<std::size_t>(std::llround(info.duration_s * 1000.0)) + 1);
    ASSERT_EQ(a.size(), b.size());
    EXPECT_DOUBLE_EQ(a.back().t, info.duration_s);
    for (std::size_t i = 0; i < a.size(); ++i) {
      const VehicleSample& x = a[i];
      ASSERT_EQ(x.t, static_cast<double>(i) / 1000.0);
      ASSERT_TRUE(x.specific_force.allFinite() && x.angular_velocity.allFinite() &&
                  x.angular_acceleration.allFinite() && x.euler.allFinite() && x.velocity.allFinite() &&
                  std::isfinite(x.steering_angle) && std::isfinite(x.longitudinal_force_front) &&
                  std::isfinite(x.longitudinal_force_rear))
          << "t = " << x.t;
      ASSERT_LT(x.specific_force.norm(), 20.0) << "t = " << x.t;
      ASSERT_LE(std::abs(x.steering_angle), 0.6 + 1e-12);
      const VehicleSample& y = b[i];
      const bool same =
          std::memcmp(x.specific_force.data(), y.specific_force.data(), 3 * sizeof(double)) == 0 &&
          std::memcmp(x.angular_velocity.data(), y.angular_velocity.data(), 3 * sizeof(double)) == 0 &&
          std::memcmp(x.angular_acceleration.data(), y.angular_acceleration.data(), 3 * sizeof(double)) == 0 &&
          std::memcmp(x.euler.data(), y.euler.data(), 3 * sizeof(double)) == 0 &&
          std::memcmp(x.velocity.data(), y.velocity.data(), 3 * sizeof(double)) == 0 &&
          std::memcmp(&x.steering_angle, &y.steering_angle, sizeof(double)) == 0 &&
          std::memcmp(&x.longitudinal_force_front, &y.longitudinal_force_front, sizeof(double)) == 0 &&
          std::memcmp(&x.longitudinal_force_rear, &y.longitudinal_force_rear, sizeof(double)) == 0;
      ASSERT_TRUE(same) << "not bit-identical at t = " << x.t;
    }
  }
}

TEST(VehicleScenarios, OtherSampleRatesKeepTheTimeGrid) {
  const auto s = generate_scenario("step-brake", 100.0);
  ASSERT_EQ(s.size(), 801u);
  EXPECT_EQ(s[250].t, 2.5);
  double peak = 0.0;
  for (const VehicleSample& x : s) peak = std::max(peak, -x.specific_force.x());
  EXPECT_NEAR(peak, 0.8 * kGravity, 0.1 * kGravity);
  EXPECT_THROW(generate_scenario("step-brake", 0.0), std::invalid_argument);
}

// Another car (CarVariation): with a real car's brake lag the tires' force follows the lag-free
// car's through a first-order lag, exp(−dt/τ) per step, while the driver's pedal is the same (the
// step brake's first 0.1 s and more, before the driver reacts to a car that brakes later): the pedal leads
// the force, as the MPC's pedal model assumes (docs/design/prediction.md#pedals).
TEST(VehicleScenarios, ARealCarsBrakeLagDelaysTheTireForceBehindThePedal) {
  otolith::vehicle::CarVariation car;
  car.brake_lag_s = 0.15;
  const auto& free = scenario("step-brake");
  const auto lagged = generate_scenario("step-brake", 1000.0, otolith::vehicle::DriverVariation{}, car);
  ASSERT_EQ(lagged.size(), free.size());
  const double dt = free[1].t - free[0].t, a = std::exp(-dt / car.brake_lag_s);
  auto force = [](const VehicleSample& x) { return x.longitudinal_force_front + x.longitudinal_force_rear; };
  std::size_t onset = 0;
  while (free[onset].driver.brake <= 0.0) ++onset;
  double filtered = force(free[onset - 1]), worst = 0.0, apart = 0.0;
  std::size_t k = onset;
  for (; k < free.size() && lagged[k].driver.brake == free[k].driver.brake; ++k) {
    filtered = a * filtered + (1.0 - a) * force(free[k]);
    worst = std::max(worst, std::abs(force(lagged[k]) - filtered));
    apart = std::max(apart, std::abs(force(lagged[k]) - force(free[k])));
  }
  EXPECT_GT(free[k].t - free[onset].t, 0.1) << "the same pedal for the lag's first 0.1 s";
  EXPECT_GT(apart, 4000.0) << "the premise: the lag matters";
  EXPECT_LT(worst, 0.1 * apart);
  EXPECT_THROW(generate_scenario("step-brake", 100.0, otolith::vehicle::DriverVariation{},
                                 otolith::vehicle::CarVariation{-0.1, 0.0}),
               std::invalid_argument);
}

TEST(VehicleScenarios, UnknownNameThrowsListingKnownOnes) {
  try {
    generate_scenario("no-such-drive");
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("unknown scenario 'no-such-drive'"), std::string::npos) << what;
    EXPECT_NE(what.find("step-brake"), std::string::npos) << what;
    EXPECT_NE(what.find("mixed-drive"), std::string::npos) << what;
  }
}

}  // namespace

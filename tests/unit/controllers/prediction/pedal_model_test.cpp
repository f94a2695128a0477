// The pedal model against first-order lags solved by hand, and against the built-in car (which
// integrates its own lags with RK4 inside the full single-track model).
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "controllers/prediction/pedal_model.hpp"
#include "controllers/vehicle/single_track_model.hpp"

using namespace otolith;
using prediction::PedalModel;
using prediction::PedalModelParameters;

namespace {
DriverControls pedals(double throttle, double brake, double wheel = 0.0, double wheel_rate = 0.0) {
  DriverControls d;
  d.valid = true;
  d.throttle = throttle;
  d.brake = brake;
  d.steering_wheel_angle = wheel;
  d.steering_wheel_rate = wheel_rate;
  return d;
}
}  // namespace

TEST(PedalModel, AThrottleStepIsPredictedAsTheEnginesFirstOrderLag) {
  // GIVEN a car at 10 m/s (below the power limit: full throttle is the force limit) that has just
  // gone from no throttle to half throttle
  PedalModelParameters p;
  PedalModel dut;
  dut.configure(p);
  const double v = 10.0, dt = 0.01;
  dut.observe(pedals(0.0, 0.0), v, dt);
  dut.observe(pedals(0.5, 0.0), v, dt);  // the present sample: half throttle from now on
  // WHEN the change of acceleration is predicted over 40 steps of 0.05 s
  std::vector<double> change(40);
  dut.acceleration_change(0.0, v, 0.05, 40, change.data());
  // THEN it is the lag's step response from the present (a sample's pedals act from its instant on,
  // as the built-in car's do, controllers/vehicle/scenarios.cpp): the demand D = 0.5·F_max,
  // ΔF(τ) = D(1 − e^(−τ/T)), divided by the mass (was: from one tick into the lag, which left the
  // prediction a tick behind the car, PedalModel.PredictsTheBuiltInCarsForceThroughItsOwnLags).
  const double demand = 0.5 * p.max_drive_force_n, lag = p.engine_lag_s;
  for (int i = 0; i < 40; ++i) {
    const double tau = (i + 0.5) * 0.05;
    const double expected = demand * (1.0 - std::exp(-tau / lag)) / p.mass_kg;
    EXPECT_NEAR(change[static_cast<std::size_t>(i)], expected, 1e-9) << tau;
  }
  // and the force it believes the engine delivers now is none yet
  EXPECT_NEAR(dut.drive_force_n(), 0.0, 1e-9);
}

TEST(PedalModel, AFullBrakeStopsTheCarWhenTheSpeedRunsOut) {
  // GIVEN a car at 5 m/s cruising (the actuators settled at no pedal), the brake pressed fully
  PedalModelParameters p;
  PedalModel dut;
  dut.configure(p);
  dut.observe(pedals(0.0, 0.0), 5.0, 0.01);
  dut.observe(pedals(0.0, 1.0), 5.0, 0.01);
  std::vector<double> change(60);
  dut.acceleration_change(0.0, 5.0, 0.05, 60, change.data());
  // THEN the deceleration builds with the brake's lag up to the tires' grip (0.9 g: the full pedal
  // asks 1 g) and, once the integrated speed is zero, the car is at rest: no more change from the
  // present (the acceleration now is 0, so the change is 0 again).
  double v = 5.0;
  bool stopped = false;
  for (int i = 0; i < 60; ++i) {
    const double a = change[static_cast<std::size_t>(i)];
    const double tau = (i + 0.5) * 0.05;
    if (!stopped) {
      const double brake = p.max_brake_force_n * (1.0 - std::exp(-tau / p.brake_lag_s));  // from the present
      const double expected = std::max(-brake / p.mass_kg, -p.friction_m_s2);
      EXPECT_NEAR(a, expected, 1e-9) << tau;
      v += a * 0.05;
      if (v <= p.standstill_speed_m_s) stopped = true;
    } else {
      EXPECT_EQ(a, 0.0) << tau;
    }
  }
  EXPECT_TRUE(stopped);
  // 5 m/s at up to 0.9 g is gone within about 0.7 s (0.57 s at a constant 0.9 g, plus the build-up)
  EXPECT_EQ(change[20], 0.0);
}

// A sample's pedals are the car's inputs from its instant on (its force is the lags' response to
// the pedals before): the present sample has the cruise force and the full throttle, and the
// prediction τ ahead is the car's τ after it.
TEST(PedalModel, PredictsTheBuiltInCarsForceThroughItsOwnLags) {
  // GIVEN the built-in car cruising at 20 m/s with the pedals' force balancing drag and rolling
  // resistance, then the throttle stepped to full (the car's lags integrated by its RK4 model)
  vehicle::VehicleParams car;
  car.brake_lag_s = 0.15;  // a real car's (single_track_model.hpp), the pedal model's defaults
  car.engine_lag_s = 0.3;
  vehicle::SingleTrackModel model(car);
  vehicle::VehicleState s;
  s.vx_m_s = 20.0;
  model.set_state(s);
  vehicle::VehicleInputs cruise;
  cruise.drive_force_n = vehicle::driving_resistance_n(car, 20.0);
  model.settle_actuators(cruise);
  PedalModelParameters p;  // the built-in car's by default
  PedalModel dut;
  dut.configure(p);
  dut.observe(vehicle::pedal_positions(car, cruise, 20.0), 20.0, 0.01);
  vehicle::VehicleInputs full;
  full.drive_force_n = vehicle::full_throttle_force_n(car, 20.0);
  dut.observe(vehicle::pedal_positions(car, full, 20.0), 20.0, 0.01);  // the present sample, t = 0
  const double a_now = model.outputs(0.0, cruise).accel_x_m_s2;
  std::vector<double> change(20);
  dut.acceleration_change(a_now, 20.0, 0.05, 20, change.data());
  // WHEN the car drives on at full throttle for a second
  double t = 0.0;
  for (int i = 0; i < 20; ++i) {
    const double tau = (i + 0.5) * 0.05;
    while (t < tau - 1e-9) {
      model.step(full, 0.005);
      t += 0.005;
    }
    // THEN the predicted acceleration follows the car's within what the model leaves out (the
    // power limit's fall with the speed, drag's rise: a few percent of the change)
    const double actual = model.outputs(t, full).accel_x_m_s2 - a_now;
    EXPECT_NEAR(change[static_cast<std::size_t>(i)], actual, 0.03 * std::abs(actual) + 0.02) << tau;
  }
}

TEST(PedalModel, TheWheelsRateGoesOnForTheHoldTime) {
  PedalModelParameters p;
  PedalModel dut;
  dut.configure(p);
  // 1.6 rad/s at the wheel is 0.1 rad/s at the road wheel (ratio 16)
  dut.observe(pedals(0.0, 0.0, 0.0, 1.6), 10.0, 0.01);
  for (double tau : {0.0, 0.1, 0.3, 1.0, 5.0})
    EXPECT_NEAR(dut.steering_change(tau), 0.1 * p.steering_hold_s * (1.0 - std::exp(-tau / p.steering_hold_s)), 1e-12);
  // without an observation, nothing
  PedalModel none;
  none.configure(p);
  EXPECT_EQ(none.steering_change(1.0), 0.0);
  std::vector<double> change(5, 1.0);
  none.acceleration_change(-2.0, 10.0, 0.05, 5, change.data());
  for (double c : change) EXPECT_EQ(c, 0.0);
}

TEST(PedalModel, TheWheelsRateIsLowPassedOverTheFilterTime) {
  // GIVEN a 0.1 s low-pass on the wheel's rate, the wheel still, then turning at 1.6 rad/s
  PedalModelParameters p;
  p.steering_rate_filter_s = 0.1;
  PedalModel dut;
  dut.configure(p);
  dut.observe(pedals(0.0, 0.0, 0.0, 0.0), 10.0, 0.01);
  for (int k = 1; k <= 10; ++k) dut.observe(pedals(0.0, 0.0, 0.0, 1.6), 10.0, 0.01);
  // THEN after 0.1 s the rate the model steers by is (1 − e^(−1)) of the road wheel's 0.1 rad/s
  const double rate = 0.1 * (1.0 - std::exp(-1.0));
  for (double tau : {0.1, 1.0})
    EXPECT_NEAR(dut.steering_change(tau), rate * p.steering_hold_s * (1.0 - std::exp(-tau / p.steering_hold_s)), 1e-12);
  // … and a wheel jittering ±1.6 rad/s every tick is steered by a rate under a tenth of that
  for (int k = 0; k < 100; ++k) dut.observe(pedals(0.0, 0.0, 0.0, k % 2 == 0 ? 1.6 : -1.6), 10.0, 0.01);
  EXPECT_LT(std::abs(dut.steering_change(10.0)), 0.1 * 0.1 * p.steering_hold_s);
}

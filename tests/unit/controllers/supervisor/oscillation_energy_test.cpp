// The oscillation watchdog's energy bound (issue 26): a slow full-speed swing, which reverses too
// rarely for the reversal count, trips it by the mean kinetic energy of its DOF; no built-in drive
// with any algorithm comes near it.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "controllers/registry/algorithm_registry.hpp"
#include "controllers/supervisor/cueing_engine.hpp"
#include "controllers/vehicle/scenarios.hpp"
#include "tests/unit/support/scenarios.hpp"

using namespace otolith;
using cueing::CueingMode;

namespace {
// The engine as the server runs it by default (the head offset of config/otolith.yaml).
cueing::EngineSettings server_settings() {
  cueing::EngineSettings s;
  s.vehicle_head_offset_m = Vec3(0.0, -0.37, -0.65);
  return s;
}

std::unique_ptr<cueing::MotionCueingAlgorithm> configured(const std::string& name, const cueing::CueingContext& c) {
  auto a = cueing::make_algorithm(name);
  a->configure(c, ParameterValues::resolve(a->parameter_specs(), {}));
  return a;
}

// A plausible input: at rest, roll and yaw rates a ±1 rad/s square wave at 0.5 Hz.
VehicleSample square_wave(double t) {
  VehicleSample v;
  v.t = t;
  v.specific_force = Vec3(0.0, 0.0, -kGravity);
  const double sign = std::fmod(t * 0.5, 1.0) < 0.5 ? 1.0 : -1.0;
  v.angular_velocity = Vec3(sign, 0.0, sign);
  return v;
}

// A test double that moves one DOF at a constant speed (its request consistent: the limiter
// passes it on once it has reached it).
class ConstantSpeed final : public cueing::MotionCueingAlgorithm {
 public:
  ConstantSpeed(Dof dof, double speed) : dof_(static_cast<Eigen::Index>(dof)), speed_(speed) {}
  std::string_view name() const override { return "constant-speed"; }
  const std::vector<ParameterSpec>& parameter_specs() const override { return specs_; }
  void configure(const cueing::CueingContext&, const ParameterValues&) override {}
  void activate(const PlatformState& s, const cueing::CueInput&) override { state_ = s; }
  cueing::StepResult update(const cueing::CueInput&, double dt, PlatformState& out) override {
    state_.pose(dof_) += speed_ * dt;
    state_.velocity(dof_) = speed_;
    state_.acceleration(dof_) = 0.0;
    out = state_;
    return cueing::StepResult::kOk;
  }

 private:
  Eigen::Index dof_;
  double speed_;
  PlatformState state_;
  std::vector<ParameterSpec> specs_;
};
}  // namespace

TEST(OscillationEnergy, ASlowFullSpeedSquareWaveTripsTheWatchdogByItsEnergyNotByItsReversals) {
  cueing::CueingContext c;
  const double dt = c.sample_time_s;
  // GIVEN the reversal count alone (the energy bound out of reach): 30 s of the square wave, and
  // the platform swings roll at full speed without a fault (issue 26's finding)
  {
    cueing::EngineSettings s = server_settings();
    s.watchdog.energy_fraction = 1.0;
    cueing::CueingEngine dut(c, s, configured("classical", c));
    double peak_roll_speed = 0.0;
    for (int k = 0; k < 3000; ++k) {
      const VehicleSample in = square_wave(k * dt);
      ASSERT_NE(dut.step(&in, true).mode, CueingMode::kFault) << k << ": " << dut.fault_reason();
      peak_roll_speed = std::max(peak_roll_speed, std::abs(dut.output().command.velocity(3)));
    }
    EXPECT_GT(peak_roll_speed, 0.95 * c.limits[Dof::kRoll].velocity);
    EXPECT_GT(dut.kinetic_energy()[3], 0.3);  // measured 0.38: RMS roll speed 62 % of the full speed
  }
  // WHEN the energy bound is on (the default): FAULT naming roll, within the energy window after
  // the fade-in, and the engine parks from there
  cueing::CueingEngine dut(c, server_settings(), configured("classical", c));
  int k = 0;
  for (; k < 3000 && dut.mode() != CueingMode::kFault; ++k) {
    const VehicleSample in = square_wave(k * dt);
    dut.step(&in, true);
  }
  ASSERT_EQ(dut.mode(), CueingMode::kFault);
  EXPECT_NE(std::string(dut.fault_reason()).find("sustained full-authority motion on roll"), std::string::npos)
      << dut.fault_reason();
  EXPECT_LT(k * dt, 2.0 + 10.0) << "the engage fade-in and one energy window";
  for (int n = 0; n < 6000 && !platform::is_neutral(dut.output().command); ++n) {
    const VehicleSample in = square_wave((k + n) * dt);
    EXPECT_EQ(dut.step(&in, true).mode, CueingMode::kFault);
    ASSERT_FALSE(platform::check(dut.output().command, c.limits).has_value());
  }
  EXPECT_TRUE(platform::is_neutral(dut.output().command));
}

TEST(OscillationEnergy, TheEnergyIsTheWindowsMeanOfTheSquaredFractionOfFullSpeed) {
  cueing::CueingContext c;
  // Room to keep a speed for the whole window: the box only (the legs' stroke would end it) and
  // a box of ±100 m (sway) or ±100 rad (yaw).
  c.workspace = platform::WorkspaceMode::kBox;
  for (const Dof dof : {Dof::kSway, Dof::kYaw}) {
    c.limits[dof].position_min = -100.0;
    c.limits[dof].position_max = 100.0;
  }
  for (const Dof dof : {Dof::kYaw, Dof::kSway}) {
    const auto i = static_cast<std::size_t>(dof);
    const double v_max = c.limits[dof].velocity;
    for (const double fraction : {0.45, 0.52}) {
      SCOPED_TRACE(std::to_string(i) + " at " + std::to_string(fraction));
      cueing::EngineSettings s;
      s.engage_time_s = 0.0;
      cueing::CueingEngine dut(c, s, std::make_unique<ConstantSpeed>(dof, fraction * v_max));
      VehicleSample rest;
      rest.specific_force = Vec3(0.0, 0.0, -kGravity);
      int k = 0;
      for (; k < 2000 && dut.mode() != CueingMode::kFault; ++k) dut.step(&rest, true);
      // 0.45² = 0.2025 stays under the bound of 0.25 for good; 0.52² = 0.2704 trips it on yaw once
      // the window holds 0.25 / 0.2704 of it at that speed (9.25 s of the 10 s window, plus the
      // ramp). A translation is not bounded by its energy (kFirstEnergyBoundedDof): sway at 0.52
      // runs on, its energy reported.
      if (fraction * fraction < 0.25 || dof == Dof::kSway) {
        EXPECT_EQ(k, 2000) << dut.fault_reason();
        EXPECT_NEAR(dut.kinetic_energy()[i], fraction * fraction, 1e-6);
      } else {
        ASSERT_EQ(dut.mode(), CueingMode::kFault);
        EXPECT_NE(std::string(dut.fault_reason()).find("sustained full-authority motion on yaw"), std::string::npos);
        EXPECT_NEAR(k * c.sample_time_s, 10.0 * 0.25 / (fraction * fraction), 0.3);
      }
    }
  }
}

// Every built-in drive with every algorithm, through the engine as the server runs it: no fault,
// and no rotation ever uses half of the energy bound (the translations are not bounded by it).
class WatchdogOnScenario : public ::testing::TestWithParam<std::tuple<std::string, std::string>> {};

TEST_P(WatchdogOnScenario, NoDriveComesWithinHalfOfTheEnergyBound) {
  const auto& [algorithm, scenario] = GetParam();
  cueing::CueingContext c;
  const cueing::EngineSettings s = server_settings();
  cueing::CueingEngine dut(c, s, configured(algorithm, c));
  double peak = 0.0;
  for (const auto& in : vehicle::generate_scenario(scenario, 1.0 / c.sample_time_s)) {
    ASSERT_NE(dut.step(&in, true).mode, CueingMode::kFault) << in.t << ": " << dut.fault_reason();
    const auto e = dut.kinetic_energy();
    for (std::size_t i = cueing::OscillationWatchdogSettings::kFirstEnergyBoundedDof; i < e.size(); ++i)
      peak = std::max(peak, e[i]);
  }
  EXPECT_LT(peak, 0.5 * s.watchdog.energy_fraction);
  std::printf("[measure] %s on %s: peak mean kinetic energy %.3f of the full speed's\n", algorithm.c_str(),
              scenario.c_str(), peak);
}

INSTANTIATE_TEST_SUITE_P(AllAlgorithmsAllScenarios, WatchdogOnScenario,
                         ::testing::Combine(::testing::ValuesIn(cueing::algorithm_names()),
                                            ::testing::ValuesIn(otolith::testing::builtin_scenario_names())),
                         otolith::testing::ParamName());

// Helpers for tests run on every built-in scenario: the scenarios' names as a GoogleTest parameter
// list, the held-out copies' driver, and a parameter's name as a test name (GoogleTest allows
// letters, digits and '_' only).
#pragma once

#include <string>
#include <tuple>
#include <vector>

#include "controllers/vehicle/scenarios.hpp"

namespace otolith::testing {

/// The names of vehicle::builtin_scenarios(), in their order.
inline std::vector<std::string> builtin_scenario_names() {
  std::vector<std::string> names;
  for (const auto& s : vehicle::builtin_scenarios()) names.push_back(s.name);
  return names;
}

/// The driver of the held-out copies of the built-in drives (issue 24's drives the project has not
/// seen; `otolith scenarios --write D --driver speed=1.1,reaction=0.1,noise=0.003,seed=7`): 10 %
/// faster, 0.1 s later on every longitudinal phase, 0.003 rad of steering noise.
inline vehicle::DriverVariation held_out_driver() {
  vehicle::DriverVariation driver;
  driver.speed_scale = 1.1;
  driver.reaction_delay_s = 0.1;
  driver.steering_noise_rad = 0.003;
  driver.seed = 7;
  return driver;
}

/// The car of the held-out copies in a real car: its pedals reach the tires through a real car's
/// lags (brake 0.15 s, engine 0.3 s; `otolith scenarios --write D --driver ... --car
/// brake_lag=0.15,engine_lag=0.3`, docs/design/vehicle-model.md#pedals).
inline vehicle::CarVariation real_car() {
  vehicle::CarVariation car;
  car.brake_lag_s = 0.15;
  car.engine_lag_s = 0.3;
  return car;
}

/// `name` with every '-' as '_'.
inline std::string test_name(std::string name) {
  for (auto& c : name)
    if (c == '-') c = '_';
  return name;
}

/// The test-name generator of a suite whose parameter is a string (a scenario's or an algorithm's
/// name) or a pair of strings (joined by '_').
struct ParamName {
  template <class Info>
  std::string operator()(const Info& info) const {
    return name_of(info.param);
  }
  static std::string name_of(const std::string& p) { return test_name(p); }
  static std::string name_of(const std::tuple<std::string, std::string>& p) {
    return test_name(std::get<0>(p) + "_" + std::get<1>(p));
  }
};

}  // namespace otolith::testing

// No wrong-way cue at the onset (issue 24): while the engine is ENGAGING and for the first second
// after, wherever the car's driver perceives a surge or sway force (its felt f̂x, f̂y beyond the
// otolith threshold), the simulator's driver may not perceive one the other way: that is a false
// cue (docs/design/evaluation.md#false-cues), whether or not the eval's ACTIVE window sees it.
// Checked on the ten built-in drives, each cut 0.5 s after that span. The bound is the perception threshold of
// config/otolith.yaml (vestibular.otoliths x and y: 0.17 m/s²), read from the file, not from what the code reports.
// Before the MPC's felt-sign bounds looked beyond a move still under the threshold, the shipped
// MPC failed on six drives: it pre-positioned the cab for the coming cue (full-throttle: 0.17 m
// back at −1.3 m/s², felt −0.22 m/s² while the car's felt +0.4; double-lane-change: felt −0.36 in
// sway). The four washouts passed as they are.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "controllers/evaluation/evaluation.hpp"
#include "controllers/vehicle/scenarios.hpp"
#include "server/config/server_config.hpp"
#include "server/eval/eval_inputs.hpp"

using namespace otolith;

namespace {
const server::ServerConfig& shipped() {
  static const server::ServerConfig c = server::load_config(OTOLITH_SOURCE_DIR "/config/otolith.yaml");
  return c;
}

class WrongWayCueAtEngage : public ::testing::TestWithParam<std::string> {};
}  // namespace

TEST_P(WrongWayCueAtEngage, NotPerceivedWhileEngagingNorInTheSecondAfter) {
  const auto& config = shipped();
  const evaluation::EvaluationSettings settings = server::evaluation_settings(config);
  const double rate_hz = 1.0 / settings.context.sample_time_s;
  // The span checked ends 1 s after the fade; the drive is cut 0.5 s later (the engine and every
  // algorithm are causal: what comes after the cut changes nothing before it).
  const double span_s = settings.engine.engage_time_s + 1.0;
  for (const char* scenario :
       {"thesis-lane-change-brake", "thesis-accelerate-lane-change-brake", "double-lane-change", "slalom", "step-brake",
        "steady-corner", "full-throttle", "bumpy-road", "braking-into-turn", "mixed-drive"}) {
    auto motion = vehicle::generate_scenario(scenario, rate_hz);
    motion.resize(std::min(motion.size(), static_cast<std::size_t>(std::lround((span_s + 0.5) * rate_hz))));
    const auto r = evaluation::evaluate(motion, server::make_configured_algorithm(config, GetParam()), settings);
    double active_s = -1.0;
    for (int axis = 0; axis < 2; ++axis) {
      const double threshold = config.context.vestibular.otolith[static_cast<std::size_t>(axis)].threshold_m_s2;
      double worst = 0.0, worst_t = 0.0;  // the platform's felt force against the car's perceived one
      int perceived = 0;
      for (const evaluation::SampleRecord& s : r.samples) {
        if (s.mode == cueing::CueingMode::kActive && active_s < 0.0) active_s = s.t;
        if (s.mode != cueing::CueingMode::kEngaging && (active_s < 0.0 || s.t > active_s + 1.0)) continue;
        const double car = s.felt_vehicle.specific_force(axis);
        if (std::abs(car) <= threshold) continue;
        const double against = (car > 0.0 ? 1.0 : -1.0) * s.felt_platform.specific_force(axis);
        if (against < worst) worst = against, worst_t = s.t;
        perceived += against < -threshold ? 1 : 0;
      }
      EXPECT_GE(worst, -threshold) << GetParam() << " on " << scenario << ", axis " << (axis == 0 ? "x" : "y")
                                   << ": felt " << worst << " m/s² the other way at t = " << worst_t << " s, "
                                   << perceived << " samples beyond the threshold";
    }
    EXPECT_GT(active_s, 0.0) << scenario << ": the engine never became ACTIVE";
  }
}

INSTANTIATE_TEST_SUITE_P(ShippedAlgorithms, WrongWayCueAtEngage,
                         ::testing::Values("mpc", "classical", "adaptive", "optimal", "nonlinear"));

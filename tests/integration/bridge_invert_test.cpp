// `otolith bridge --invert`: the words it takes (roll, pitch, yaw flip a rotation; roll-angle,
// pitch-angle, yaw-angle an angle alone — BeamNG's earlier motionSim.lua needs pitch-angle,
// tests/unit/beamng_versions_test.cpp) and a clear usage error for any other. Domain 170, UDP port
// 18470 on loopback.
#include <gtest/gtest.h>

#include "dds_harness.hpp"
#include "usage_error.hpp"

using namespace otolith::testing;

TEST(BridgeInvert, AngleWordsAreTakenAndAnUnknownWordIsAUsageError) {
  const std::string config = test_config(170);
  expect_usage_error({"bridge", "--protocol", "beamng", "--config", config, "--invert", "pitch,nose"}, "invert-nose",
                     "'nose' is not roll, pitch, yaw, roll-angle, pitch-angle or yaw-angle");
  expect_usage_error({"bridge", "--protocol", "beamng", "--config", config, "--invert", "pitch-angles"},
                     "invert-angles", "'pitch-angles' is not");
  const Outcome ok = run_otolith({"bridge", "--protocol", "beamng", "--config", config, "--listen", "127.0.0.1:18470",
                                  "--invert", "roll,pitch-angle,yaw-angle", "--duration", "0.5"},
                                 "invert-ok");
  EXPECT_EQ(ok.exit, std::optional<int>(0)) << ok.stderr_text;
}

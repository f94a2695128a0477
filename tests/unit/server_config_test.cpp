// Configuration: the shipped file loads; every error names file, line and field.
#include <gtest/gtest.h>

#include <unistd.h>

#include <fstream>

#include "server/config/server_config.hpp"

using otolith::server::ConfigError;
using otolith::server::load_config;

namespace {
// A file name of this test's own: ctest runs tests in parallel processes, sharing TempDir().
std::string unique_name(const std::string& name) {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  return std::string(info->test_suite_name()) + "." + info->name() + "." + std::to_string(getpid()) + "." + name;
}

std::string write_file(const std::string& name, const std::string& text) {
  const std::string path = ::testing::TempDir() + unique_name(name);
  std::ofstream(path) << text;
  return path;
}

// Expects load_config to fail with "FILE:LINE:COL: FIELD: ..." containing `what`.
void expect_error(const std::string& yaml, int line, const std::string& field, const std::string& what) {
  const std::string path = write_file("otolith_config_test.yaml", yaml);
  try {
    load_config(path);
    ADD_FAILURE() << "accepted:\n" << yaml;
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.line(), line) << e.what();
    EXPECT_EQ(e.field(), field) << e.what();
    EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    EXPECT_EQ(std::string(e.what()).rfind(path + ":" + std::to_string(line) + ":", 0), 0u) << e.what();
  }
}
}  // namespace

TEST(ServerConfig, TheShippedConfigurationLoadsWithItsDocumentedValues) {
  const auto c = load_config(OTOLITH_SOURCE_DIR "/config/otolith.yaml");
  EXPECT_EQ(c.loop.rate_hz, 100.0);
  EXPECT_DOUBLE_EQ(c.loop.input_timeout_s, 0.1);
  EXPECT_EQ(c.active_algorithm, "classical");
  EXPECT_EQ(c.dds.vehicle_state_topic, "otolith/vehicle_state");
  EXPECT_NEAR(c.context.limits.dof[4].position_max, 25 * M_PI / 180, 1e-12);
  EXPECT_NEAR(c.context.limits.dof[4].position_min, -23 * M_PI / 180, 1e-12);
  EXPECT_NE(c.dds.profile_file.find("dds-loopback.xml"), std::string::npos);
}

TEST(ServerConfig, AnEmptyFileIsTheDefaults) {
  const auto c = load_config(write_file("empty.yaml", ""));
  EXPECT_EQ(c.loop.rate_hz, 100.0);
  EXPECT_TRUE(c.dds.profile_file.empty());
}

TEST(ServerConfig, UnknownFieldIsNamedWithItsLine) {
  expect_error("loop:\n  rate_hz: 100\n  rate_hertz: 50\n", 3, "loop.rate_hertz", "unknown field");
}

TEST(ServerConfig, OutOfRangeValue) {
  expect_error("loop:\n  rate_hz: 5000\n", 2, "loop.rate_hz", "must be in [10, 2000] Hz (got 5000)");
}

TEST(ServerConfig, WrongType) {
  expect_error("engage:\n  auto_engage: maybe\n", 2, "engage.auto_engage", "true or false");
  expect_error("platform:\n  limits:\n    x: {min_m: -0.18, max_m: fast}\n", 3, "platform.limits.x.max_m",
               "must be a number");
}

TEST(ServerConfig, UnknownAlgorithm) {
  expect_error("algorithm: magic\n", 1, "algorithm", "unknown algorithm 'magic'");
}

TEST(ServerConfig, BadAlgorithmParameterPointsAtItsLine) {
  expect_error("algorithms:\n  classical:\n    translation_scale: [0.5, 0.5]\n", 3,
               "algorithms.classical.translation_scale", "expects 3 value(s)");
  expect_error("algorithms:\n  classical:\n    tilt_rate_limit_deg_s: [3.6, 99]\n", 3,
               "algorithms.classical.tilt_rate_limit_deg_s", "must be in [0, 30]");
  expect_error("algorithms:\n  classical:\n    washout: 1\n", 3, "algorithms.classical.washout",
               "unknown parameter");
}

TEST(ServerConfig, SyntaxErrorHasItsLine) {
  expect_error("loop:\n  rate_hz: [100\n", 3, "(syntax)", "");
}

TEST(ServerConfig, MissingProfileFile) {
  expect_error("dds:\n  profile_file: nowhere.xml\n  profile: x\n", 2, "dds.profile_file", "no such file");
}

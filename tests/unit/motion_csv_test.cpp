#include <gtest/gtest.h>

#include <unistd.h>

#include <fstream>

#include "controllers/vehicle/motion_csv.hpp"

using otolith::vehicle::MotionCsvError;
using otolith::vehicle::read_motion_csv;

namespace {
// A file name of this test's own: ctest runs tests in parallel processes, sharing TempDir().
std::string unique_name(const std::string& name) {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  return std::string(info->test_suite_name()) + "." + info->name() + "." + std::to_string(getpid()) + "." + name;
}

std::string write_file(const std::string& text) {
  const std::string path = ::testing::TempDir() + unique_name("motion.csv");
  std::ofstream(path) << text;
  return path;
}
void expect_rejected(const std::string& text, const std::string& where_and_why) {
  const std::string path = write_file(text);
  try {
    read_motion_csv(path);
    ADD_FAILURE() << "accepted";
  } catch (const MotionCsvError& e) {
    EXPECT_NE(std::string(e.what()).find(path + ":" + where_and_why), std::string::npos) << e.what();
  }
}
}  // namespace

TEST(MotionCsv, ReadsRequiredAndOptionalColumnsAndDerivesAngularAcceleration) {
  const auto s = read_motion_csv(write_file(
      "t,f_x,f_y,f_z,w_x,w_y,w_z,yaw\n0,1,2,-9.8,0,0,0,0.5\n0.5,1,2,-9.8,0,0,1,0.6\n1.0,1,2,-9.8,0,0,2,0.7\n"));
  ASSERT_EQ(s.size(), 3u);
  EXPECT_EQ(s[1].specific_force.y(), 2.0);
  EXPECT_EQ(s[2].euler.z(), 0.7);
  EXPECT_NEAR(s[1].angular_acceleration.z(), 2.0, 1e-12);  // (2 − 0) / 1 s
}

TEST(MotionCsv, RejectsMalformedFilesWithLineAndReason) {
  expect_rejected("t,f_x,f_y,f_z,w_x,w_y\n0,0,0,0,0,0\n", "1: missing required column 'w_z'");
  expect_rejected("t,f_x,f_y,f_z,w_x,w_y,w_z,speed\n", "1: unknown column 'speed'");
  expect_rejected("t,f_x,f_y,f_z,w_x,w_y,w_z\n0,0,0,-9.8,0,0,0\n0.1,0,0,-9.8,0,0\n", "3: expected 7 fields, got 6");
  expect_rejected("t,f_x,f_y,f_z,w_x,w_y,w_z\n0,0,0,-9.8,0,0,0\n0.1,abc,0,-9.8,0,0,0\n", "3: field 'f_x' is not a finite number");
  expect_rejected("t,f_x,f_y,f_z,w_x,w_y,w_z\n0,0,0,-9.8,0,0,0\n0,0,0,-9.8,0,0,0\n", "3: t must be strictly increasing");
  expect_rejected("t,f_x,f_y,f_z,w_x,w_y,w_z\n0,0,0,-9.8,0,0,0\n0.1,nan,0,-9.8,0,0,0\n", "3: field 'f_x'");
}

TEST(MotionCsv, RejectsPhysicallyImplausibleMotion) {
  expect_rejected("t,f_x,f_y,f_z,w_x,w_y,w_z\n0,0,0,-9.8,0,0,0\n0.1,60,0,-9.8,0,0,0\n",
                  "3: physically implausible: specific force beyond 50 m/s^2");
}

TEST(MotionCsv, ResamplesNonUniformInput) {
  const auto s = read_motion_csv(write_file(
      "t,f_x,f_y,f_z,w_x,w_y,w_z\n0,0,0,-9.8,0,0,0\n0.3,3,0,-9.8,0,0,0\n1.0,10,0,-9.8,0,0,0\n"));
  const auto r = otolith::vehicle::resample(s, 10.0);
  ASSERT_EQ(r.size(), 11u);
  EXPECT_NEAR(r[2].specific_force.x(), 2.0, 1e-12);
  EXPECT_NEAR(r[5].specific_force.x(), 5.0, 1e-12);
}

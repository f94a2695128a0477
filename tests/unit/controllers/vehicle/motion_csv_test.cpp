#include <gtest/gtest.h>

#include <sys/stat.h>
#include <unistd.h>

#include <fstream>

#include "controllers/core/text_input.hpp"
#include "controllers/vehicle/motion_csv.hpp"
#include "tests/common/scratch_path.hpp"

using otolith::vehicle::MotionCsvError;
using otolith::vehicle::read_motion_csv;

namespace {
using otolith::testing::scratch_path;

std::string write_file(const std::string& text) {
  const std::string path = scratch_path("motion.csv");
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
  expect_rejected("t,f_x,f_y,f_z,w_x,w_y,w_z\n0,0,0,-9.8,0,0,0\n0.1,abc,0,-9.8,0,0,0\n",
                  "3: field 'f_x' is not a finite number");
  expect_rejected("t,f_x,f_y,f_z,w_x,w_y,w_z\n0,0,0,-9.8,0,0,0\n0,0,0,-9.8,0,0,0\n",
                  "3: t must be strictly increasing");
  expect_rejected("t,f_x,f_y,f_z,w_x,w_y,w_z\n0,0,0,-9.8,0,0,0\n0.1,nan,0,-9.8,0,0,0\n", "3: field 'f_x'");
}

TEST(MotionCsv, ASubnormalNumberIsReadAsTheFiniteNumberItIs) {
  // strtod reports ERANGE for a result below DBL_MIN; `otolith scenarios --write mixed-drive` with
  // another driver wrote fl_rear = -1.556756684924959e-308 and its own reader refused the file
  const auto s = read_motion_csv(write_file(
      "t,f_x,f_y,f_z,w_x,w_y,w_z\n0,0,0,-9.8,0,0,0\n0.5,-1.556756684924959e-308,0,-9.8,0,0,0\n1.0,0,0,-9.8,0,0,0\n"));
  ASSERT_EQ(s.size(), 3u);
  EXPECT_EQ(s[1].specific_force.x(), -1.556756684924959e-308);
  expect_rejected("t,f_x,f_y,f_z,w_x,w_y,w_z\n0,0,0,-9.8,0,0,0\n0.1,1e309,0,-9.8,0,0,0\n",
                  "3: field 'f_x' is not a finite number");
}

TEST(MotionCsv, RejectsPhysicallyImplausibleMotion) {
  expect_rejected("t,f_x,f_y,f_z,w_x,w_y,w_z\n0,0,0,-9.8,0,0,0\n0.1,60,0,-9.8,0,0,0\n",
                  "3: physically implausible: specific force beyond 50 m/s^2");
}

TEST(MotionCsv, ResamplesNonUniformInput) {
  const auto s = read_motion_csv(
      write_file("t,f_x,f_y,f_z,w_x,w_y,w_z\n0,0,0,-9.8,0,0,0\n0.3,3,0,-9.8,0,0,0\n1.0,10,0,-9.8,0,0,0\n"));
  const auto r = otolith::vehicle::resample(s, 10.0);
  ASSERT_EQ(r.size(), 11u);
  EXPECT_NEAR(r[2].specific_force.x(), 2.0, 1e-12);
  EXPECT_NEAR(r[5].specific_force.x(), 5.0, 1e-12);
}

// The tiny file of issue 9 (58 bytes there): t = 0 and t = 1e6 used to allocate 1e9 samples at
// 1000 Hz, until the machine ran out of memory. The bound is checked before anything is allocated.
TEST(MotionCsv, ADurationTimesRateBeyondTheBoundIsRefusedBeforeResampling) {
  const std::string text = "t,f_x,f_y,f_z,w_x,w_y,w_z\n0,0,0,-9.8,0,0,0\n1e6,0,0,-9.8,0,0,0\n";
  ASSERT_LT(text.size(), 64u);
  const std::string path = write_file(text);
  try {
    otolith::vehicle::load_motion_csv(path, 1000.0);
    ADD_FAILURE() << "accepted";
  } catch (const MotionCsvError& e) {
    EXPECT_EQ(std::string(e.what()).rfind(path + ": ", 0), 0u) << e.what();
    EXPECT_NE(std::string(e.what()).find("more than the 4194304 allowed"), std::string::npos) << e.what();
  }
  EXPECT_THROW(otolith::vehicle::resample(read_motion_csv(path), 1000.0), std::length_error);
  // An ordinary recording still loads.
  EXPECT_EQ(otolith::vehicle::load_motion_csv(
                write_file("t,f_x,f_y,f_z,w_x,w_y,w_z\n0,0,0,-9.8,0,0,0\n60,0,0,-9.8,0,0,0\n"), 1000.0)
                .size(),
            60001u);
}

// ω_z climbs by 4 rad/s every 10 ms: 400 rad/s² derived (from the first sample on), twice the
// 200 rad/s² a given dw_z may have.
TEST(MotionCsv, TheDerivedAngularAccelerationPassesTheSamePlausibilityCheck) {
  expect_rejected("t,f_x,f_y,f_z,w_x,w_y,w_z\n0,0,0,-9.8,0,0,0\n0.01,0,0,-9.8,0,0,4\n0.02,0,0,-9.8,0,0,8\n",
                  "2: physically implausible: angular acceleration derived from w_* beyond bounds");
  // Given explicitly, the same value is refused by the sample check itself.
  expect_rejected("t,f_x,f_y,f_z,w_x,w_y,w_z,dw_z\n0,0,0,-9.8,0,0,0,0\n0.01,0,0,-9.8,0,0,4,400\n",
                  "3: physically implausible: angular acceleration beyond bounds");
  // A plausible derivative (1 rad/s per second) passes.
  EXPECT_NO_THROW(
      read_motion_csv(write_file("t,f_x,f_y,f_z,w_x,w_y,w_z\n0,0,0,-9.8,0,0,0\n1,0,0,-9.8,0,0,1\n2,0,0,-9.8,0,0,2\n")));
}

TEST(MotionCsv, ControlBytesInErrorLinesAreEscaped) {
  const std::string path = write_file("t,f_x,f_y,f_z,w_x,w_y,w_z,\x1b[2Jevil\x07\n");
  try {
    read_motion_csv(path);
    ADD_FAILURE() << "accepted";
  } catch (const MotionCsvError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("unknown column '\\x1b[2Jevil\\x07'"), std::string::npos) << what;
    for (const char c : what) EXPECT_FALSE(static_cast<unsigned char>(c) < 0x20 || c == 0x7f) << what;
  }
  // Valid UTF-8 stays as it is; a stray byte of it does not.
  EXPECT_EQ(otolith::printable("gr\xc3\xbc\xc3\x9f \xff\x80 \x7f"), "gr\xc3\xbc\xc3\x9f \\xff\\x80 \\x7f");
  EXPECT_EQ(otolith::printable("\xc2\x9b"), "\\xc2\\x9b");  // C1 control (CSI) encoded as UTF-8
}

TEST(MotionCsv, ADirectoryOrAFifoIsRefusedWithoutBlocking) {
  const std::string dir = scratch_path("dir");
  ASSERT_EQ(mkdir(dir.c_str(), 0700), 0);
  try {
    read_motion_csv(dir);
    ADD_FAILURE() << "accepted a directory";
  } catch (const MotionCsvError& e) {
    EXPECT_EQ(std::string(e.what()), dir + ": is a directory, not a file");
  }
  const std::string fifo = scratch_path("fifo");
  ASSERT_EQ(mkfifo(fifo.c_str(), 0600), 0);
  try {
    read_motion_csv(fifo);  // blocked forever before (no writer)
    ADD_FAILURE() << "accepted a FIFO";
  } catch (const MotionCsvError& e) {
    EXPECT_EQ(std::string(e.what()), fifo + ": is not a regular file (a FIFO, socket or device)");
  }
  unlink(fifo.c_str());
  rmdir(dir.c_str());
}

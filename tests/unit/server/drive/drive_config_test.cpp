// The `drive:` section: defaults that map the default rig's stroke onto each protocol, and every
// mistake refused with the file, the line and the field before anything is opened or sent.
#include "server/drive/drive_config.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "server/cli/command_line.hpp"

namespace otolith::server::drive {
namespace {

DriveOverrides over(Protocol p, int outputs = 1) {
  DriveOverrides o;
  o.protocol = p;
  for (int i = 0; i < outputs; ++i) o.udp_targets.push_back("127.0.0.1:" + std::to_string(9000 + i));
  return o;
}

DriveConfig load(const std::string& yaml, const DriveOverrides& o) {
  const ServerConfig server = load_config_from_string(yaml, "rig.yaml", "/tmp");
  return drive_config_from_string(yaml, "rig.yaml", server, o);
}

/// The error of loading `yaml`, which must fail.
std::string error_of(const std::string& yaml, const DriveOverrides& o) {
  try {
    load(yaml, o);
  } catch (const ConfigError& e) {
    return e.what();
  }
  ADD_FAILURE() << "loaded: " << yaml;
  return "";
}

TEST(DriveConfig, TheServerAcceptsAFileWithADriveSectionAndTheDefaultsMapTheStrokeOntoTheProtocol) {
  const std::string yaml = "drive:\n  rate_hz: 100\n";
  EXPECT_NO_THROW(load_config_from_string(yaml, "rig.yaml", "/tmp"));
  const DriveConfig c = load(yaml, over(Protocol::kMotion4SimDirect));
  const auto a = load_config_from_string(yaml, "rig.yaml", "/tmp").context.hexapod.actuator;
  for (std::size_t i = 0; i < kChannels; ++i) {
    EXPECT_EQ(c.safety.limits[i].min, a.min_length_m);
    EXPECT_EQ(c.safety.limits[i].max, a.max_length_m);
    EXPECT_EQ(c.safety.limits[i].home, a.min_length_m);  // fully retracted
    EXPECT_GT(c.safety.limits[i].neutral, a.min_length_m);
    EXPECT_LT(c.safety.limits[i].neutral, a.max_length_m);
    EXPECT_NEAR(c.scaling[i].to_controller(a.min_length_m), 0.0, 1e-6);         // the document's lowest
    EXPECT_NEAR(c.scaling[i].to_controller(a.max_length_m), 16777215.0, 1e-6);  // and highest
    EXPECT_NEAR(c.scaling[i].to_controller(a.mid_length()), 8388607.5, 1e-6);   // the middle
  }
  EXPECT_EQ(c.baud, 250000);  // the Motion4Sim board's
  EXPECT_EQ(c.max_frame_bytes, 28u);
  EXPECT_TRUE(c.safety.exit_to_home);
}

// A serial adapter by its kernel name (/dev/ttyUSBn, /dev/ttyACMn) is allowed (a bench, a pty in
// the tests) but warned about: the number goes to whichever adapter enumerates there, so after a
// replug or a reboot another board may get the frames (this suite's pty tests cross-talked so).
TEST(DriveConfig, ASerialDeviceByItsKernelNameIsWarnedAboutAndAByIdLinkIsNot) {
  DriveOverrides o;
  o.protocol = Protocol::kOdrive;
  o.serial_devices = {"/dev/ttyACM0", "/dev/serial/by-id/usb-ODrive_Robotics_ODrive_3.6_2087377E3548-if00",
                      "/dev/ttyUSB12"};
  const DriveConfig c = load("drive:\n  legs: {scale: 100}\n", o);
  ASSERT_EQ(c.warnings.size(), 2u);
  EXPECT_EQ(c.warnings[0].rfind("/dev/ttyACM0 is a kernel name", 0), 0u) << c.warnings[0];
  EXPECT_NE(c.warnings[0].find("/dev/serial/by-id/"), std::string::npos) << c.warnings[0];
  EXPECT_NE(c.warnings[0].find("the legs swapped"), std::string::npos) << "several boards";
  EXPECT_EQ(c.warnings[1].rfind("/dev/ttyUSB12 ", 0), 0u) << c.warnings[1];
  o.protocol = Protocol::kMotion4SimDirect;
  o.serial_devices = {"/dev/ttyUSB0"};
  const DriveConfig one = load("drive:\n  rate_hz: 100\n", o);
  ASSERT_EQ(one.warnings.size(), 1u);
  EXPECT_EQ(one.warnings[0].find("the legs swapped"), std::string::npos) << "one board";
  for (const std::string d : {"/dev/ttyUSB0x", "/tmp/ttyACM0", "/dev/motion-board", "/dev/ttyUSB"}) {
    o.serial_devices = {d};
    EXPECT_TRUE(load("drive:\n  rate_hz: 100\n", o).warnings.empty()) << d;
  }
  // A name is user input: a long one is a name like another (a std::regex repeat recursed per digit).
  o.serial_devices = {"/dev/ttyACM" + std::string(200000, '7')};
  EXPECT_EQ(load("drive:\n  rate_hz: 100\n", o).warnings.size(), 1u);
}

// drive.odrive.serial_numbers: one per output, in hex as the board's USB serial string (and so its
// /dev/serial/by-id link) gives it, compared upper case without leading zeros; a count or a number
// that cannot be one is refused with the file, line and field.
TEST(DriveConfig, OdriveSerialNumbersAreOnePerOutputInHex) {
  const std::string legs = "drive:\n  legs: {scale: 100}\n";
  const DriveConfig c = load(legs + "  odrive: {serial_numbers: [2087377e3548, 002061384B4D4D, 3682374B3037]}\n",
                             over(Protocol::kOdrive, 3));
  EXPECT_EQ(c.odrive_serial_numbers, (std::vector<std::string>{"2087377E3548", "2061384B4D4D", "3682374B3037"}));
  EXPECT_TRUE(load(legs, over(Protocol::kOdrive, 3)).odrive_serial_numbers.empty()) << "no check unless asked";
  const std::string count = error_of(legs + "  odrive: {serial_numbers: [2087377E3548]}\n", over(Protocol::kOdrive, 3));
  EXPECT_NE(count.find("rig.yaml:3"), std::string::npos) << count;
  EXPECT_NE(count.find("drive.odrive.serial_numbers: must list one serial number per output (3"), std::string::npos)
      << count;
  const std::string hex = error_of(legs + "  odrive: {serial_numbers: [2087377E3548, ODRIVE-2, 3682374B3037]}\n",
                                   over(Protocol::kOdrive, 3));
  EXPECT_NE(hex.find("drive.odrive.serial_numbers[1]: must be the board's serial number in hex"), std::string::npos)
      << hex;
}

TEST(DriveConfig, ASignOfMinusOneMapsTheRetractedLegToTheTopOfTheRange) {
  const DriveConfig c = load("drive:\n  legs: {sign: -1}\n", over(Protocol::kMotion4SimDirect));
  EXPECT_NEAR(c.scaling[0].to_controller(c.safety.limits[0].min), 16777215.0, 1e-6);
  EXPECT_NEAR(c.scaling[0].to_controller(c.safety.limits[0].max), 0.0, 1e-6);
}

TEST(DriveConfig, PerLegScalingOdriveAxesAndATemplate) {
  const DriveConfig od = load(
      "drive:\n"
      "  legs:\n"
      "    - {scale: 100, offset: 1}\n    - {scale: 100, offset: 2}\n    - {scale: 100, offset: 3}\n"
      "    - {scale: 100, offset: 4, sign: -1}\n    - {scale: 100, offset: 5}\n    - {scale: 100, offset: 6}\n"
      "  odrive: {command: q, checksum: false, axes: [[0, 0], [0, 1], [1, 0], [1, 1], [2, 1], [2, 0]]}\n",
      over(Protocol::kOdrive, 3));
  EXPECT_EQ(od.scaling[3].sign, -1.0);
  EXPECT_EQ(od.scaling[5].offset, 6.0);
  // The default range is the stroke mapped: offset .. offset ± 100 · 1.495.
  EXPECT_NEAR(od.scaling[3].range_min, 4.0 - 149.5, 1e-9);
  EXPECT_NEAR(od.scaling[3].range_max, 4.0, 1e-9);
  EXPECT_EQ(od.odrive_command, OdriveCommand::kQ);
  EXPECT_FALSE(od.odrive_checksum);
  EXPECT_EQ(od.odrive_axes[4], (std::array<int, 2>{2, 1}));
  EXPECT_TRUE(od.output_channels[2][4] && od.output_channels[2][5] && !od.output_channels[2][0]);

  const DriveConfig t =
      load("drive:\n  template: {frame: \"<255><Axis1a><Axis2a><Axis3a><Axis4a><Axis5a><Axis6a><10>\", bits: 12}\n",
           over(Protocol::kTemplate));
  EXPECT_EQ(t.frame->bits(), 12);
  EXPECT_NEAR(t.scaling[0].to_controller(t.safety.limits[0].max), 4095.0, 1e-9);
  EXPECT_EQ(t.max_frame_bytes, 14u);
}

TEST(DriveConfig, ThePoseProtocolTakesTheBoxInMillimetresAndDegrees) {
  const DriveConfig c = load("drive:\n  pose: {roll: {sign: -1}}\n", over(Protocol::kMotion4SimPosition));
  EXPECT_EQ(c.space, ChannelSpace::kPose);
  EXPECT_NEAR(c.scaling[0].to_controller(0.1), 100.0, 1e-9);        // x, mm
  EXPECT_NEAR(c.scaling[2].to_controller(0.1), -100.0, 1e-9);       // z down → heave up (ASSUMED)
  EXPECT_NEAR(c.scaling[3].to_controller(M_PI / 180), -1.0, 1e-9);  // roll, deg, its sign flipped
  EXPECT_NEAR(c.scaling[5].to_controller(M_PI / 180), 1.0, 1e-9);   // yaw
  for (const auto& l : c.safety.limits) EXPECT_EQ(l.neutral, 0.0);
}

TEST(DriveConfig, MistakesNameTheFileTheLineAndTheField) {
  struct Case {
    std::string yaml;
    Protocol protocol;
    int outputs;
    std::string expect;  ///< in the message: "rig.yaml:LINE:COL: FIELD: …"
  };
  const Case cases[] = {
      {"drive:\n  colour: red\n", Protocol::kMotion4SimDirect, 1, "rig.yaml:2:3: drive.colour: unknown field"},
      {"drive:\n  legs:\n    range: [0, 1000]\n", Protocol::kMotion4SimDirect, 1,
       "rig.yaml:3:12: drive.legs.range: leg1: the neutral pose (2.56772 m) maps to 7.71775e+06, outside the range [0, "
       "1000]"},
      {"drive:\n  legs: {scale: 1000, range: [0, 100]}\n", Protocol::kOdrive, 3,
       "rig.yaml:2:30: drive.legs.range: leg1:"},
      {"drive:\n  legs: {offset: 5}\n", Protocol::kOdrive, 3, "drive.legs.scale: is required for --protocol odrive"},
      {"drive:\n  home: [1.9, 1.9, 1.9, 1.9, 1.9, 4.0]\n", Protocol::kMotion4SimDirect, 1,
       "rig.yaml:2:35: drive.home: element 5 (4) is outside the stroke [1.88, 3.375]"},
      {"drive:\n  legs:\n    - {}\n    - {}\n", Protocol::kMotion4SimDirect, 1,
       "rig.yaml:3:5: drive.legs: must be one mapping"},
      {"drive:\n  legs: {sign: 2}\n", Protocol::kMotion4SimDirect, 1, "drive.legs.sign:"},
      {"drive:\n  template: {bits: 12}\n", Protocol::kTemplate, 1, "rig.yaml:2:13: drive.template.frame: is required"},
      {"drive:\n  template: {frame: \"<Axis1a\"}\n", Protocol::kTemplate, 1,
       "drive.template.frame: the '<' at character 1"},
      {"drive:\n  template: {frame: \"<Axis1a>\"}\n", Protocol::kMotion4SimDirect, 1,
       "drive.template: is for --protocol template"},
      {"drive:\n  stale_timeout_ms: 5\n", Protocol::kMotion4SimDirect, 1,
       "rig.yaml:2:21: drive.stale_timeout_ms: must be at least"},
      {"drive:\n  exit_to: away\n", Protocol::kMotion4SimDirect, 1,
       "rig.yaml:2:12: drive.exit_to: must be home or neutral"},
      {"platform:\n  workspace: box\n", Protocol::kMotion4SimDirect, 1,
       "rig.yaml:2:14: platform.workspace: box does not bound the legs"},
      {"drive:\n  legs: {scale: 1}\n  odrive: {axes: [[0, 0], [0, 0], [1, 0], [1, 1], [2, 0], [2, 1]]}\n",
       Protocol::kOdrive, 3, "drive.odrive.axes[1]: is also leg 1's axis"},
      {"drive:\n  pose: {x: {range: [0, 10]}}\n", Protocol::kMotion4SimPosition, 1,
       "rig.yaml:2:21: drive.pose.x.range: x:"},
  };
  for (const Case& c : cases) {
    const std::string e = error_of(c.yaml, over(c.protocol, c.outputs));
    EXPECT_NE(e.find(c.expect), std::string::npos) << "expected: " << c.expect << "\ngot: " << e;
  }
  // A serial line too slow for the frames at the rate (8N1: ten bits a byte).
  DriveOverrides serial = over(Protocol::kMotion4SimDirect, 0);
  serial.serial_devices = {"/dev/ttyUSB0"};
  EXPECT_NE(
      error_of("drive:\n  rate_hz: 1000\n", serial).find("drive.baud: 28-byte frames at 1000 Hz need 280000 baud"),
      std::string::npos);
  serial.baud = 500000;
  EXPECT_NO_THROW(load("drive:\n  rate_hz: 1000\n", serial));
  // The command line's own mistakes are usage errors.
  EXPECT_THROW(load("", over(Protocol::kOdrive, 1)), UsageError);            // three boards need three outputs
  EXPECT_THROW(load("", over(Protocol::kMotion4SimDirect, 2)), UsageError);  // one frame stream
  DriveOverrides none;
  EXPECT_THROW(load("", none), UsageError);
}

}  // namespace
}  // namespace otolith::server::drive

// The frames against the documents' own examples, byte offsets typed from the documents (not taken
// from the encoder): docs.motion4sim.com (Direct and Position Motion Mode, its Flypt Mover page),
// flyptmover.com ("The binary output string", "The decimal output string"), the SimTools decimal
// output seen on xsimulator.net ("R127L127"), and
// https://github.com/odriverobotics/ODrive/blob/master/docs/ascii-protocol.md.
#include "server/drive/protocols.hpp"

#include <gtest/gtest.h>

#include <cstring>
#include <string>
#include <vector>

namespace otolith::server::drive {
namespace {

std::vector<std::uint8_t> bytes(const Frame& f) {
  return {f.bytes.begin(), f.bytes.begin() + static_cast<long>(f.size)};
}
std::string text(const Frame& f) {
  return {f.bytes.begin(), f.bytes.begin() + static_cast<long>(f.size)};
}

float f32_le(const Frame& f, std::size_t offset) {
  std::uint32_t u = 0;
  for (int i = 0; i < 4; ++i) u |= static_cast<std::uint32_t>(f.bytes[offset + static_cast<std::size_t>(i)]) << (8 * i);
  float v = 0;
  std::memcpy(&v, &u, sizeof v);
  return v;
}

std::vector<std::uint8_t> template_bytes(const std::string& t, int bits = 16,
                                         TemplateFormat format = TemplateFormat::kBinary,
                                         std::array<std::uint32_t, 6> legs = {}) {
  Frame f;
  TemplateFrame(t, bits, format).encode(legs, f);
  return bytes(f);
}

// Direct Motion Mode: "2 Start Bytes <255><255>, 24 Data Bytes 3 Bytes (24-bit) per channel (up to 8
// channels), 2 Stop Bytes <10><13>", "a fixed length of 28 bytes"; 0x000000 lowest, 0x7FFFFF middle,
// 0xFFFFFF highest.
TEST(DriveProtocols, Motion4SimDirectIs28BytesWithTheDocumentsStartStopAndValues) {
  Frame f;
  encode_motion4sim_direct({0x000000, 0x7FFFFF, 0xFFFFFF, 0x123456, 1, 0xFFFFFE}, f);
  ASSERT_EQ(f.size, 28u);
  EXPECT_EQ(f.bytes[0], 255);
  EXPECT_EQ(f.bytes[1], 255);
  const std::vector<std::uint8_t> axis1 = {0x00, 0x00, 0x00}, axis2 = {0x7F, 0xFF, 0xFF}, axis3 = {0xFF, 0xFF, 0xFF},
                                  axis4 = {0x12, 0x34, 0x56};
  EXPECT_EQ(std::vector<std::uint8_t>(f.bytes.begin() + 2, f.bytes.begin() + 5), axis1);
  EXPECT_EQ(std::vector<std::uint8_t>(f.bytes.begin() + 5, f.bytes.begin() + 8), axis2);   // the middle
  EXPECT_EQ(std::vector<std::uint8_t>(f.bytes.begin() + 8, f.bytes.begin() + 11), axis3);  // the highest
  EXPECT_EQ(std::vector<std::uint8_t>(f.bytes.begin() + 11, f.bytes.begin() + 14), axis4);
  EXPECT_EQ(f.bytes[16], 1);  // axis 5: 0x000001, least significant byte last (ASSUMED order)
  EXPECT_EQ(f.bytes[19], 0xFE);
  // Axes 7 and 8 padded as the Mover page's 6-DOF string does: "000000".
  EXPECT_EQ(std::string(f.bytes.begin() + 20, f.bytes.begin() + 26), "000000");
  EXPECT_EQ(f.bytes[26], 10);
  EXPECT_EQ(f.bytes[27], 13);
}

// The Mover page's string for the same frame, "<255><255><Axis1a>…<Axis6a>000000<10><13>" at 24 bits,
// through the template: the two must be byte for byte the same.
TEST(DriveProtocols, TheMotion4SimMoverStringThroughTheTemplateIsTheDirectFrame) {
  const std::array<std::uint32_t, 6> legs = {0, 0x7FFFFF, 0xFFFFFF, 0x123456, 42, 0xABCDEF};
  Frame direct;
  encode_motion4sim_direct(legs, direct);
  EXPECT_EQ(template_bytes("<255><255><Axis1a><Axis2a><Axis3a><Axis4a><Axis5a><Axis6a>000000<10><13>", 24,
                           TemplateFormat::kBinary, legs),
            bytes(direct));
}

// Position Motion Mode: <252><252>, Sway Surge Heave [mm] Yaw Roll Pitch [deg] as 4-byte floats, two
// 4-byte placeholders "0000", <10><13>: 36 bytes.
TEST(DriveProtocols, Motion4SimPositionIs36BytesWithTheFloatsAtTheDocumentsOffsets) {
  Frame f;
  encode_motion4sim_position({12.5, -30.25, 100.0, -1.5, 2.75, -0.125}, f);
  ASSERT_EQ(f.size, 36u);
  EXPECT_EQ(f.bytes[0], 252);
  EXPECT_EQ(f.bytes[1], 252);
  EXPECT_EQ(f32_le(f, 2), 12.5f);     // sway
  EXPECT_EQ(f32_le(f, 6), -30.25f);   // surge
  EXPECT_EQ(f32_le(f, 10), 100.0f);   // heave
  EXPECT_EQ(f32_le(f, 14), -1.5f);    // yaw
  EXPECT_EQ(f32_le(f, 18), 2.75f);    // roll
  EXPECT_EQ(f32_le(f, 22), -0.125f);  // pitch
  EXPECT_EQ(std::string(f.bytes.begin() + 26, f.bytes.begin() + 34), "00000000");
  EXPECT_EQ(f.bytes[34], 10);
  EXPECT_EQ(f.bytes[35], 13);
}

// flyptmover.com, "The binary output string": <123> is the byte 123; AB<123> is 65, 66, 123;
// <<1234> is 4, 210; <<<<123456> is 0, 1, 226, 64. Its <1234> ("you get just the last byte") is
// refused here instead: a value that does not fit is a mistake in the string.
TEST(DriveProtocols, TemplateLiteralsAreTheMoverDocumentsExamples) {
  const auto with = [](const std::string& literal) {
    return template_bytes(literal + "<Axis1a>", 8, TemplateFormat::kBinary, {7});
  };
  EXPECT_EQ(with("<123>"), (std::vector<std::uint8_t>{123, 7}));
  EXPECT_EQ(with("AB<123>"), (std::vector<std::uint8_t>{65, 66, 123, 7}));
  EXPECT_EQ(with("<<1234>"), (std::vector<std::uint8_t>{4, 210, 7}));
  EXPECT_EQ(with("<<<<123456>"), (std::vector<std::uint8_t>{0, 1, 226, 64, 7}));
  EXPECT_THROW(TemplateFrame("<1234><Axis1a>", 8, TemplateFormat::kBinary), std::invalid_argument);
}

// SimTools' decimal output at 8 bits, as printed by the GameEngine output test on xsimulator.net:
// "R127L127" for both axes at their middle (127 of 0..255).
TEST(DriveProtocols, TemplateDecimalIsTheSimToolsOutput) {
  EXPECT_EQ(template_bytes("R<Axis1a>L<Axis2a>", 8, TemplateFormat::kDecimal, {127, 127}),
            (std::vector<std::uint8_t>{'R', '1', '2', '7', 'L', '1', '2', '7'}));
  EXPECT_EQ(template_bytes("R<Axis1a>L<Axis2a>", 8, TemplateFormat::kDecimal, {5, 255}),
            (std::vector<std::uint8_t>{'R', '5', 'L', '2', '5', '5'}));
}

TEST(DriveProtocols, TemplatePlaceholdersTakeTheirBitsMostSignificantByteFirst) {
  // 10 and 12 bits in two bytes, 16 in two, 24 in three; a value above the top is the top.
  EXPECT_EQ(template_bytes("<Axis1a>", 10, TemplateFormat::kBinary, {1023}), (std::vector<std::uint8_t>{0x03, 0xFF}));
  EXPECT_EQ(template_bytes("<Axis1a>", 12, TemplateFormat::kBinary, {0xABC}), (std::vector<std::uint8_t>{0x0A, 0xBC}));
  EXPECT_EQ(template_bytes("<Axis2a><Axis1a>", 16, TemplateFormat::kBinary, {0x0102, 0x0304}),
            (std::vector<std::uint8_t>{0x03, 0x04, 0x01, 0x02}));
  EXPECT_EQ(template_bytes("<Axis1a>", 8, TemplateFormat::kBinary, {300}), (std::vector<std::uint8_t>{255}));
  TemplateFrame t("[A<Axis1a>][B<Axis3a>]", 16, TemplateFormat::kBinary);
  EXPECT_EQ(t.max_size(), 10u);
  EXPECT_TRUE(t.used()[0]);
  EXPECT_FALSE(t.used()[1]);
  EXPECT_TRUE(t.used()[2]);
}

TEST(DriveProtocols, TemplateMistakesAreRefusedWithTheReason) {
  for (const std::string bad :
       {"<255", "<Axis7a>", "<Axis1b>", "<<Axis1a>", "<-1><Axis1a>", "> <Axis1a>", "<255><10>", ""})
    EXPECT_THROW(TemplateFrame(bad, 16, TemplateFormat::kBinary), std::invalid_argument) << bad;
  EXPECT_THROW(TemplateFrame("<Axis1a>", 9, TemplateFormat::kBinary), std::invalid_argument);
  EXPECT_THROW(TemplateFrame(std::string(600, 'x') + "<Axis1a>", 8, TemplateFormat::kBinary), std::invalid_argument);
  try {
    TemplateFrame("<255><Axis1a", 16, TemplateFormat::kBinary);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("character 6"), std::string::npos) << e.what();
  }
}

// ODrive's ASCII protocol document: "The checksum is calculated as the bitwise xor of all characters before
// the asterisk", its example `r vbus_voltage *93`.
TEST(DriveProtocols, OdriveChecksumIsTheDocumentsExample) {
  const std::string line = "r vbus_voltage ";
  EXPECT_EQ(odrive_checksum(line.data(), line.size()), 93);
}

// `p 0 -2 0 0` (position, velocity feed-forward, torque feed-forward) and `q 0 -2 1 …` (position,
// velocity limit; its optional torque limit is left out: 0 would be no torque).
TEST(DriveProtocols, OdriveLinesAreTheDocumentsExamples) {
  Frame f;
  append_odrive_line(OdriveCommand::kP, 0, -2.0, 0.0, 0, false, f);
  EXPECT_EQ(text(f), "p 0 -2 0 0\n");
  f.size = 0;
  append_odrive_line(OdriveCommand::kQ, 0, -2.0, 1.0, 0, false, f);
  EXPECT_EQ(text(f), "q 0 -2 1\n");
  f.size = 0;
  append_odrive_line(OdriveCommand::kP, 1, 1.25, -0.5, 6, false, f);
  append_odrive_line(OdriveCommand::kP, 0, -20000.0, 0.0, 0, false, f);  // the 0.4 document's counts
  EXPECT_EQ(text(f), "p 1 1.250000 -0.500000 0\np 0 -20000 0 0\n");
  // With a checksum: the XOR of everything before the '*', in decimal.
  f.size = 0;
  append_odrive_line(OdriveCommand::kP, 0, -2.0, 0.0, 0, true, f);
  const std::string body = "p 0 -2 0 0 ";
  EXPECT_EQ(text(f), body + "*" + std::to_string(odrive_checksum(body.data(), body.size())) + "\n");
}

TEST(DriveProtocols, OdriveFeedbackIsPositionAndVelocity) {
  double p = 0, v = 0;
  ASSERT_TRUE(parse_odrive_feedback("1.5 -0.25\n", 10, p, v));
  EXPECT_EQ(p, 1.5);
  EXPECT_EQ(v, -0.25);
  const std::string body = "-3.75 0 ";
  const std::string with = body + "*" + std::to_string(odrive_checksum(body.data(), body.size())) + "\r\n";
  ASSERT_TRUE(parse_odrive_feedback(with.data(), with.size(), p, v));
  EXPECT_EQ(p, -3.75);
  const std::string wrong = body + "*1\n";
  EXPECT_FALSE(parse_odrive_feedback(wrong.data(), wrong.size(), p, v));
  EXPECT_FALSE(parse_odrive_feedback("invalid command\n", 16, p, v));
  EXPECT_FALSE(parse_odrive_feedback("nan 0\n", 6, p, v));
}

TEST(DriveProtocols, FixedPointTextIsExactAndBounded) {
  char out[40];
  const auto fmt = [&](double v, int d) { return std::string(out, format_fixed(v, d, out, sizeof out)); };
  EXPECT_EQ(fmt(0.0, 0), "0");
  EXPECT_EQ(fmt(-0.0000004, 6), "0.000000");  // rounds to zero: no "-0"
  EXPECT_EQ(fmt(-1.0000005, 6), "-1.000001");
  EXPECT_EQ(fmt(123456.5, 0), "123457");
  EXPECT_EQ(fmt(0.05, 3), "0.050");
  EXPECT_EQ(format_fixed(1e13, 0, out, sizeof out), 0u);
  EXPECT_EQ(format_fixed(std::numeric_limits<double>::quiet_NaN(), 3, out, sizeof out), 0u);
}

TEST(DriveProtocols, NamesRoundTrip) {
  for (Protocol p :
       {Protocol::kMotion4SimPosition, Protocol::kMotion4SimDirect, Protocol::kTemplate, Protocol::kOdrive})
    EXPECT_EQ(parse_protocol(protocol_name(p)), p);
  EXPECT_FALSE(parse_protocol("smc3").has_value());
  EXPECT_EQ(protocol_space(Protocol::kMotion4SimPosition), ChannelSpace::kPose);
  EXPECT_EQ(protocol_space(Protocol::kOdrive), ChannelSpace::kLegs);
}

}  // namespace
}  // namespace otolith::server::drive

// The frames `otolith drive` writes, each laid out from its published document (cited next to the
// layout, byte offsets typed from it). Encoding never allocates: frames are fixed buffers.
//
// What the documents leave open is an assumption, marked ASSUMED here and in docs/guide/drive.md
// ("Check on the rig"): a user must check it on the rig before anyone sits in it.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "server/drive/channels.hpp"

namespace otolith::server::drive {

enum class Protocol { kMotion4SimPosition, kMotion4SimDirect, kTemplate, kOdrive };
const char* protocol_name(Protocol protocol);
std::optional<Protocol> parse_protocol(const std::string& name);
/// Motion4Sim's position mode takes a pose; the others take six actuator positions.
ChannelSpace protocol_space(Protocol protocol);

inline constexpr std::size_t kMaxFrameBytes = 512;
/// One frame for one output (a port or a UDP destination).
struct Frame {
  std::array<std::uint8_t, kMaxFrameBytes> bytes{};
  std::size_t size = 0;
};

// ---------------------------------------------------------------------------------------------
// Motion4Sim, position mode (docs.motion4sim.com, "Getting started › Setup your Motion Rig ›
// Position Motion Mode"): 36 bytes, "<252><252>", eight 4-byte values, "<10><13>":
//   offset  0  252, 252                    start bytes
//   offset  2  sway   float32 [mm]
//   offset  6  surge  float32 [mm]
//   offset 10  heave  float32 [mm]
//   offset 14  yaw    float32 [deg]
//   offset 18  roll   float32 [deg]
//   offset 22  pitch  float32 [deg]
//   offset 26  belt (7th actuator, uint32, optional) or a 4-byte placeholder "0000"
//   offset 30  axis 8: a 4-byte placeholder "0000"
//   offset 34  10, 13                      stop bytes (LF, CR)
// ASSUMED: the floats' byte order (the page does not give it): little-endian IEEE 754, the order of
// the controller's own processor; the placeholders as the page writes them, four ASCII '0'; the
// axes' signs (not given): configurable per DOF, defaults in drive_config.cpp.
inline constexpr std::size_t kMotion4SimPositionBytes = 36;
/// `mm_deg` in the page's order: sway, surge, heave [mm], yaw, roll, pitch [deg].
void encode_motion4sim_position(const std::array<double, 6>& mm_deg, Frame& out);

// Motion4Sim, direct mode (docs.motion4sim.com, "… › Direct Motion Mode"): 28 bytes,
//   offset  0  255, 255                    start bytes (the "ID")
//   offset  2  axis 1, 24 bits             0x000000 lowest, 0x7FFFFF middle, 0xFFFFFF highest
//   offset  5  axis 2 … offset 17 axis 6, offset 20 axis 7, offset 23 axis 8 (unused: padding)
//   offset 26  10, 13                      stop bytes (LF, CR)
// The page requires the fixed length of 28 bytes even with fewer actuators. Its Flypt Mover page
// pads a 6-DOF rig's axes 7 and 8 with the text "000000" (six ASCII '0'), as done here.
// ASSUMED: the 24-bit value's byte order (not given): most significant byte first, the order of
// Flypt Mover's binary output string that the page's example is written in ("<<1234>" is bytes
// 4, 210: flyptmover.com, "The binary output string").
inline constexpr std::size_t kMotion4SimDirectBytes = 28;
inline constexpr std::uint32_t kMotion4SimDirectMax = 0xFFFFFF;
/// Six actuator values 0..0xFFFFFF (already inside the range).
void encode_motion4sim_direct(const std::array<std::uint32_t, 6>& axes, Frame& out);

// ---------------------------------------------------------------------------------------------
// Template output: the output-string convention of Flypt Mover ("The binary output string", "The
// decimal output string", flyptmover.com) and SimTools, which most DIY controller boards accept:
//   text            its bytes as they are ("AB" is 65, 66)
//   <N>             one byte of value N (0..255): "<255>", "<10>", "<13>"
//   <<N>, <<<N> …   N in as many bytes as there are '<', most significant first ("<<1234>" is 4,
//                   210; "<<<<123456>" is 0, 1, 226, 64), as in Mover's binary strings
//   <Axis1a>…<Axis6a>  leg 1..6's value: in `bits` (8, 10, 12, 16 or 24; 0 .. 2^bits − 1, the stroke
//                   mapped onto it unless the legs' scaling says otherwise), binary (⌈bits/8⌉
//                   bytes, most significant first) or decimal (ASCII digits, no padding: SimTools'
//                   "R127L127" at 8 bits)
// A '<' that opens none of these, a value that does not fit, or a frame longer than kMaxFrameBytes
// is refused at start (std::invalid_argument with the reason; the config names file and line).
enum class TemplateFormat { kBinary, kDecimal };
class TemplateFrame {
 public:
  TemplateFrame(const std::string& text, int bits, TemplateFormat format);  // throws std::invalid_argument
  void encode(const std::array<std::uint32_t, 6>& legs, Frame& out) const;
  /// The largest frame it can make (every placeholder at its widest).
  std::size_t max_size() const { return max_size_; }
  int bits() const { return bits_; }
  std::uint32_t max_value() const { return (bits_ >= 32) ? 0xFFFFFFFFu : ((1u << bits_) - 1u); }
  /// Which legs appear (a leg that does not is not sent).
  const std::array<bool, 6>& used() const { return used_; }

 private:
  struct Piece {
    int leg = -1;                       ///< −1: literal bytes
    std::vector<std::uint8_t> literal;  ///< allocated at construction only
  };
  std::vector<Piece> pieces_;
  int bits_ = 8;
  TemplateFormat format_ = TemplateFormat::kBinary;
  std::size_t max_size_ = 0;
  std::array<bool, 6> used_{};
};

// ---------------------------------------------------------------------------------------------
// ODrive, ASCII protocol (https://github.com/odriverobotics/ODrive/blob/master/docs/ascii-protocol.md), one line per
// axis and tick, "command *checksum ; comment" ending in a new line:
//   p motor position velocity_ff torque_ff   streaming set-points ("if you have a realtime
//                                            controller that is streaming setpoints", the
//                                            document's recommendation): `p 0 -2 0 0`
//   q motor position velocity_lim torque_lim one set-point at a time, with limits: `q 0 -2 1 0.1`
//   f motor  →  "pos vel"                    feedback (used for `home: controller`)
// position in turns (firmware 0.5; counts in the 0.4 document's `p 0 -20000 0 0`), velocities in
// turns/s (counts/s); motor 0 or 1. The checksum is the XOR of every character before the '*'
// (the document's example: `r vbus_voltage *93`); a line whose checksum is wrong is ignored by the
// ODrive, so a corrupted line never moves an axis. Both p and q update the axis' watchdog.
enum class OdriveCommand { kP, kQ };
struct OdriveAxis {
  int leg = 0;    ///< 0..5
  int motor = 0;  ///< 0 or 1
};
/// XOR of the bytes of `text` (the document's checksum).
std::uint8_t odrive_checksum(const char* text, std::size_t size);
/// Appends one command line (position and its second argument, velocity_ff or velocity_lim, in
/// controller units; p's torque_ff is 0, q's torque_lim left out). `decimals`: 6 for turns, 0 for
/// counts. Never allocates.
void append_odrive_line(OdriveCommand command, int motor, double position, double second, int decimals, bool checksum,
                        Frame& out);
/// Parses a feedback reply "pos vel" (an optional " *NN" checksum is checked). False if malformed.
bool parse_odrive_feedback(const char* line, std::size_t size, double& position, double& velocity);

/// Formats `value` with `decimals` fractional digits into `out` (no locale, no allocation); returns
/// the characters written, 0 if it does not fit or |value| ≥ 1e12.
std::size_t format_fixed(double value, int decimals, char* out, std::size_t capacity);

}  // namespace otolith::server::drive

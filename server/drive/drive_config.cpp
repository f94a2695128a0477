#include "server/drive/drive_config.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

#include "controllers/kinematics/hexapod.hpp"
#include "server/cli/command_line.hpp"
#include "server/config/yaml_reader.hpp"

namespace otolith::server::drive {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;
const char* const kLegNames[kChannels] = {"leg1", "leg2", "leg3", "leg4", "leg5", "leg6"};
const char* const kDofKeys[kChannels] = {"x", "y", "z", "roll", "pitch", "yaw"};

/// The first node that is in the file (for an error's line when the field itself is a default).
YAML::Node first_of(std::initializer_list<YAML::Node> nodes) {
  for (const auto& n : nodes)
    if (n && n.Mark().line >= 0) return n;
  return YAML::Node();
}

/// `parent[key]` if the file has it (null counts as absent), else an empty mapping that is not in
/// the file, so that absent sections read as all defaults.
YAML::Node child(const YAML::Node& parent, const std::string& key) {
  if (parent && parent.IsMap()) {
    const YAML::Node n = parent[key];
    if (n && !n.IsNull()) return n;
  }
  return YAML::Node(YAML::NodeType::Map);
}

std::string number_text(double v) {
  return format_number(v);
}

/// What one protocol can carry, in controller units.
struct Representable {
  double min = -1e12, max = 1e12;
  bool integer = false;
};

Representable representable(const DriveConfig& c) {
  switch (c.protocol) {
    case Protocol::kMotion4SimDirect:
      return {0.0, static_cast<double>(kMotion4SimDirectMax), true};
    case Protocol::kTemplate:
      return {0.0, static_cast<double>(c.frame->max_value()), true};
    case Protocol::kMotion4SimPosition:
      return {-1e6, 1e6, false};  // float32 mm / deg
    case Protocol::kOdrive:
      return {-1e11, 1e11, c.odrive_counts};  // fixed-point text
  }
  return {};
}

/// /dev/ttyUSBn or /dev/ttyACMn: a USB serial adapter by the number the kernel gave it (by hand, not
/// std::regex: libstdc++'s matcher recurses per character of a repeat, and the name is user input).
bool is_kernel_serial_name(const std::string& device) {
  for (const char* prefix : {"/dev/ttyUSB", "/dev/ttyACM"}) {
    const std::size_t n = std::strlen(prefix);
    if (device.size() > n && device.compare(0, n, prefix) == 0 &&
        std::all_of(device.begin() + static_cast<std::ptrdiff_t>(n), device.end(),
                    [](char ch) { return ch >= '0' && ch <= '9'; }))
      return true;
  }
  return false;
}

class DriveReader {
 public:
  DriveReader(const YamlReader& r, const YAML::Node& root, const ServerConfig& server, const DriveOverrides& o)
      : r_(r), root_(root), drive_(child(root, "drive")), server_(server), o_(o) {}

  DriveConfig read() {
    DriveConfig c;
    c.source_file = r_.file();
    c.protocol = o_.protocol;
    c.space = protocol_space(c.protocol);
    r_.section(drive_, "drive",
               {"rate_hz", "phase_lock", "phase_offset_ms", "realtime_priority", "stale_timeout_ms", "hold_s",
                "rearm_s", "ramp_fraction", "brake_fraction", "join_timeout_s", "exit_to", "home", "baud", "legs",
                "pose", "template", "odrive"});
    check_workspace(c);
    read_timing(c);
    read_outputs(c);
    read_protocol_sections(c);
    read_limits(c);
    read_scaling(c);
    if (c.protocol == Protocol::kOdrive) c.max_frame_bytes = odrive_frame_bytes(c);
    read_home(c);
    check_ranges(c);
    check_line_capacity(c);
    return c;
  }

 private:
  [[noreturn]] void fail(const YAML::Node& node, const std::string& field, const std::string& reason) const {
    r_.fail(first_of({node, drive_, root_}), field, reason);
  }

  void check_workspace(const DriveConfig& c) const {
    const auto mode = server_.context.workspace;
    const YAML::Node at = child(child(root_, "platform"), "workspace");
    if (c.space == ChannelSpace::kLegs && mode == platform::WorkspaceMode::kBox)
      fail(at, "platform.workspace",
           std::string("box does not bound the legs: otolith drive --protocol ") + protocol_name(c.protocol) +
               " needs actuators or both, so that no command leaves the stroke or the legs' speed");
    if (c.space == ChannelSpace::kPose && mode == platform::WorkspaceMode::kActuators)
      fail(at, "platform.workspace",
           "actuators does not bound the pose: otolith drive --protocol motion4sim-position needs box or both");
  }

  void read_timing(DriveConfig& c) const {
    SafetySettings& s = c.safety;
    c.rate_hz = r_.number(drive_, "drive", "rate_hz", server_.loop.rate_hz, 10.0, 2000.0, "Hz");
    if (o_.rate_hz) {
      if (!(*o_.rate_hz >= 10.0 && *o_.rate_hz <= 2000.0))
        throw UsageError("otolith drive: --rate must be in [10, 2000] Hz (got " + number_text(*o_.rate_hz) + ")");
      c.rate_hz = *o_.rate_hz;
    }
    s.output_rate_hz = c.rate_hz;
    c.phase_lock = r_.boolean(drive_, "drive", "phase_lock", true) && c.rate_hz == server_.loop.rate_hz;
    c.phase_offset_s =
        1e-3 * r_.number(drive_, "drive", "phase_offset_ms", 3.0, 0.0, 500.0 / std::max(c.rate_hz, 1.0), "ms");
    s.command_period_s = 1.0 / server_.loop.rate_hz;
    c.realtime_priority = r_.integer(drive_, "drive", "realtime_priority", 0, 0, 99);
    s.stale_s = 1e-3 * r_.number(drive_, "drive", "stale_timeout_ms", 100.0, 1.0, 5000.0, "ms");
    // Stale must mean silence, not the gap between two commands at the slower of the two rates.
    const double floor_s = 2.0 * std::max(1.0 / c.rate_hz, s.command_period_s);
    if (s.stale_s < floor_s)
      fail(drive_["stale_timeout_ms"], "drive.stale_timeout_ms",
           "must be at least two command or frame periods (" + number_text(floor_s * 1e3) + " ms)");
    s.hold_s = r_.number(drive_, "drive", "hold_s", 0.25, 0.0, 10.0, "s");
    s.rearm_s = r_.number(drive_, "drive", "rearm_s", 1.0, 0.0, 60.0, "s");
    s.ramp_fraction = r_.number(drive_, "drive", "ramp_fraction", 0.1, 0.001, 1.0, "-");
    s.brake_fraction = r_.number(drive_, "drive", "brake_fraction", 0.5, 0.05, 1.0, "-");
    s.join_timeout_s = r_.number(drive_, "drive", "join_timeout_s", 10.0, 0.1, 600.0, "s");
    const std::string exit_to = r_.text(drive_, "drive", "exit_to", "home");
    if (exit_to != "home" && exit_to != "neutral")
      fail(drive_["exit_to"], "drive.exit_to", "must be home or neutral (got " + exit_to + ")");
    s.exit_to_home = exit_to == "home";
    c.baud = r_.integer(drive_, "drive", "baud",
                        c.protocol == Protocol::kMotion4SimDirect || c.protocol == Protocol::kMotion4SimPosition
                            ? 250000  // the Motion4Sim board's (its Flypt Mover page)
                            : 115200,
                        50, 4000000);
    if (o_.baud) {
      if (*o_.baud < 50 || *o_.baud > 4000000)
        throw UsageError("otolith drive: --baud must be in [50, 4000000] (got " + std::to_string(*o_.baud) + ")");
      c.baud = *o_.baud;
    }
  }

  void read_outputs(DriveConfig& c) const {
    for (const auto& d : o_.serial_devices) {
      c.outputs.push_back({false, d, {}});
      // /dev/ttyUSBn and /dev/ttyACMn are numbered in the order the adapters enumerate: after a
      // replug or a reboot the number may belong to another board, which would then get these
      // frames (with several ODrives: the legs swapped). udev's /dev/serial/by-id/… names the
      // adapter by its serial number and follows it.
      if (is_kernel_serial_name(d))
        c.warnings.push_back(
            d +
            " is a kernel name, given to whichever adapter enumerates there: after a replug or "
            "a reboot another board may get it, and these frames" +
            std::string(o_.serial_devices.size() > 1 ? " (with several boards: the legs swapped)" : "") +
            "; give the adapter's /dev/serial/by-id/... link (docs/guide/drive.md#serial-devices)");
    }
    for (const auto& u : o_.udp_targets) {
      OutputTarget t{true, u, {}};
      if (const std::string why = parse_listen_address(u, t.address); !why.empty() || u.empty())
        throw UsageError("otolith drive: --udp " + u + ": " + (why.empty() ? "must be HOST:PORT" : why));
      c.outputs.push_back(t);
    }
    if (c.outputs.empty()) throw UsageError("otolith drive: --serial DEVICE or --udp HOST:PORT is required");
  }

  void read_protocol_sections(DriveConfig& c) const {
    const YAML::Node t = child(drive_, "template");
    const YAML::Node od = child(drive_, "odrive");
    const auto given = [](const YAML::Node& n) { return n.Mark().line >= 0; };
    if (c.protocol != Protocol::kTemplate && given(t))
      fail(t, "drive.template", std::string("is for --protocol template (this is ") + protocol_name(c.protocol) + ")");
    if (c.protocol != Protocol::kOdrive && given(od))
      fail(od, "drive.odrive", std::string("is for --protocol odrive (this is ") + protocol_name(c.protocol) + ")");
    if (c.space == ChannelSpace::kLegs && given(child(drive_, "pose")))
      fail(child(drive_, "pose"), "drive.pose",
           "is for --protocol motion4sim-position (this protocol takes legs: drive.legs)");
    if (c.space == ChannelSpace::kPose && given(child(drive_, "legs")))
      fail(child(drive_, "legs"), "drive.legs",
           "is for the protocols that take legs (motion4sim-position takes a pose: drive.pose)");

    if (c.protocol != Protocol::kOdrive && c.outputs.size() != 1)
      throw UsageError(std::string("otolith drive: --protocol ") + protocol_name(c.protocol) +
                       " writes one frame stream: give one --serial or --udp");
    c.output_channels.assign(c.outputs.size(), std::array<bool, kChannels>{});
    switch (c.protocol) {
      case Protocol::kMotion4SimPosition:
        c.max_frame_bytes = kMotion4SimPositionBytes;
        c.output_channels[0].fill(true);
        break;
      case Protocol::kMotion4SimDirect:
        c.max_frame_bytes = kMotion4SimDirectBytes;
        c.output_channels[0].fill(true);
        break;
      case Protocol::kTemplate: {
        r_.section(t, "drive.template", {"frame", "bits", "format"});
        if (!t["frame"])
          fail(t, "drive.template.frame", "is required (the output string, e.g. \"<255><Axis1a><Axis2a>…\")");
        const int bits = r_.integer(t, "drive.template", "bits", 16, 8, 24);
        const std::string format = r_.text(t, "drive.template", "format", "binary");
        if (format != "binary" && format != "decimal")
          fail(t["format"], "drive.template.format", "must be binary or decimal (got " + format + ")");
        try {
          c.frame.emplace(r_.text(t, "drive.template", "frame", ""), bits,
                          format == "binary" ? TemplateFormat::kBinary : TemplateFormat::kDecimal);
        } catch (const std::invalid_argument& e) {
          fail(t[std::string(e.what()).rfind("bits", 0) == 0 ? "bits" : "frame"],
               std::string("drive.template.") + (std::string(e.what()).rfind("bits", 0) == 0 ? "bits" : "frame"),
               e.what());
        }
        c.max_frame_bytes = c.frame->max_size();
        for (std::size_t i = 0; i < kChannels; ++i) c.output_channels[0][i] = c.frame->used()[i];
        break;
      }
      case Protocol::kOdrive:
        read_odrive(c, od);
        break;
    }
  }

  void read_odrive(DriveConfig& c, const YAML::Node& od) const {
    const std::string p = "drive.odrive";
    r_.section(od, p, {"command", "units", "checksum", "axes", "serial_numbers"});
    const std::string command = r_.text(od, p, "command", "p");
    if (command != "p" && command != "q") fail(od["command"], p + ".command", "must be p or q (got " + command + ")");
    c.odrive_command = command == "p" ? OdriveCommand::kP : OdriveCommand::kQ;
    const std::string units = r_.text(od, p, "units", "turns");
    if (units != "turns" && units != "counts")
      fail(od["units"], p + ".units", "must be turns (firmware 0.5) or counts (0.4) (got " + units + ")");
    c.odrive_counts = units == "counts";
    c.odrive_checksum = r_.boolean(od, p, "checksum", true);
    // Default: two axes per board, legs 1-2 on the first output, 3-4 on the second, 5-6 on the third.
    for (std::size_t i = 0; i < kChannels; ++i) c.odrive_axes[i] = {static_cast<int>(i / 2), static_cast<int>(i % 2)};
    const YAML::Node axes = od["axes"];
    if (axes) {
      if (!axes.IsSequence() || axes.size() != kChannels)
        fail(axes, p + ".axes", "must be a list of six [output, motor] pairs, one per leg");
      for (std::size_t i = 0; i < kChannels; ++i) {
        const YAML::Node a = axes[i];
        const std::string f = p + ".axes[" + std::to_string(i) + "]";
        int output = 0, motor = 0;
        if (!a.IsSequence() || a.size() != 2 || !YAML::convert<int>::decode(a[0], output) ||
            !YAML::convert<int>::decode(a[1], motor))
          fail(a, f, "must be [output, motor]: the index of the --serial/--udp output and the motor, 0 or 1");
        if (motor != 0 && motor != 1) fail(a[1], f, "the motor must be 0 or 1 (got " + std::to_string(motor) + ")");
        if (output < 0) fail(a[0], f, "the output index must be 0 or more");
        c.odrive_axes[i] = {output, motor};
      }
    }
    std::size_t needed = 0;
    for (std::size_t i = 0; i < kChannels; ++i) {
      needed = std::max(needed, static_cast<std::size_t>(c.odrive_axes[i][0]) + 1);
      for (std::size_t j = 0; j < i; ++j)
        if (c.odrive_axes[i] == c.odrive_axes[j])
          fail(axes ? axes[i] : od, p + ".axes[" + std::to_string(i) + "]",
               "is also leg " + std::to_string(j + 1) + "'s axis: each leg needs its own");
    }
    if (needed != c.outputs.size())
      throw UsageError("otolith drive: --protocol odrive: the legs' axes (drive.odrive.axes) use " +
                       std::to_string(needed) + " outputs, the command line gives " + std::to_string(c.outputs.size()) +
                       " (--serial DEV1,DEV2,… in output order)");
    c.output_channels.assign(c.outputs.size(), std::array<bool, kChannels>{});
    for (std::size_t i = 0; i < kChannels; ++i)
      c.output_channels[static_cast<std::size_t>(c.odrive_axes[i][0])][i] = true;
    const YAML::Node serials = od["serial_numbers"];
    if (serials) {
      if (!serials.IsSequence() || serials.size() != c.outputs.size())
        fail(serials, p + ".serial_numbers",
             "must list one serial number per output (" + std::to_string(c.outputs.size()) +
                 ", in --serial's order), as the board's /dev/serial/by-id link ends");
      for (std::size_t k = 0; k < serials.size(); ++k) {
        const std::string f = p + ".serial_numbers[" + std::to_string(k) + "]";
        std::string text = serials[k].IsScalar() ? serials[k].Scalar() : "";
        const bool hex = !text.empty() && text.size() <= 16 && std::all_of(text.begin(), text.end(), [](char ch) {
          return std::isxdigit(static_cast<unsigned char>(ch)) != 0;
        });
        if (!hex)
          fail(serials[k], f, "must be the board's serial number in hex, e.g. 2087377E3548 (got '" + text + "')");
        for (char& ch : text) ch = static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
        text.erase(0, std::min(text.find_first_not_of('0'), text.size() - 1));
        c.odrive_serial_numbers.push_back(text);
      }
    }
    // The frame size follows from the scaling: odrive_frame_bytes, after read_scaling.
  }

  /// The widest frame of any output: its lines with every number at the widest the range allows.
  static std::size_t odrive_frame_bytes(const DriveConfig& c) {
    const int decimals = c.odrive_counts ? 0 : 6;
    std::vector<std::size_t> bytes(c.outputs.size(), 0);
    for (std::size_t i = 0; i < kChannels; ++i) {
      const ChannelScaling& s = c.scaling[i];
      const double position = std::max(std::abs(s.range_min), std::abs(s.range_max));
      const double second = s.scale * c.safety.limits[i].velocity;
      Frame f;
      append_odrive_line(c.odrive_command, c.odrive_axes[i][1], -position, -second, decimals, c.odrive_checksum, f);
      if (c.odrive_checksum) f.size += 2;  // the checksum's widest: three digits
      bytes[static_cast<std::size_t>(c.odrive_axes[i][0])] += f.size;
    }
    return *std::max_element(bytes.begin(), bytes.end());
  }

  void read_limits(DriveConfig& c) const {
    const Values neutral = neutral_values(server_, c.space);
    for (std::size_t i = 0; i < kChannels; ++i) {
      ChannelLimits& l = c.safety.limits[i];
      if (c.space == ChannelSpace::kLegs) {
        const auto& a = server_.context.hexapod.actuator;
        l.min = a.min_length_m;
        l.max = a.max_length_m;
        l.velocity = a.velocity_m_s;
        l.acceleration = a.acceleration_m_s2;
      } else {
        const auto& d = server_.context.limits.dof[i];
        l.min = d.position_min;
        l.max = d.position_max;
        l.velocity = d.velocity;
        l.acceleration = d.acceleration;
      }
      l.neutral = neutral[i];
      l.home = c.space == ChannelSpace::kLegs ? l.min : l.neutral;  // fully retracted / the pose's neutral
    }
  }

  /// One channel's scaling from `node` (absent: the protocol's defaults).
  ChannelScaling read_channel_scaling(const DriveConfig& c, const YAML::Node& node, const std::string& path,
                                      std::size_t channel) const {
    r_.section(node, path, {"scale", "offset", "sign", "range"});
    const ChannelLimits& l = c.safety.limits[channel];
    ChannelScaling s;
    s.reference = c.space == ChannelSpace::kLegs ? l.min : 0.0;
    s.sign = r_.number(node, path, "sign", 1.0, -1.0, 1.0);
    if (s.sign != 1.0 && s.sign != -1.0) fail(node["sign"], path + ".sign", "must be 1 or -1");
    const Representable rep = representable(c);
    double default_scale = 0.0;
    switch (c.protocol) {
      case Protocol::kMotion4SimDirect:
      case Protocol::kTemplate:
        default_scale = rep.max / (l.max - l.min);
        break;  // the stroke onto the bit range
      case Protocol::kMotion4SimPosition:
        default_scale = channel < 3 ? 1000.0 : 1.0 / kDeg;
        break;  // mm, deg
      case Protocol::kOdrive:
        break;  // the rig's gearing: no default
    }
    const YAML::Node scale = node["scale"];
    if (!scale && default_scale == 0.0)
      fail(node, path + ".scale",
           std::string("is required for --protocol odrive: ") + (c.odrive_counts ? "counts" : "turns") +
               " per metre of leg travel (drive.legs.scale)");
    s.scale = r_.number(node, path, "scale", default_scale, 1e-9, 1e12);
    if (c.protocol == Protocol::kMotion4SimPosition) {
      // ASSUMED (not given by the document): heave positive up, the other DOFs as ours.
      if (!node["sign"] && channel == 2) s.sign = -1.0;
    }
    const YAML::Node range = node["range"];
    if (range) {
      double lo = 0.0, hi = 0.0;
      if (!range.IsSequence() || range.size() != 2 || !YAML::convert<double>::decode(range[0], lo) ||
          !YAML::convert<double>::decode(range[1], hi) || !std::isfinite(lo) || !std::isfinite(hi))
        fail(range, path + ".range", "must be [min, max] in controller units");
      if (!(lo < hi)) fail(range, path + ".range", "min must be below max");
      if (lo < rep.min || hi > rep.max)
        fail(range, path + ".range",
             std::string("must lie within what ") + protocol_name(c.protocol) + " carries: [" + number_text(rep.min) +
                 ", " + number_text(rep.max) + "]");
      s.range_min = lo;
      s.range_max = hi;
    } else if (c.protocol == Protocol::kMotion4SimDirect || c.protocol == Protocol::kTemplate) {
      s.range_min = rep.min;
      s.range_max = rep.max;
    } else {
      // The stroke (or the box) mapped: exactly what the server's command can reach.
      const double lo = std::min(s.sign * s.scale * (l.min - s.reference), s.sign * s.scale * (l.max - s.reference));
      const double hi = std::max(s.sign * s.scale * (l.min - s.reference), s.sign * s.scale * (l.max - s.reference));
      s.range_min = lo;  // offset added below
      s.range_max = hi;
    }
    double default_offset = 0.0;
    if ((c.protocol == Protocol::kMotion4SimDirect || c.protocol == Protocol::kTemplate) && s.sign < 0)
      default_offset = s.range_max;  // sign −1: the retracted leg at the top of the range
    s.offset = r_.number(node, path, "offset", default_offset, -1e12, 1e12);
    if (!range && !(c.protocol == Protocol::kMotion4SimDirect || c.protocol == Protocol::kTemplate)) {
      s.range_min += s.offset;
      s.range_max += s.offset;
    }
    return s;
  }

  void read_scaling(DriveConfig& c) const {
    if (c.space == ChannelSpace::kLegs) {
      const YAML::Node legs = child(drive_, "legs");
      if (legs.IsSequence()) {
        if (legs.size() != kChannels)
          fail(legs, "drive.legs", "must be one mapping for all six legs, or a list of six");
        for (std::size_t i = 0; i < kChannels; ++i) {
          const YAML::Node leg = legs[i];
          if (!leg.IsMap()) fail(leg, "drive.legs[" + std::to_string(i) + "]", "must be a mapping");
          c.scaling[i] = read_channel_scaling(c, leg, "drive.legs[" + std::to_string(i) + "]", i);
        }
      } else {
        if (!legs.IsMap()) fail(legs, "drive.legs", "must be one mapping for all six legs, or a list of six");
        for (std::size_t i = 0; i < kChannels; ++i) c.scaling[i] = read_channel_scaling(c, legs, "drive.legs", i);
      }
    } else {
      const YAML::Node pose = child(drive_, "pose");
      r_.section(pose, "drive.pose", {"x", "y", "z", "roll", "pitch", "yaw"});
      for (std::size_t i = 0; i < kChannels; ++i)
        c.scaling[i] = read_channel_scaling(c, child(pose, kDofKeys[i]), std::string("drive.pose.") + kDofKeys[i], i);
    }
  }

  void read_home(DriveConfig& c) const {
    const YAML::Node home = drive_["home"];
    if (!home || home.IsNull()) return;
    if (home.IsScalar()) {
      const std::string h = home.as<std::string>();
      if (h == "retracted" && c.space == ChannelSpace::kLegs) return;  // the default
      if (h == "neutral") {
        for (auto& l : c.safety.limits) l.home = l.neutral;
        return;
      }
      if (h == "controller" && c.protocol == Protocol::kOdrive) {
        c.home_from_controller = true;
        return;
      }
      fail(home, "drive.home",
           std::string("must be ") + (c.space == ChannelSpace::kLegs ? "retracted, " : "") + "neutral" +
               (c.protocol == Protocol::kOdrive ? ", controller" : "") + " or a list of six " +
               (c.space == ChannelSpace::kLegs ? "leg lengths [m]" : "values [m, m, m, deg, deg, deg]") + " (got " + h +
               ")");
    }
    if (!home.IsSequence() || home.size() != kChannels) fail(home, "drive.home", "must be a list of six values");
    for (std::size_t i = 0; i < kChannels; ++i) {
      double v = 0.0;
      if (!YAML::convert<double>::decode(home[i], v) || !std::isfinite(v))
        fail(home[i], "drive.home", "element " + std::to_string(i) + " must be a finite number");
      ChannelLimits& l = c.safety.limits[i];
      l.home = c.space == ChannelSpace::kPose && i >= 3 ? v * kDeg : v;
      if (l.home < l.min || l.home > l.max)
        fail(home[i], "drive.home",
             "element " + std::to_string(i) + " (" + number_text(v) + ") is outside " +
                 (c.space == ChannelSpace::kLegs ? "the stroke [" : "the box [") + number_text(l.min) + ", " +
                 number_text(l.max) + "]");
    }
  }

  /// Neutral, both ends of the stroke (or the box) and home must map inside each channel's range.
  void check_ranges(const DriveConfig& c) const {
    for (std::size_t i = 0; i < kChannels; ++i) {
      const ChannelScaling& s = c.scaling[i];
      const ChannelLimits& l = c.safety.limits[i];
      const YAML::Node legs = child(drive_, "legs");
      const std::string field =
          c.space == ChannelSpace::kLegs
              ? (legs.IsSequence() ? "drive.legs[" + std::to_string(i) + "]" : std::string("drive.legs"))
              : std::string("drive.pose.") + kDofKeys[i];
      const YAML::Node node = c.space == ChannelSpace::kLegs ? (legs.IsSequence() ? legs[i] : legs)
                                                             : child(child(drive_, "pose"), kDofKeys[i]);
      const YAML::Node range = node["range"];
      const std::string name = c.space == ChannelSpace::kLegs ? kLegNames[i] : kDofKeys[i];
      const Representable rep = representable(c);
      auto inside = [&](double x, const std::string& what) {
        const double v = s.to_controller(x);
        const double slack = 1e-9 * std::max({1.0, std::abs(s.range_min), std::abs(s.range_max)});  // rounding
        if (!(v >= s.range_min - slack && v <= s.range_max + slack) || v < rep.min - slack || v > rep.max + slack)
          fail(first_of({range, node}), field + ".range",
               name + ": " + what + " (" + number_text(c.space == ChannelSpace::kPose && i >= 3 ? x / kDeg : x) +
                   (c.space == ChannelSpace::kPose && i >= 3 ? " deg" : " m") + ") maps to " + number_text(v) +
                   ", outside the range [" + number_text(s.range_min) + ", " + number_text(s.range_max) +
                   "]: check offset, scale, sign and range");
      };
      inside(l.neutral, "the neutral pose");
      inside(l.min, c.space == ChannelSpace::kLegs
                        ? "the stroke's retracted end (platform.kinematics.actuator.min_length_m)"
                        : "the box's lower end (platform.limits)");
      inside(l.max, c.space == ChannelSpace::kLegs
                        ? "the stroke's extended end (platform.kinematics.actuator.max_length_m)"
                        : "the box's upper end (platform.limits)");
      inside(l.home, "home (drive.home)");
      if (std::abs(s.to_controller(l.max) - s.to_controller(l.min)) < 1.0 && rep.integer)
        fail(first_of({node}), field + ".scale", name + ": the whole stroke maps to less than one controller count");
    }
  }

  void check_line_capacity(const DriveConfig& c) const {
    // 8N1: ten bits on the line per byte.
    const double bits_per_s = static_cast<double>(c.max_frame_bytes) * 10.0 * c.rate_hz;
    for (const auto& o : c.outputs)
      if (!o.udp && bits_per_s > static_cast<double>(c.baud))
        fail(drive_["baud"], "drive.baud",
             std::to_string(c.max_frame_bytes) + "-byte frames at " + number_text(c.rate_hz) + " Hz need " +
                 number_text(bits_per_s) + " baud (8N1); the port runs at " + std::to_string(c.baud) +
                 ": raise the baud rate or lower drive.rate_hz");
  }

  const YamlReader& r_;
  YAML::Node root_, drive_;
  const ServerConfig& server_;
  const DriveOverrides& o_;
};

}  // namespace

Values neutral_values(const ServerConfig& server, ChannelSpace space) {
  Values v{};
  if (space == ChannelSpace::kPose) return v;
  const kinematics::Vec6 l = kinematics::leg_lengths(server.context.hexapod, kinematics::Vec6::Zero());
  for (std::size_t i = 0; i < kChannels; ++i) v[i] = l(static_cast<Eigen::Index>(i));
  return v;
}

DriveConfig drive_config_from_string(const std::string& text, const std::string& source_name,
                                     const ServerConfig& server, const DriveOverrides& overrides) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::ParserException& e) {
    throw ConfigError(source_name, e.mark.line + 1, e.mark.column + 1, "(syntax)", e.msg);
  }
  const YamlReader reader(source_name);
  try {
    return DriveReader(reader, root, server, overrides).read();
  } catch (const YAML::Exception& e) {
    throw ConfigError(source_name, e.mark.line + 1, e.mark.column + 1, "(yaml)", e.msg);
  }
}

DriveConfig load_drive_config(const ServerConfig& server, const DriveOverrides& overrides) {
  // load_config has read and checked this file a moment ago (a regular file, within its size).
  std::ifstream in(server.source_file, std::ios::binary);
  if (!in) throw ConfigError(server.source_file, 0, 0, "(file)", "cannot be read");
  std::stringstream text;
  text << in.rdbuf();
  return drive_config_from_string(text.str(), server.source_file, server, overrides);
}

}  // namespace otolith::server::drive

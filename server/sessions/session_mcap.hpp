// Otolith's channels in MCAP (mcap_writer.hpp): what a recorded session and `otolith eval
// --mcap-out` write, and what `otolith sim --mcap` reads back as input.
//
// Message encoding JSON with a JSON Schema per channel (Foxglove decodes both natively; every
// other tool can read them). ROS 2 message schemas were not chosen: there is no standard ROS
// message for felt motion, the platform command or the cueing mode, and ros2msg schemas would need
// CDR serialisation as well; SI units throughout (m, rad, s, m/s², rad/s). Topics:
//   /vehicle_input     otolith.VehicleInput     the input sample the control step used at that tick
//   /felt/vehicle      otolith.FeltMotion       felt specific force and angular velocity in the car
//   /felt/platform     otolith.FeltMotion       the same on the platform
//   /platform_command  otolith.PlatformCommand  mode, algorithm, pose, velocity, acceleration, limiter
//   /legs              otolith.LegState         leg lengths, rates, accelerations (exact IK)
//   /events            otolith.Event            the first row, every mode change and algorithm switch
// One message per channel and row of the session's CSV (/events: per change). `otolith eval
// --mcap-out` writes /vehicle_input and /felt/vehicle once and the other four per algorithm under
// "/<algorithm>" (e.g. /classical/platform_command).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "controllers/core/types.hpp"
#include "controllers/kinematics/hexapod.hpp"
#include "controllers/supervisor/cueing_engine.hpp"
#include "server/mcap/mcap_writer.hpp"

namespace otolith::server {

inline constexpr const char* kMcapProfile = "";  // no well-known profile: JSON messages
inline constexpr const char* kMcapLibrary = "otolith (hand-written MCAP writer)";
inline constexpr const char* kVehicleInputTopic = "/vehicle_input";
inline constexpr const char* kVehicleInputSchema = "otolith.VehicleInput";

struct McapSchemaIds {
  std::uint16_t vehicle_input = 0, felt = 0, command = 0, legs = 0, event = 0;
};
McapSchemaIds add_otolith_schemas(mcap::Writer& writer);

struct VehicleChannels {
  std::uint16_t input = 0, felt = 0;
};
VehicleChannels add_vehicle_channels(mcap::Writer& writer, const McapSchemaIds& schemas);

/// The channels of one algorithm's output (`prefix` "" for a session, "/NAME" in eval).
struct CommandChannels {
  std::uint16_t felt = 0, command = 0, legs = 0, events = 0;
  bool have_last = false;  ///< events: a previous row was written
  cueing::CueingMode last_mode = cueing::CueingMode::kParked;
  std::string last_algorithm;
};
CommandChannels add_command_channels(mcap::Writer& writer, const McapSchemaIds& schemas, const std::string& prefix);

/// One row: t [s] (the CSV's t), the time the messages are logged at [ns].
void write_vehicle_row(mcap::Writer& writer, const VehicleChannels& channels, std::uint64_t log_time_ns, double t_s,
                       const VehicleSample& input, bool fresh, double input_age_s, const Vec3& felt_f,
                       const Vec3& felt_w);
/// One row of an algorithm's output; an /events message when the mode or the algorithm changed
/// (and on the first row). `fault` is the engine's fault reason ("" without a fault).
void write_command_row(mcap::Writer& writer, CommandChannels& channels, std::uint64_t log_time_ns, double t_s,
                       cueing::CueingMode mode, const std::string& algorithm, const PlatformState& command,
                       const kinematics::LegState& legs, bool limiter_active, const Vec3& felt_f, const Vec3& felt_w,
                       const char* fault);

/// The fresh samples of a recording's /vehicle_input channel (their times from the log times,
/// from zero), checked like a CSV's (physical plausibility, increasing time) and resampled at
/// `rate_hz`. Throws std::runtime_error with one line: "FILE: reason" (not MCAP, no such channel,
/// a message that is not the schema's JSON, "message N: physically implausible: ...").
std::vector<VehicleSample> load_vehicle_input_mcap(const std::string& path, double rate_hz);

}  // namespace otolith::server

#include "server/sessions/session_mcap.hpp"

#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "controllers/core/text_input.hpp"
#include "controllers/core/vehicle_sample_check.hpp"
#include "controllers/vehicle/motion_csv.hpp"
#include "server/mcap/mcap_reader.hpp"

namespace otolith::server {
namespace {
// JSON Schemas (draft 2020-12) of the messages; numbers in SI units.
std::string object_of_numbers(std::initializer_list<const char*> names) {
  std::string s = R"({"type":"object","properties":{)";
  bool first = true;
  for (const char* n : names) {
    s += std::string(first ? "" : ",") + "\"" + n + "\":{\"type\":\"number\"}";
    first = false;
  }
  return s + "}}";
}
const std::string kVec3 = object_of_numbers({"x", "y", "z"});
const std::string kDof6 = object_of_numbers({"x", "y", "z", "roll", "pitch", "yaw"});
const std::string kSix = R"({"type":"array","items":{"type":"number"},"minItems":6,"maxItems":6})";
const std::string kTime =
    R"("t":{"type":"number","description":"s, the CSV's t: since the server started in a session, the drive's time in eval"})";

std::string schema(const std::string& title, const std::string& properties) {
  return R"({"$schema":"https://json-schema.org/draft/2020-12/schema","title":")" + title +
         R"(","type":"object","properties":{)" + properties + "}}";
}

// A message body: numbers with 6 significant digits like the CSV, non-finite numbers as null.
class Json {
 public:
  explicit Json(std::string& out) : out_(out) { out_.clear(), out_ += '{'; }
  Json& number(const char* key, double v) {
    next(key);
    if (!std::isfinite(v)) {
      out_ += "null";
      return *this;
    }
    char buffer[32];
    const int n = std::snprintf(buffer, sizeof buffer, "%.6g", v);
    out_.append(buffer, static_cast<std::size_t>(n));
    return *this;
  }
  Json& boolean(const char* key, bool v) {
    next(key);
    out_ += v ? "true" : "false";
    return *this;
  }
  Json& text(const char* key, const std::string& v) {
    next(key);
    out_ += nlohmann::json(v).dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
    return *this;
  }
  Json& vec3(const char* key, const Vec3& v) {
    open(key);
    number("x", v.x()).number("y", v.y()).number("z", v.z());
    return close();
  }
  Json& euler(const char* key, const Vec3& v) {
    open(key);
    number("roll", v.x()).number("pitch", v.y()).number("yaw", v.z());
    return close();
  }
  Json& dof6(const char* key, const PlatformState::Vec6& v) {
    open(key);
    number("x", v(0))
        .number("y", v(1))
        .number("z", v(2))
        .number("roll", v(3))
        .number("pitch", v(4))
        .number("yaw", v(5));
    return close();
  }
  Json& six(const char* key, const kinematics::Vec6& v) {
    next(key);
    out_ += '[';
    first_ = true;
    for (int i = 0; i < 6; ++i) number(nullptr, v(i));
    out_ += ']';
    first_ = false;
    return *this;
  }
  const std::string& done() {
    out_ += '}';
    return out_;
  }

 private:
  void next(const char* key) {
    if (!first_) out_ += ',';
    first_ = false;
    if (key != nullptr) out_ += std::string("\"") + key + "\":";
  }
  void open(const char* key) {
    next(key);
    out_ += '{';
    first_ = true;
  }
  Json& close() {
    out_ += '}';
    first_ = false;
    return *this;
  }
  std::string& out_;
  bool first_ = true;
};

thread_local std::string message_buffer;
}  // namespace

McapSchemaIds add_otolith_schemas(mcap::Writer& w) {
  McapSchemaIds ids;
  ids.vehicle_input = w.add_schema(
      kVehicleInputSchema, "jsonschema",
      schema("otolith.VehicleInput: the VehicleState sample the control step used (docs/reference/dds.md)",
             kTime + R"(,"fresh":{"type":"boolean","description":"newer than loop.input_timeout_ms"},)" +
                 R"("age_s":{"type":"number","description":"age of the sample at the tick, -1: no input yet"},)" +
                 R"("sample_t":{"type":"number","description":"the sample's own time"},)" + "\"specific_force\":" +
                 kVec3 + ",\"angular_velocity\":" + kVec3 + ",\"angular_acceleration\":" + kVec3 +
                 ",\"euler\":" + object_of_numbers({"roll", "pitch", "yaw"}) + ",\"velocity\":" + kVec3 +
                 R"(,"steering_angle":{"type":"number"},"longitudinal_force_front":{"type":"number"},)" +
                 R"("longitudinal_force_rear":{"type":"number"})"));
  ids.felt = w.add_schema("otolith.FeltMotion", "jsonschema",
                          schema("otolith.FeltMotion: felt specific force [m/s², deviation from the 1 g rest] "
                                 "and angular velocity [rad/s] (linear vestibular model)",
                                 kTime + ",\"specific_force\":" + kVec3 + ",\"angular_velocity\":" + kVec3));
  ids.command = w.add_schema(
      "otolith.PlatformCommand", "jsonschema",
      schema("otolith.PlatformCommand: the command of this tick (docs/reference/dds.md)",
             kTime +
                 R"(,"mode":{"enum":["PARKED","ENGAGING","ACTIVE","PARKING","FAULT"]},"algorithm":{"type":"string"},)" +
                 "\"pose\":" + kDof6 + ",\"velocity\":" + kDof6 + ",\"acceleration\":" + kDof6 +
                 R"(,"limiter_active":{"type":"boolean"})"));
  ids.legs =
      w.add_schema("otolith.LegState", "jsonschema",
                   schema("otolith.LegState: the command per leg, legs 1..6 (exact inverse kinematics)",
                          kTime + ",\"length\":" + kSix + ",\"velocity\":" + kSix + ",\"acceleration\":" + kSix));
  ids.event = w.add_schema(
      "otolith.Event", "jsonschema",
      schema("otolith.Event: the session's first row, a mode change or an algorithm switch",
             kTime + R"(,"event":{"enum":["start","mode","algorithm"]},"mode":{"type":"string"},)" +
                 R"("previous_mode":{"type":"string"},"algorithm":{"type":"string"},"fault":{"type":"string"})"));
  return ids;
}

VehicleChannels add_vehicle_channels(mcap::Writer& w, const McapSchemaIds& s) {
  return {w.add_channel(s.vehicle_input, kVehicleInputTopic, "json"), w.add_channel(s.felt, "/felt/vehicle", "json")};
}

CommandChannels add_command_channels(mcap::Writer& w, const McapSchemaIds& s, const std::string& prefix) {
  CommandChannels c;
  c.felt = w.add_channel(s.felt, prefix + "/felt/platform", "json");
  c.command = w.add_channel(s.command, prefix + "/platform_command", "json");
  c.legs = w.add_channel(s.legs, prefix + "/legs", "json");
  c.events = w.add_channel(s.event, prefix + "/events", "json");
  return c;
}

void write_vehicle_row(mcap::Writer& w, const VehicleChannels& c, std::uint64_t time, double t_s,
                       const VehicleSample& in, bool fresh, double age_s, const Vec3& felt_f, const Vec3& felt_w) {
  std::string& m = message_buffer;
  w.add_message(c.input, time, time,
                Json(m)
                    .number("t", t_s)
                    .boolean("fresh", fresh)
                    .number("age_s", age_s)
                    .number("sample_t", in.t)
                    .vec3("specific_force", in.specific_force)
                    .vec3("angular_velocity", in.angular_velocity)
                    .vec3("angular_acceleration", in.angular_acceleration)
                    .euler("euler", in.euler)
                    .vec3("velocity", in.velocity)
                    .number("steering_angle", in.steering_angle)
                    .number("longitudinal_force_front", in.longitudinal_force_front)
                    .number("longitudinal_force_rear", in.longitudinal_force_rear)
                    .done());
  w.add_message(c.felt, time, time,
                Json(m).number("t", t_s).vec3("specific_force", felt_f).vec3("angular_velocity", felt_w).done());
}

void write_command_row(mcap::Writer& w, CommandChannels& c, std::uint64_t time, double t_s, cueing::CueingMode mode,
                       const std::string& algorithm, const PlatformState& command, const kinematics::LegState& legs,
                       bool limiter_active, const Vec3& felt_f, const Vec3& felt_w, const char* fault) {
  std::string& m = message_buffer;
  const char* event = !c.have_last                    ? "start"
                      : mode != c.last_mode           ? "mode"
                      : algorithm != c.last_algorithm ? "algorithm"
                                                      : nullptr;
  if (event != nullptr) {
    w.add_message(c.events, time, time,
                  Json(m)
                      .number("t", t_s)
                      .text("event", event)
                      .text("mode", cueing::mode_name(mode))
                      .text("previous_mode", c.have_last ? cueing::mode_name(c.last_mode) : "")
                      .text("algorithm", algorithm)
                      .text("fault", fault != nullptr ? fault : "")
                      .done());
    c.have_last = true;
    c.last_mode = mode;
    c.last_algorithm = algorithm;
  }
  w.add_message(c.felt, time, time,
                Json(m).number("t", t_s).vec3("specific_force", felt_f).vec3("angular_velocity", felt_w).done());
  w.add_message(c.command, time, time,
                Json(m)
                    .number("t", t_s)
                    .text("mode", cueing::mode_name(mode))
                    .text("algorithm", algorithm)
                    .dof6("pose", command.pose)
                    .dof6("velocity", command.velocity)
                    .dof6("acceleration", command.acceleration)
                    .boolean("limiter_active", limiter_active)
                    .done());
  w.add_message(c.legs, time, time,
                Json(m)
                    .number("t", t_s)
                    .six("length", legs.length)
                    .six("velocity", legs.velocity)
                    .six("acceleration", legs.acceleration)
                    .done());
}

namespace {
double number_at(const nlohmann::json& j, const char* key, const char* sub = nullptr) {
  const auto it = j.find(key);
  if (it == j.end()) throw std::invalid_argument(std::string("no field '") + key + "'");
  const nlohmann::json* v = &*it;
  if (sub != nullptr) {
    const auto s = it->is_object() ? it->find(sub) : it->end();
    if (!it->is_object() || s == it->end())
      throw std::invalid_argument(std::string("no field '") + key + "." + sub + "'");
    v = &*s;
  }
  if (!v->is_number())
    throw std::invalid_argument(std::string("field '") + key + (sub ? std::string(".") + sub : "") +
                                "' is not a number");
  return v->get<double>();
}
Vec3 vec3_at(const nlohmann::json& j, const char* key, const char* a = "x", const char* b = "y", const char* c = "z") {
  return {number_at(j, key, a), number_at(j, key, b), number_at(j, key, c)};
}
}  // namespace

std::vector<VehicleSample> load_vehicle_input_mcap(const std::string& path, double rate_hz) {
  const std::string name = printable(path);
  mcap::ReadOptions options;
  options.topic = kVehicleInputTopic;
  mcap::McapContents file;
  try {
    file = mcap::read_mcap(path, options);
  } catch (const mcap::McapError& e) {
    throw std::runtime_error(e.what());
  }
  const mcap::ChannelInfo* channel = nullptr;
  for (const auto& c : file.channels)
    if (c.topic == kVehicleInputTopic) channel = &c;
  const mcap::SchemaInfo* schema = nullptr;
  if (channel != nullptr)
    for (const auto& s : file.schemas)
      if (s.id == channel->schema_id) schema = &s;
  if (channel == nullptr || schema == nullptr || schema->name != kVehicleInputSchema ||
      channel->message_encoding != "json")
    throw std::runtime_error(name + ": no " + kVehicleInputTopic + " channel with JSON messages of schema " +
                             kVehicleInputSchema + " (not a recording of otolith?)");
  std::vector<VehicleSample> samples;
  std::uint64_t first_ns = 0;
  std::size_t index = 0;
  for (const auto& m : file.messages) {
    ++index;
    const std::string where = name + ": " + kVehicleInputTopic + " message " + std::to_string(index);
    const nlohmann::json j = nlohmann::json::parse(m.data, nullptr, false);
    if (j.is_discarded() || !j.is_object()) throw std::runtime_error(where + ": not a JSON object");
    VehicleSample s;
    try {
      const auto fresh = j.find("fresh");
      if (fresh == j.end() || !fresh->is_boolean()) throw std::invalid_argument("no boolean field 'fresh'");
      if (!fresh->get<bool>()) continue;  // held input (stale): the platform was parking, not cueing it
      s.specific_force = vec3_at(j, "specific_force");
      s.angular_velocity = vec3_at(j, "angular_velocity");
      s.angular_acceleration = vec3_at(j, "angular_acceleration");
      s.euler = vec3_at(j, "euler", "roll", "pitch", "yaw");
      s.velocity = vec3_at(j, "velocity");
      s.steering_angle = number_at(j, "steering_angle");
      s.longitudinal_force_front = number_at(j, "longitudinal_force_front");
      s.longitudinal_force_rear = number_at(j, "longitudinal_force_rear");
    } catch (const std::invalid_argument& e) {
      throw std::runtime_error(where + ": " + e.what());
    }
    if (samples.empty()) first_ns = m.log_time_ns;
    if (m.log_time_ns < first_ns) throw std::runtime_error(where + ": its log time goes back");
    s.t = static_cast<double>(m.log_time_ns - first_ns) * 1e-9;
    if (!samples.empty() && s.t <= samples.back().t)
      throw std::runtime_error(where + ": its log time does not advance");
    if (const char* why = implausibility(s)) throw std::runtime_error(where + ": physically implausible: " + why);
    samples.push_back(s);
  }
  if (samples.size() < 2) throw std::runtime_error(name + ": fewer than two fresh " + kVehicleInputTopic + " samples");
  if (vehicle::resampled_count(samples, rate_hz) > static_cast<double>(vehicle::kMaxResampledSamples))
    throw std::runtime_error(name + ": " + std::to_string(samples.back().t) + " s at " + std::to_string(rate_hz) +
                             " Hz is more than " + std::to_string(vehicle::kMaxResampledSamples) + " samples");
  return vehicle::resample(samples, rate_hz);
}

}  // namespace otolith::server

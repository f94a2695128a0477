#include "server/config/server_settings.hpp"

#include <type_traits>
#include <utility>

namespace otolith::server {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

// A binding: a function giving the field of a ServerConfig (`Field` maps ServerConfig& to T&).
template <class Field>
using FieldType = std::remove_reference_t<std::invoke_result_t<Field, ServerConfig&>>;

// A number, integer or boolean setting; the field holds `to_field` × the file's value (kDeg for a
// "deg" setting, 1e-3 for a "ms" one).
template <class Field>
ServerSetting scalar(ParameterSpec spec, Field field, double to_field = 1.0) {
  ServerSetting s;
  s.get = [field, to_field](const ServerConfig& c) {
    const auto value = field(const_cast<ServerConfig&>(c));
    return ParameterValue{{static_cast<double>(value) / to_field}, ""};
  };
  s.set = [field, to_field](ServerConfig& c, const ParameterValue& v) {
    field(c) = static_cast<FieldType<Field>>(to_field * v.numbers.at(0));
  };
  spec.default_value = s.get(ServerConfig{}).numbers;
  s.spec = std::move(spec);
  return s;
}

template <class Field>
ServerSetting number(std::string name, Field field, double min, double max, std::string unit, std::string description,
                     double to_field = 1.0) {
  return scalar(number_parameter(std::move(name), 0.0, min, max, std::move(unit), std::move(description)), field,
                to_field);
}

template <class Field>
ServerSetting integer(std::string name, Field field, int min, int max, std::string description) {
  return scalar(integer_parameter(std::move(name), 0, min, max, std::move(description)), field);
}

template <class Field>
ServerSetting boolean(std::string name, Field field, std::string description) {
  return scalar(boolean_parameter(std::move(name), false, std::move(description)), field);
}

// A Vec3 setting, each element within ±bound.
template <class Field>
ServerSetting vec3(std::string name, Field field, double bound, std::string unit, std::string description) {
  ServerSetting s;
  s.get = [field](const ServerConfig& c) {
    const Vec3& v = field(const_cast<ServerConfig&>(c));
    return ParameterValue{{v.x(), v.y(), v.z()}, ""};
  };
  s.set = [field](ServerConfig& c, const ParameterValue& v) {
    field(c) = Vec3(v.numbers.at(0), v.numbers.at(1), v.numbers.at(2));
  };
  s.spec = vector_parameter(std::move(name), s.get(ServerConfig{}).numbers, -bound, bound, std::move(unit),
                            std::move(description), std::vector<std::string>{"x", "y", "z"});
  return s;
}

// One of `options` (file name, enum value), in the order messages list them.
template <class Field, class Enum>
ServerSetting choice(std::string name, Field field, std::vector<std::pair<std::string, Enum>> options,
                     std::string description) {
  ServerSetting s;
  std::vector<std::string> names;
  for (const auto& o : options) names.push_back(o.first);
  s.get = [field, options](const ServerConfig& c) {
    const Enum value = field(const_cast<ServerConfig&>(c));
    for (const auto& o : options)
      if (o.second == value) return ParameterValue{{}, o.first};
    return ParameterValue{{}, options.front().first};
  };
  s.set = [field, options](ServerConfig& c, const ParameterValue& v) {
    for (const auto& o : options)
      if (o.first == v.choice) field(c) = o.second;
  };
  s.spec = choice_parameter(std::move(name), std::move(names), std::move(description));
  s.spec.default_choice = s.get(ServerConfig{}).choice;
  return s;
}

std::vector<ServerSetting> declare() {
  std::vector<ServerSetting> t;

  // dds (docs/reference/configuration.md#dds)
  t.push_back(choice(
      "dds.input", [](ServerConfig& c) -> InputSource& { return c.dds.input; },
      std::vector<std::pair<std::string, InputSource>>{{"otolith", InputSource::kOtolith},
                                                       {"ros2_imu", InputSource::kRos2Imu}},
      "where the vehicle's motion comes from: Otolith's VehicleState or a ROS 2 sensor_msgs/Imu"));
  t.push_back(choice(
      "dds.publisher_takeover", [](ServerConfig& c) -> PublisherTakeover& { return c.dds.publisher_takeover; },
      std::vector<std::pair<std::string, PublisherTakeover>>{{"when_parked", PublisherTakeover::kWhenParked},
                                                             {"operator", PublisherTakeover::kOperator},
                                                             {"after_silence", PublisherTakeover::kAfterSilence}},
      "when another vehicle publisher may replace the followed one by itself"));
  t.push_back(number(
      "dds.ros2.angular_acceleration_filter_s",
      [](ServerConfig& c) -> double& { return c.dds.ros2.angular_acceleration_filter_s; }, 0.0, 1.0, "s",
      "time constant of the derived angular acceleration's low-pass; 0: raw"));
  t.push_back(boolean(
      "dds.ros2.publish", [](ServerConfig& c) -> bool& { return c.dds.ros2.publish; },
      "publish the platform as ROS 2 pose, twist and joint states"));
  t.push_back(integer(
      "dds.domain", [](ServerConfig& c) -> int& { return c.dds.domain; }, 0, 232, "the DDS domain id"));

  // loop
  t.push_back(number(
      "loop.rate_hz", [](ServerConfig& c) -> double& { return c.loop.rate_hz; }, 10.0, 2000.0, "Hz",
      "the platform command rate"));
  t.push_back(number(
      "loop.input_timeout_ms", [](ServerConfig& c) -> double& { return c.loop.input_timeout_s; }, 1.0, 10000.0, "ms",
      "older input than this is stale: the platform parks", 1e-3));
  t.push_back(number(
      "loop.park_timeout_s", [](ServerConfig& c) -> double& { return c.loop.park_timeout_s; }, 1.0, 600.0, "s",
      "SIGINT/SIGTERM: longest time spent parking before exiting anyway"));
  t.push_back(integer(
      "loop.status_divider", [](ServerConfig& c) -> int& { return c.loop.status_divider; }, 1, 1000,
      "publish CueingStatus every N ticks"));
  t.push_back(integer(
      "loop.realtime_priority", [](ServerConfig& c) -> int& { return c.loop.realtime_priority; }, 0, 99,
      "SCHED_FIFO priority of the control loop; 0: off"));
  t.push_back(boolean(
      "loop.lock_memory", [](ServerConfig& c) -> bool& { return c.loop.lock_memory; }, "mlockall() at start"));
  t.push_back(integer(
      "loop.cpu", [](ServerConfig& c) -> int& { return c.loop.cpu; }, -1, 1023,
      "pin the control loop to this CPU; -1: no pinning"));
  t.push_back(boolean(
      "loop.phase_lock_to_input", [](ServerConfig& c) -> bool& { return c.loop.phase_lock_to_input; },
      "slew the tick phase to just after the newest sample's arrival"));
  t.push_back(number(
      "loop.phase_offset_ms", [](ServerConfig& c) -> double& { return c.loop.phase_offset_s; }, 0.0, 50.0, "ms",
      "the phase lock's margin for the input's delivery jitter", 1e-3));
  t.back().max_given = [](const ServerConfig& c) { return 500.0 / c.loop.rate_hz; };
  t.back().max_text = "half a period";

  // engage
  t.push_back(number(
      "engage.switch_blend_s", [](ServerConfig& c) -> double& { return c.switch_blend_s; }, 0.0, 30.0, "s",
      "run-time switch: both algorithms run and their requests are blended this long"));
  t.push_back(boolean(
      "engage.auto_engage", [](ServerConfig& c) -> bool& { return c.engine.auto_engage; },
      "engage by itself when fresh input arrives"));
  t.push_back(number(
      "engage.engage_time_s", [](ServerConfig& c) -> double& { return c.engine.engage_time_s; }, 0.0, 60.0, "s",
      "the vehicle's motion is faded in over this time"));
  t.push_back(number(
      "engage.neutral_return.translation_speed_m_s",
      [](ServerConfig& c) -> double& { return c.engine.neutral_return.translation_speed_m_s; }, 1e-3, 1.0, "m/s",
      "PARKING and FAULT: the way back to neutral"));
  t.push_back(number(
      "engage.neutral_return.rotation_speed_deg_s",
      [](ServerConfig& c) -> double& { return c.engine.neutral_return.rotation_speed_rad_s; }, 0.01, 30.0, "deg/s",
      "below every canal threshold", kDeg));
  t.push_back(number(
      "engage.neutral_return.translation_acceleration_m_s2",
      [](ServerConfig& c) -> double& { return c.engine.neutral_return.translation_acceleration_m_s2; }, 1e-3, 10.0,
      "m/s^2", "the way back to neutral"));
  t.push_back(number(
      "engage.neutral_return.rotation_acceleration_deg_s2",
      [](ServerConfig& c) -> double& { return c.engine.neutral_return.rotation_acceleration_rad_s2; }, 0.01, 500.0,
      "deg/s^2", "the way back to neutral", kDeg));
  t.push_back(number(
      "engage.neutral_return.gain_1_s", [](ServerConfig& c) -> double& { return c.engine.neutral_return.gain_1_s; },
      0.05, 20.0, "1/s", "position → velocity gain"));
  t.push_back(number(
      "engage.oscillation_watchdog.energy_fraction",
      [](ServerConfig& c) -> double& { return c.engine.watchdog.energy_fraction; }, 0.01, 1.0, "",
      "FAULT when a rotation's mean kinetic energy over the window reaches this fraction of full "
      "speed's"));
  t.push_back(number(
      "engage.oscillation_watchdog.energy_window_s",
      [](ServerConfig& c) -> double& { return c.engine.watchdog.energy_window_s; }, 1.0, 60.0, "s",
      "the window of that mean"));

  // http
  t.push_back(number(
      "http.max_session_mb", [](ServerConfig& c) -> double& { return c.http.max_session_mb; }, 0.01, 1e5, "MB",
      "a session's CSV stops growing beyond this"));
  t.push_back(number(
      "http.max_session_mcap_mb", [](ServerConfig& c) -> double& { return c.http.max_session_mcap_mb; }, 0.01, 1e6,
      "MB", "a session's MCAP stops beyond this"));
  t.push_back(number(
      "http.max_sessions_total_mb", [](ServerConfig& c) -> double& { return c.http.max_sessions_total_mb; }, 0.01, 1e7,
      "MB", "all sessions together: the oldest are deleted beyond"));
  t.push_back(number(
      "http.stream_rate_hz", [](ServerConfig& c) -> double& { return c.http.stream_rate_hz; }, 20.0, 100.0, "Hz",
      "WebSocket frames per second"));
  t.push_back(integer(
      "http.max_connections", [](ServerConfig& c) -> int& { return c.http.max_connections; }, 1, 1000,
      "open TCP connections, HTTP and WebSocket together"));
  t.push_back(integer(
      "http.max_websocket_clients", [](ServerConfig& c) -> int& { return c.http.max_websocket_clients; }, 0, 1000,
      "of those, /ws clients"));
  t.back().max_given = [](const ServerConfig& c) { return c.http.max_connections; };
  t.back().max_text = "http.max_connections";
  t.push_back(integer(
      "http.max_connections_per_address", [](ServerConfig& c) -> int& { return c.http.max_connections_per_address; }, 1,
      1000, "HTTP connections from one client address"));
  t.push_back(integer(
      "http.max_downloads", [](ServerConfig& c) -> int& { return c.http.max_downloads; }, 1, 64,
      "session files streamed at once"));
  t.push_back(boolean(
      "http.allow_unauthenticated", [](ServerConfig& c) -> bool& { return c.http.allow_unauthenticated; },
      "a non-loopback listen without a token starts only with this"));

  // platform (the kinematics' actuator is read with the joints: platform.kinematics.actuator)
  for (std::size_t i = 0; i < kDofCount; ++i) {
    const std::string p = std::string("platform.limits.") + kDofNames[i] + ".";
    auto dof = [i](ServerConfig& c) -> platform::DofLimits& { return c.context.limits.dof[i]; };
    if (i < 3) {
      t.push_back(number(
          p + "min_m", [dof](ServerConfig& c) -> double& { return dof(c).position_min; }, -5.0, -1e-6, "m",
          "the box's lower bound [T Tables 2.1, 2.2]"));
      t.push_back(number(
          p + "max_m", [dof](ServerConfig& c) -> double& { return dof(c).position_max; }, 1e-6, 5.0, "m",
          "the box's upper bound"));
      t.push_back(number(
          p + "velocity_m_s", [dof](ServerConfig& c) -> double& { return dof(c).velocity; }, 1e-6, 10.0, "m/s",
          "symmetric velocity bound"));
      t.push_back(number(
          p + "acceleration_m_s2", [dof](ServerConfig& c) -> double& { return dof(c).acceleration; }, 1e-6, 100.0,
          "m/s^2", "symmetric acceleration bound"));
    } else {
      t.push_back(number(
          p + "min_deg", [dof](ServerConfig& c) -> double& { return dof(c).position_min; }, -89.0, -1e-6, "deg",
          "the box's lower bound", kDeg));
      t.push_back(number(
          p + "max_deg", [dof](ServerConfig& c) -> double& { return dof(c).position_max; }, 1e-6, 89.0, "deg",
          "the box's upper bound", kDeg));
      t.push_back(number(
          p + "velocity_deg_s", [dof](ServerConfig& c) -> double& { return dof(c).velocity; }, 1e-6, 1000.0, "deg/s",
          "symmetric velocity bound", kDeg));
      t.push_back(number(
          p + "acceleration_deg_s2", [dof](ServerConfig& c) -> double& { return dof(c).acceleration; }, 1e-6, 1e5,
          "deg/s^2", "symmetric acceleration bound", kDeg));
    }
  }
  const std::string actuator = "platform.kinematics.actuator.";
  t.push_back(number(
      actuator + "min_length_m", [](ServerConfig& c) -> double& { return c.context.hexapod.actuator.min_length_m; },
      1e-3, 20.0, "m", "a leg fully retracted, joint centre to joint centre"));
  t.push_back(number(
      actuator + "max_length_m", [](ServerConfig& c) -> double& { return c.context.hexapod.actuator.max_length_m; },
      1e-3, 20.0, "m", "a leg fully extended"));
  t.push_back(number(
      actuator + "velocity_m_s", [](ServerConfig& c) -> double& { return c.context.hexapod.actuator.velocity_m_s; },
      1e-3, 20.0, "m/s", "a leg's speed bound"));
  t.push_back(number(
      actuator + "acceleration_m_s2",
      [](ServerConfig& c) -> double& { return c.context.hexapod.actuator.acceleration_m_s2; }, 1e-3, 500.0, "m/s^2",
      "a leg's acceleration bound"));
  t.push_back(vec3(
      "platform.kinematics.base_to_platform_m",
      [](ServerConfig& c) -> Vec3& { return c.context.hexapod.base_to_platform_m; }, 10.0, "m",
      "the platform frame's origin at neutral, from the base frame's"));
  t.push_back(choice(
      "platform.workspace", [](ServerConfig& c) -> platform::WorkspaceMode& { return c.context.workspace; },
      std::vector<std::pair<std::string, platform::WorkspaceMode>>{{"actuators", platform::WorkspaceMode::kActuators},
                                                                   {"box", platform::WorkspaceMode::kBox},
                                                                   {"both", platform::WorkspaceMode::kBoth}},
      "what the safety limiter (and the MPC) enforce"));
  t.push_back(number(
      "platform.safety_limiter.braking_fraction",
      [](ServerConfig& c) -> double& { return c.context.limiter.braking_fraction; }, 0.01, 0.25, "-",
      "share of each acceleration limit kept for stopping at a bound"));
  t.push_back(number(
      "platform.safety_limiter.tracking_frequency_rad_s",
      [](ServerConfig& c) -> double& { return c.context.limiter.tracking_frequency_rad_s; }, 0.1, 1000.0, "rad/s",
      "how fast the limited command rejoins the request"));
  t.back().max_given = [](const ServerConfig& c) { return 0.5 * c.loop.rate_hz; };
  t.back().max_text = "0.5 × loop.rate_hz";
  t.push_back(vec3(
      "platform.simulator_head_offset_m", [](ServerConfig& c) -> Vec3& { return c.simulator_head_offset_m; }, 5.0, "m",
      "the simulator driver's head relative to the platform frame origin"));
  t.push_back(vec3(
      "vehicle.head_offset_m", [](ServerConfig& c) -> Vec3& { return c.engine.vehicle_head_offset_m; }, 5.0, "m",
      "the vehicle driver's head relative to the vehicle reference point"));

  // vestibular [T Tables 3.1, 3.2]
  const char* canals[3] = {"roll", "pitch", "yaw"};
  for (std::size_t i = 0; i < 3; ++i) {
    const std::string p = std::string("vestibular.canals.") + canals[i] + ".";
    auto canal = [i](ServerConfig& c) -> vestibular::CanalParameters& { return c.context.vestibular.canal[i]; };
    t.push_back(number(
        p + "t_long_s", [canal](ServerConfig& c) -> double& { return canal(c).t_long_s; }, 1e-3, 1e3, "s",
        "the canal's long time constant"));
    t.push_back(number(
        p + "t_short_s", [canal](ServerConfig& c) -> double& { return canal(c).t_short_s; }, 1e-3, 1e3, "s",
        "the canal's short time constant"));
    t.push_back(number(
        p + "t_adapt_s", [canal](ServerConfig& c) -> double& { return canal(c).t_adapt_s; }, 1e-3, 1e3, "s",
        "the canal's adaptation time constant"));
    t.push_back(number(
        p + "threshold_deg_s", [canal](ServerConfig& c) -> double& { return canal(c).threshold_rad_s; }, 0.0, 90.0,
        "deg/s", "the felt rotation rate's perception threshold", kDeg));
  }
  const char* otoliths[3] = {"x", "y", "z"};
  for (std::size_t i = 0; i < 3; ++i) {
    const std::string p = std::string("vestibular.otoliths.") + otoliths[i] + ".";
    auto otolith = [i](ServerConfig& c) -> vestibular::OtolithParameters& { return c.context.vestibular.otolith[i]; };
    t.push_back(number(
        p + "tau_long_s", [otolith](ServerConfig& c) -> double& { return otolith(c).tau_long_s; }, 1e-3, 1e3, "s",
        "the otolith's long time constant"));
    t.push_back(number(
        p + "tau_short_s", [otolith](ServerConfig& c) -> double& { return otolith(c).tau_short_s; }, 1e-3, 1e3, "s",
        "the otolith's short time constant"));
    t.push_back(number(
        p + "tau_adapt_s", [otolith](ServerConfig& c) -> double& { return otolith(c).tau_adapt_s; }, 1e-3, 1e3, "s",
        "the otolith's adaptation time constant"));
    t.push_back(number(
        p + "gain", [otolith](ServerConfig& c) -> double& { return otolith(c).gain; }, 1e-3, 100.0, "-",
        "the otolith's gain"));
    t.push_back(number(
        p + "threshold_m_s2", [otolith](ServerConfig& c) -> double& { return otolith(c).threshold_m_s2; }, 0.0, 10.0,
        "m/s^2", "the felt specific force's perception threshold"));
  }
  return t;
}

std::string parent_of(const std::string& path) {
  const auto dot = path.rfind('.');
  return dot == std::string::npos ? "" : path.substr(0, dot);
}

}  // namespace

const std::vector<ServerSetting>& server_settings() {
  static const std::vector<ServerSetting> table = declare();
  return table;
}

std::vector<const ServerSetting*> settings_of(const std::string& section) {
  std::vector<const ServerSetting*> out;
  for (const auto& s : server_settings())
    if (parent_of(s.spec.name) == section) out.push_back(&s);
  return out;
}

const ServerSetting* find_server_setting(const std::string& path) {
  for (const auto& s : server_settings())
    if (s.spec.name == path) return &s;
  return nullptr;
}

}  // namespace otolith::server

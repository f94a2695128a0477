// The server's configuration (config/otolith.yaml), loaded and validated as a whole: any error
// names the file, line and field, and nothing is applied.
#pragma once

#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "controllers/algorithm/motion_cueing_algorithm.hpp"
#include "controllers/supervisor/cueing_engine.hpp"

namespace otolith::server {

/// "FILE:LINE:COL: FIELD: REASON", control bytes of the input escaped (\x1b).
class ConfigError : public std::runtime_error {
 public:
  ConfigError(const std::string& file, int line, int column, const std::string& field, const std::string& reason);
  const std::string& field() const { return field_; }
  int line() const { return line_; }

 private:
  std::string field_;
  int line_;
};

/// Where the vehicle's motion comes from (dds.input).
enum class InputSource { kOtolith, kRos2Imu };

/// dds.ros2: ROS 2 topics on the wire (server/dds/ros2/, docs/reference/dds.md#ros-2-on-the-wire).
/// Topic names are ROS names ("/imu"); on the wire they are "rt" + name ("rt/imu").
struct Ros2Settings {
  std::string imu_topic = "/imu";                       ///< sensor_msgs/msg/Imu, with dds.input: ros2_imu
  std::string odometry_topic;                           ///< nav_msgs/msg/Odometry (body velocity); "" = none
  double angular_acceleration_filter_s = 0.02;          ///< low-pass time constant of the derived ω̇ [s]
  bool publish = false;                                 ///< publish the platform as the three topics below
  std::string pose_topic = "/otolith/platform/pose";    ///< geometry_msgs/msg/PoseStamped
  std::string twist_topic = "/otolith/platform/twist";  ///< geometry_msgs/msg/TwistStamped
  std::string joint_state_topic = "/otolith/platform/joint_states";  ///< sensor_msgs/msg/JointState
  std::string frame_id = "otolith_neutral";                          ///< header.frame_id of pose and twist
};
/// The DDS topic of a ROS 2 topic name ("/imu" → "rt/imu").
inline std::string ros2_dds_topic(const std::string& ros_name) {
  return "rt" + ros_name;
}
/// "" if `name` is a valid absolute ROS 2 topic name, else the reason.
std::string ros2_topic_name_error(const std::string& name);
const char* input_source_name(InputSource source);

/// dds.publisher_takeover: when another VehicleState (or Imu) publisher may replace the followed one
/// by itself (server/inputs/input_gate.hpp): when_parked (the default), operator (never), or
/// after_silence (as soon as the followed one is silent for the input timeout).
enum class PublisherTakeover : std::uint8_t { kWhenParked, kOperator, kAfterSilence };
const char* publisher_takeover_name(PublisherTakeover takeover);

struct DdsSettings {
  int domain = 0;
  std::string profile_file;  ///< Fast DDS XML profile, absolute (resolved against the config)
  std::string profile;       ///< participant profile name in it; "" = Fast DDS defaults
  std::string vehicle_state_topic = "otolith/vehicle_state";
  std::string platform_command_topic = "otolith/platform_command";
  std::string actuator_command_topic = "otolith/actuator_command";  ///< docs/reference/dds.md
  std::string cueing_status_topic = "otolith/cueing_status";
  std::string drive_status_topic = "otolith/drive_status";       ///< `otolith drive` → the server
  std::string vehicle_preview_topic = "otolith/VehiclePreview";  ///< docs/reference/dds.md#prediction-inputs
  std::string driver_input_topic = "otolith/DriverInput";
  InputSource input = InputSource::kOtolith;
  Ros2Settings ros2;
  PublisherTakeover publisher_takeover = PublisherTakeover::kWhenParked;
};

struct LoopSettings {
  double rate_hz = 100.0;
  double input_timeout_s = 0.1;
  double park_timeout_s = 30.0;      ///< SIGTERM: longest time spent parking before exiting
  int status_divider = 10;           ///< publish CueingStatus every N ticks
  int realtime_priority = 0;         ///< SCHED_FIFO priority of the loop thread; 0 = normal
  bool lock_memory = false;          ///< mlockall(MCL_CURRENT | MCL_FUTURE) at start
  int cpu = -1;                      ///< CPU the loop thread is pinned to; -1 = none
  bool phase_lock_to_input = false;  ///< slew the tick phase to just after the input's arrival
  double phase_offset_s = 0.3e-3;    ///< phase lock: compute this long after the input arrived
};

struct HttpSettings {
  std::string listen = "127.0.0.1:8080";  ///< HOST:PORT; "" disables the HTTP server
  std::string token;                      ///< when set, state-changing requests need "Bearer <token>"
  std::string sessions_dir = "/tmp/otolith-sessions";
  double max_session_mb = 200.0;          ///< a session's CSV stops growing beyond this
  double max_session_mcap_mb = 1000.0;    ///< a session's MCAP (about 5x the CSV) beyond this
  double max_sessions_total_mb = 3000.0;  ///< all sessions together: the oldest are deleted beyond
  double stream_rate_hz = 25.0;           ///< WebSocket frames per second
  int max_connections = 64;               ///< open TCP connections (HTTP and WebSocket): the oldest idle closed beyond
  int max_websocket_clients = 16;         ///< of those, /ws clients; the most lagging, then oldest, closed beyond
  int max_connections_per_address = 16;   ///< from one client address (at most max_connections)
  int max_downloads = 8;                  ///< session files streamed at once (half of them per address); 503 beyond
  std::vector<std::string> allowed_origins;  ///< Origins besides the dashboard's own ("http://h:p")
  std::vector<std::string> allowed_hosts;    ///< Host names besides the listen address ("name[:port]")
  bool allow_unauthenticated = false;        ///< a non-loopback listen without a token starts only with this
};

/// True when `listen` ("HOST:PORT") is on a loopback address (localhost, 127.0.0.0/8, ::1).
bool loopback_listen(const std::string& listen);

/// A dashboard alert rule (dashboard.alerts; docs/guide/dashboard.md#alert-rules): it holds when the
/// stream's `signal` (a path of the frame, e.g. timing.period_jitter_p99_us, in the units the
/// dashboard shows it) is above or below `value` for `for_s`. Every page raises it the same way.
struct DashboardAlert {
  std::string name;
  std::string signal;
  bool above = true;  ///< else below
  double value = 0.0;
  double for_s = 0.0;
};

struct ServerConfig {
  std::string source_file;
  DdsSettings dds;
  LoopSettings loop;
  HttpSettings http;
  cueing::CueingContext context;                 ///< sample time, limits, vestibular parameters
  cueing::EngineSettings engine;                 ///< head offset, engage behaviour, limiter
  double switch_blend_s = 1.0;                   ///< run-time algorithm switch: blend time
  std::vector<DashboardAlert> dashboard_alerts;  ///< dashboard.alerts
  Vec3 simulator_head_offset_m{0.0, 0.0, -1.0};
  std::string active_algorithm = "classical";
  /// Validated parameters of every algorithm (defaults where the file says nothing).
  std::map<std::string, ParameterValues> algorithm_parameters;
};

/// Loads and validates; throws ConfigError. Every algorithm's parameters are also tried through
/// configure(), so a file that loads is one the server can run. `path` must be a regular file
/// (a directory, FIFO or device is refused without blocking) of at most kMaxConfigBytes.
ServerConfig load_config(const std::string& path);
/// The same from the file's text; `source_name` stands for the file in errors, relative paths in
/// it are resolved against `base_dir`. load_config reads the file and calls this.
ServerConfig load_config_from_string(const std::string& text, const std::string& source_name,
                                     const std::string& base_dir);
constexpr std::size_t kMaxConfigBytes = 4u << 20;

/// http.listen and `serve --http`: "HOST:PORT" with HOST an IPv4 literal, "localhost" or an IPv6
/// literal in brackets ("[::1]:8080"), PORT an integer in 1..65535.
struct ListenAddress {
  std::string host;  ///< without brackets; "localhost" stays as written
  unsigned short port = 0;
};
/// "" and fills `out` when valid, else the reason.
std::string parse_listen_address(const std::string& text, ListenAddress& out);

/// The built-in defaults (what an empty file gives), for tools that run without a file.
ServerConfig default_config();

/// A configured instance of `name` from the config (throws std::invalid_argument if unknown).
std::unique_ptr<cueing::MotionCueingAlgorithm> make_configured_algorithm(const ServerConfig& config,
                                                                         const std::string& name);

}  // namespace otolith::server

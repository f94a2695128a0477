// The DDS edge (eProsima Fast DDS 2.x): one participant, typed readers and writers, conversion to
// the plain structs of messages.hpp. Nothing outside server/dds/ includes Fast DDS headers.
#pragma once

#include <functional>
#include <memory>
#include <string>

#include "server/config/server_config.hpp"
#include "server/dds/messages.hpp"
#include "server/dds/ros2_wire.hpp"
#include "server/dds/wire_participant.hpp"

namespace otolith::server {

struct DdsEndpointSettings {
  int domain = 0;
  std::string profile_file;  ///< Fast DDS XML; "" = library defaults
  std::string profile;       ///< participant profile name in it
  std::string participant_name = "otolith";
};

/// The endpoint of the configured `dds` section (domain, profile file and profile) for a participant
/// of that name: every command's participant is made from the configuration the same way.
DdsEndpointSettings endpoint_settings(const DdsSettings& dds, std::string participant_name);

/// Handle of the publication a sample came from (distinguishes restarted or second publishers).
using PublicationId = otolith_wire::PublicationId;

class DdsParticipant {
 public:
  explicit DdsParticipant(const DdsEndpointSettings& settings);  // throws std::runtime_error
  ~DdsParticipant();
  DdsParticipant(const DdsParticipant&) = delete;
  DdsParticipant& operator=(const DdsParticipant&) = delete;

  /// Calls `on_sample` on Fast DDS's listener thread for every VehicleState received.
  void subscribe_vehicle_state(const std::string& topic,
                               std::function<void(const VehicleMessage&, PublicationId)> on_sample);
  void subscribe_platform_command(const std::string& topic, std::function<void(const CommandMessage&)> on_sample);
  void subscribe_cueing_status(const std::string& topic, std::function<void(const StatusMessage&)> on_sample);

  /// Prediction inputs (docs/reference/dds.md#prediction-inputs), callbacks on the listener thread.
  void subscribe_vehicle_preview(const std::string& topic,
                                 std::function<void(const PreviewMessage&, PublicationId)> on_sample);
  void subscribe_driver_input(const std::string& topic,
                              std::function<void(const DriverMessage&, PublicationId)> on_sample);
  void advertise_vehicle_preview(const std::string& topic);
  void advertise_driver_input(const std::string& topic);
  bool write(const PreviewMessage& message);
  bool write(const DriverMessage& message);

  void advertise_vehicle_state(const std::string& topic);
  void advertise_platform_command(const std::string& topic);
  void advertise_cueing_status(const std::string& topic);
  /// Once advertised, every write(CommandMessage) also writes its ActuatorCommand (same sequence
  /// number, same stamps), PlatformCommand first.
  void advertise_actuator_command(const std::string& topic);
  void subscribe_actuator_command(const std::string& topic, std::function<void(const ActuatorMessage&)> on_sample);

  /// `otolith drive`'s status, published by the drive, read by the server (callback on the listener thread).
  void subscribe_drive_status(const std::string& topic, std::function<void(const DriveStatusMessage&)> on_sample);
  void advertise_drive_status(const std::string& topic);

  /// ROS 2 topics (server/dds/ros2_wire.hpp) on this participant; callbacks on the listener thread
  /// with the messages as sent (REP-103 frames: server/dds/ros2/ converts).
  void subscribe_ros2_imu(
      const std::string& topic,
      std::function<void(const otolith_wire::RosImu&, const otolith_wire::RosSampleOrigin&)> on_sample);
  void subscribe_ros2_odometry(
      const std::string& topic,
      std::function<void(const otolith_wire::RosOdometry&, const otolith_wire::RosSampleOrigin&)> on_sample);
  /// Once advertised, every write(CommandMessage) also writes PoseStamped, TwistStamped and
  /// JointState (server/dds/ros2/ros2_output.hpp), after the PlatformCommand and ActuatorCommand.
  void advertise_ros2_outputs(const otolith_wire::RosOutputTopics& topics);

  /// Writes; not for the real-time thread (may block inside the middleware).
  bool write(const VehicleMessage& message);
  bool write(const CommandMessage& message);
  bool write(const StatusMessage& message);
  bool write(const DriveStatusMessage& message);

  /// Number of matched readers of our PlatformCommand / VehicleState writers (for tests, waiting).
  int platform_command_subscribers() const;
  int vehicle_state_subscribers() const;
  int vehicle_state_publishers() const;

 private:
  otolith_wire::Ros2Wire& ros2();

  otolith_wire::WireParticipant wire_;
  std::unique_ptr<otolith_wire::Ros2Wire> ros2_;  // after wire_: destroyed first
};

}  // namespace otolith::server

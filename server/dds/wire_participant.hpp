// One Fast DDS 2.x participant with typed readers and writers, in terms of the flat wire structs.
// Only the .cpp files of server/dds/ (and fastdds_entities.hpp, which they share) include Fast DDS
// and the generated headers.
#pragma once

#include <functional>
#include <memory>
#include <string>

#include "server/dds/wire_types.hpp"

namespace eprosima::fastdds::dds {
class DomainParticipant;
}

namespace otolith_wire {

struct WireSettings {
  int domain = 0;
  std::string profile_file;  ///< Fast DDS XML; "" = library defaults
  std::string profile;       ///< participant profile name in it
  std::string participant_name = "otolith";
};

/// Handle of the publication a sample came from (distinguishes restarted or second publishers).
using PublicationId = std::uint64_t;

class WireParticipant {
 public:
  explicit WireParticipant(const WireSettings& settings);  // throws std::runtime_error
  ~WireParticipant();
  WireParticipant(const WireParticipant&) = delete;
  WireParticipant& operator=(const WireParticipant&) = delete;

  /// Calls `on_sample` on Fast DDS's listener thread for every VehicleState received.
  void subscribe_vehicle_state(const std::string& topic,
                               std::function<void(const VehicleState&, PublicationId)> on_sample);
  void subscribe_platform_command(const std::string& topic, std::function<void(const PlatformCommand&)> on_sample);
  void subscribe_cueing_status(const std::string& topic, std::function<void(const CueingStatus&)> on_sample);
  void subscribe_actuator_command(const std::string& topic, std::function<void(const ActuatorCommand&)> on_sample);

  /// `otolith drive`'s status (DriveStatus).
  void subscribe_drive_status(const std::string& topic, std::function<void(const DriveStatus&)> on_sample);
  void advertise_drive_status(const std::string& topic);
  bool write(const DriveStatus& message);
  /// Prediction inputs (VehiclePreview, DriverInput): callbacks on the listener thread.
  void subscribe_vehicle_preview(const std::string& topic,
                                 std::function<void(const VehiclePreview&, PublicationId)> on_sample);
  void subscribe_driver_input(const std::string& topic,
                              std::function<void(const DriverInput&, PublicationId)> on_sample);
  void advertise_vehicle_preview(const std::string& topic);
  void advertise_driver_input(const std::string& topic);
  bool write(const VehiclePreview& message);
  bool write(const DriverInput& message);

  void advertise_vehicle_state(const std::string& topic);
  void advertise_platform_command(const std::string& topic);
  void advertise_cueing_status(const std::string& topic);
  void advertise_actuator_command(const std::string& topic);
  bool actuator_command_advertised() const;

  /// Writes; not for the real-time thread (may block inside the middleware).
  bool write(const VehicleState& message);
  bool write(const PlatformCommand& message);
  bool write(const CueingStatus& message);
  bool write(const ActuatorCommand& message);

  /// Number of matched readers of our PlatformCommand / VehicleState writers (for tests, waiting).
  int platform_command_subscribers() const;
  int vehicle_state_subscribers() const;
  int vehicle_state_publishers() const;

  /// The Fast DDS participant, for the ROS 2 edge (ros2_wire.cpp) only.
  eprosima::fastdds::dds::DomainParticipant* native_participant() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace otolith_wire

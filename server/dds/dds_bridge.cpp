#include "server/dds/dds_bridge.hpp"

#include "server/dds/ros2/ros2_output.hpp"

namespace otolith::server {

DdsEndpointSettings endpoint_settings(const DdsSettings& dds, std::string participant_name) {
  DdsEndpointSettings s;
  s.domain = dds.domain;
  s.profile_file = dds.profile_file;
  s.profile = dds.profile;
  s.participant_name = std::move(participant_name);
  return s;
}
namespace W = otolith_wire;
namespace {

Eigen::Vector3d vec(const std::array<double, 3>& a) {
  return {a[0], a[1], a[2]};
}
std::array<double, 3> arr(const Eigen::Vector3d& v) {
  return {v.x(), v.y(), v.z()};
}

W::WireSettings wire_settings(const DdsEndpointSettings& s) {
  return {s.domain, s.profile_file, s.profile, s.participant_name};
}

// The five motion vectors a VehicleState and a preview sample carry, named alike on the wire and
// in the engine's sample; `v` turns one side's vectors into the other's.
template <typename To, typename From, typename Vector>
void copy_motion(const From& f, To& t, Vector v) {
  t.specific_force = v(f.specific_force);
  t.angular_velocity = v(f.angular_velocity);
  t.angular_acceleration = v(f.angular_acceleration);
  t.euler = v(f.euler);
  t.velocity = v(f.velocity);
}

// A VehicleState's sample, both ways: the motion and the steering and axle forces.
template <typename To, typename From, typename Vector>
void copy_vehicle_sample(const From& f, To& t, Vector v) {
  copy_motion(f, t, v);
  t.steering_angle = f.steering_angle;
  t.longitudinal_force_front = f.longitudinal_force_front;
  t.longitudinal_force_rear = f.longitudinal_force_rear;
}

VehicleMessage convert(const W::VehicleState& s) {
  VehicleMessage m;
  m.sequence_number = s.sequence_number;
  m.stamp_ns = s.stamp_ns;
  m.sample.t = static_cast<double>(s.stamp_ns) * 1e-9;
  copy_vehicle_sample(s, m.sample, vec);
  return m;
}

W::VehicleState convert(const VehicleMessage& m) {
  W::VehicleState s;
  s.sequence_number = m.sequence_number;
  s.stamp_ns = m.stamp_ns;
  copy_vehicle_sample(m.sample, s, arr);
  return s;
}

W::PlatformCommand convert(const CommandMessage& m) {
  W::PlatformCommand c;
  c.sequence_number = m.sequence_number;
  c.stamp_ns = m.stamp_ns;
  c.source_stamp_ns = m.source_stamp_ns;
  c.mode = static_cast<std::uint32_t>(m.mode);
  c.position = arr(m.state.position());
  c.euler = arr(m.state.euler());
  c.velocity = arr(m.state.linear_velocity());
  c.euler_rate = arr(m.state.euler_rate());
  c.acceleration = arr(m.state.linear_acceleration());
  c.euler_acceleration = arr(m.state.euler_acceleration());
  return c;
}

W::ActuatorCommand actuators(const CommandMessage& m) {
  W::ActuatorCommand c;
  c.sequence_number = m.sequence_number;
  c.stamp_ns = m.stamp_ns;
  c.source_stamp_ns = m.source_stamp_ns;
  c.mode = static_cast<std::uint32_t>(m.mode);
  for (std::size_t i = 0; i < 6; ++i) {
    const auto e = static_cast<Eigen::Index>(i);
    c.length[i] = m.legs.length(e);
    c.velocity[i] = m.legs.velocity(e);
    c.acceleration[i] = m.legs.acceleration(e);
  }
  return c;
}

ActuatorMessage convert(const W::ActuatorCommand& c) {
  ActuatorMessage m;
  m.sequence_number = c.sequence_number;
  m.stamp_ns = c.stamp_ns;
  m.source_stamp_ns = c.source_stamp_ns;
  m.mode = static_cast<cueing::CueingMode>(c.mode);
  for (std::size_t i = 0; i < 6; ++i) {
    const auto e = static_cast<Eigen::Index>(i);
    m.legs.length(e) = c.length[i];
    m.legs.velocity(e) = c.velocity[i];
    m.legs.acceleration(e) = c.acceleration[i];
  }
  return m;
}

CommandMessage convert(const W::PlatformCommand& c) {
  CommandMessage m;
  m.sequence_number = c.sequence_number;
  m.stamp_ns = c.stamp_ns;
  m.source_stamp_ns = c.source_stamp_ns;
  m.mode = static_cast<cueing::CueingMode>(c.mode);
  m.state.pose << vec(c.position), vec(c.euler);
  m.state.velocity << vec(c.velocity), vec(c.euler_rate);
  m.state.acceleration << vec(c.acceleration), vec(c.euler_acceleration);
  return m;
}

// CueingStatus and StatusMessage name their fields alike: one copy for both ways, `v` turning one
// side's vectors into the other's.
template <typename To, typename From, typename Vector>
To copy_status(const From& f, Vector v) {
  To t;
  t.sequence_number = f.sequence_number;
  t.stamp_ns = f.stamp_ns;
  t.mode = static_cast<decltype(t.mode)>(f.mode);
  t.algorithm = f.algorithm;
  t.felt_vehicle_specific_force = v(f.felt_vehicle_specific_force);
  t.felt_vehicle_angular_velocity = v(f.felt_vehicle_angular_velocity);
  t.felt_platform_specific_force = v(f.felt_platform_specific_force);
  t.felt_platform_angular_velocity = v(f.felt_platform_angular_velocity);
  t.position_usage = f.position_usage;
  t.input_age_s = f.input_age_s;
  t.rejected_samples = f.rejected_samples;
  t.step_time_us = f.step_time_us;
  t.period_jitter_us = f.period_jitter_us;
  t.limiter_active = f.limiter_active;
  return t;
}
W::CueingStatus convert(const StatusMessage& m) {
  return copy_status<W::CueingStatus>(m, arr);
}
StatusMessage convert(const W::CueingStatus& s) {
  return copy_status<StatusMessage>(s, vec);
}

// VehiclePreview and PreviewMessage (and their samples) name their fields alike: one copy for both
// ways, `v` turning one side's vectors into the other's. The count is copied as it is (the server
// refuses more than 80).
static_assert(std::tuple_size<decltype(W::VehiclePreview::samples)>::value == prediction::kMaxPreviewSamples,
              "the wire preview holds as many samples as the engine's");
template <typename To, typename From, typename Vector>
To copy_preview(const From& f, Vector v) {
  To t;
  t.sequence_number = f.sequence_number;
  t.stamp_ns = f.stamp_ns;
  t.state_sequence_number = f.state_sequence_number;
  t.count = f.count;
  for (std::size_t i = 0; i < t.samples.size(); ++i) {
    const auto& a = f.samples[i];
    auto& b = t.samples[i];
    b.dt_s = a.dt_s;
    copy_motion(a, b, v);
  }
  return t;
}
PreviewMessage convert(const W::VehiclePreview& w) {
  return copy_preview<PreviewMessage>(w, vec);
}
W::VehiclePreview convert(const PreviewMessage& p) {
  return copy_preview<W::VehiclePreview>(p, arr);
}

DriverMessage convert(const W::DriverInput& w) {
  DriverMessage m;
  m.sequence_number = w.sequence_number;
  m.stamp_ns = w.stamp_ns;
  m.controls.valid = true;
  m.controls.throttle = w.throttle;
  m.controls.brake = w.brake;
  m.controls.steering_wheel_angle = w.steering_wheel_angle;
  m.controls.steering_wheel_rate = w.steering_wheel_rate;
  return m;
}

W::DriverInput convert(const DriverMessage& m) {
  W::DriverInput w;
  w.sequence_number = m.sequence_number;
  w.stamp_ns = m.stamp_ns;
  w.throttle = m.controls.throttle;
  w.brake = m.controls.brake;
  w.steering_wheel_angle = m.controls.steering_wheel_angle;
  w.steering_wheel_rate = m.controls.steering_wheel_rate;
  return w;
}

// A wire callback that hands the sample, converted, to `on_sample` (with the publication, where the
// topic's callback takes it).
template <typename Callback>
auto converted(Callback on_sample) {
  return [f = std::move(on_sample)](const auto& wire, auto... publication) { f(convert(wire), publication...); };
}
}  // namespace

DdsParticipant::DdsParticipant(const DdsEndpointSettings& settings) : wire_(wire_settings(settings)) {}
DdsParticipant::~DdsParticipant() = default;

void DdsParticipant::subscribe_vehicle_state(const std::string& topic,
                                             std::function<void(const VehicleMessage&, PublicationId)> on_sample) {
  wire_.subscribe_vehicle_state(topic, converted(std::move(on_sample)));
}
void DdsParticipant::subscribe_platform_command(const std::string& topic,
                                                std::function<void(const CommandMessage&)> on_sample) {
  wire_.subscribe_platform_command(topic, converted(std::move(on_sample)));
}
void DdsParticipant::subscribe_cueing_status(const std::string& topic,
                                             std::function<void(const StatusMessage&)> on_sample) {
  wire_.subscribe_cueing_status(topic, converted(std::move(on_sample)));
}
void DdsParticipant::subscribe_actuator_command(const std::string& topic,
                                                std::function<void(const ActuatorMessage&)> on_sample) {
  wire_.subscribe_actuator_command(topic, converted(std::move(on_sample)));
}
void DdsParticipant::advertise_actuator_command(const std::string& topic) {
  wire_.advertise_actuator_command(topic);
}
void DdsParticipant::advertise_vehicle_state(const std::string& topic) {
  wire_.advertise_vehicle_state(topic);
}
void DdsParticipant::subscribe_vehicle_preview(const std::string& topic,
                                               std::function<void(const PreviewMessage&, PublicationId)> on_sample) {
  wire_.subscribe_vehicle_preview(topic, converted(std::move(on_sample)));
}
void DdsParticipant::subscribe_driver_input(const std::string& topic,
                                            std::function<void(const DriverMessage&, PublicationId)> on_sample) {
  wire_.subscribe_driver_input(topic, converted(std::move(on_sample)));
}
void DdsParticipant::advertise_vehicle_preview(const std::string& topic) {
  wire_.advertise_vehicle_preview(topic);
}
void DdsParticipant::advertise_driver_input(const std::string& topic) {
  wire_.advertise_driver_input(topic);
}
bool DdsParticipant::write(const PreviewMessage& m) {
  return wire_.write(convert(m));
}
bool DdsParticipant::write(const DriverMessage& m) {
  return wire_.write(convert(m));
}
void DdsParticipant::advertise_platform_command(const std::string& topic) {
  wire_.advertise_platform_command(topic);
}
void DdsParticipant::advertise_cueing_status(const std::string& topic) {
  wire_.advertise_cueing_status(topic);
}
bool DdsParticipant::write(const VehicleMessage& m) {
  return wire_.write(convert(m));
}
bool DdsParticipant::write(const CommandMessage& m) {
  bool ok = wire_.write(convert(m));
  if (wire_.actuator_command_advertised()) ok = wire_.write(actuators(m)) && ok;
  if (ros2_ && ros2_->outputs_advertised()) ok = ros2_->write(ros2::platform_output(m)) && ok;
  return ok;
}
otolith_wire::Ros2Wire& DdsParticipant::ros2() {
  if (!ros2_) ros2_ = std::make_unique<otolith_wire::Ros2Wire>(wire_);
  return *ros2_;
}
void DdsParticipant::subscribe_ros2_imu(
    const std::string& topic,
    std::function<void(const otolith_wire::RosImu&, const otolith_wire::RosSampleOrigin&)> on_sample) {
  ros2().subscribe_imu(topic, std::move(on_sample));
}
void DdsParticipant::subscribe_ros2_odometry(
    const std::string& topic,
    std::function<void(const otolith_wire::RosOdometry&, const otolith_wire::RosSampleOrigin&)> on_sample) {
  ros2().subscribe_odometry(topic, std::move(on_sample));
}
void DdsParticipant::advertise_ros2_outputs(const otolith_wire::RosOutputTopics& topics) {
  ros2().advertise_outputs(topics);
}
bool DdsParticipant::write(const StatusMessage& m) {
  return wire_.write(convert(m));
}
void DdsParticipant::subscribe_drive_status(const std::string& topic,
                                            std::function<void(const DriveStatusMessage&)> on_sample) {
  wire_.subscribe_drive_status(topic, std::move(on_sample));
}
void DdsParticipant::advertise_drive_status(const std::string& topic) {
  wire_.advertise_drive_status(topic);
}
bool DdsParticipant::write(const DriveStatusMessage& m) {
  return wire_.write(m);
}
int DdsParticipant::platform_command_subscribers() const {
  return wire_.platform_command_subscribers();
}
int DdsParticipant::vehicle_state_subscribers() const {
  return wire_.vehicle_state_subscribers();
}
int DdsParticipant::vehicle_state_publishers() const {
  return wire_.vehicle_state_publishers();
}

}  // namespace otolith::server

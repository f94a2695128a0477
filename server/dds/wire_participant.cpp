#include "server/dds/wire_participant.hpp"

#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>

#include <cstring>
#include <mutex>
#include <stdexcept>
#include <vector>

#include "otolith.h"
#include "otolithPubSubTypes.h"
#include "server/dds/fastdds_entities.hpp"

namespace otolith_wire {
namespace dds = eprosima::fastdds::dds;
namespace W = otolith_wire;
namespace {

std::array<double, 3> from_idl(const ::otolith::Vec3& v) {
  return {v.x(), v.y(), v.z()};
}
::otolith::Vec3 to_idl(const std::array<double, 3>& v) {
  ::otolith::Vec3 out;
  out.x(v[0]);
  out.y(v[1]);
  out.z(v[2]);
  return out;
}

// The five motion vectors of a VehicleState and of a PreviewSample, from the IDL type and to it.
template <typename Idl, typename Plain>
void motion_from_idl(const Idl& s, Plain& m) {
  m.specific_force = from_idl(s.specific_force());
  m.angular_velocity = from_idl(s.angular_velocity());
  m.angular_acceleration = from_idl(s.angular_acceleration());
  m.euler = from_idl(s.euler());
  m.velocity = from_idl(s.velocity());
}
template <typename Plain, typename Idl>
void motion_to_idl(const Plain& m, Idl& s) {
  s.specific_force(to_idl(m.specific_force));
  s.angular_velocity(to_idl(m.angular_velocity));
  s.angular_acceleration(to_idl(m.angular_acceleration));
  s.euler(to_idl(m.euler));
  s.velocity(to_idl(m.velocity));
}

W::VehicleState convert(const ::otolith::VehicleState& s) {
  W::VehicleState m;
  m.sequence_number = s.sequence_number();
  m.stamp_ns = s.stamp_ns();
  motion_from_idl(s, m);
  m.steering_angle = s.steering_angle();
  m.longitudinal_force_front = s.longitudinal_force_front();
  m.longitudinal_force_rear = s.longitudinal_force_rear();
  return m;
}

::otolith::VehicleState convert(const W::VehicleState& m) {
  ::otolith::VehicleState s;
  s.sequence_number(m.sequence_number);
  s.stamp_ns(m.stamp_ns);
  motion_to_idl(m, s);
  s.steering_angle(m.steering_angle);
  s.longitudinal_force_front(m.longitudinal_force_front);
  s.longitudinal_force_rear(m.longitudinal_force_rear);
  return s;
}

::otolith::PlatformCommand convert(const W::PlatformCommand& m) {
  ::otolith::PlatformCommand c;
  c.sequence_number(m.sequence_number);
  c.stamp_ns(m.stamp_ns);
  c.source_stamp_ns(m.source_stamp_ns);
  c.mode(static_cast<::otolith::CueingMode>(m.mode));
  c.position(to_idl(m.position));
  c.euler(to_idl(m.euler));
  c.velocity(to_idl(m.velocity));
  c.euler_rate(to_idl(m.euler_rate));
  c.acceleration(to_idl(m.acceleration));
  c.euler_acceleration(to_idl(m.euler_acceleration));
  return c;
}

W::PlatformCommand convert(const ::otolith::PlatformCommand& c) {
  W::PlatformCommand m;
  m.sequence_number = c.sequence_number();
  m.stamp_ns = c.stamp_ns();
  m.source_stamp_ns = c.source_stamp_ns();
  m.mode = static_cast<std::uint32_t>(c.mode());
  m.position = from_idl(c.position());
  m.euler = from_idl(c.euler());
  m.velocity = from_idl(c.velocity());
  m.euler_rate = from_idl(c.euler_rate());
  m.acceleration = from_idl(c.acceleration());
  m.euler_acceleration = from_idl(c.euler_acceleration());
  return m;
}

::otolith::ActuatorCommand convert(const W::ActuatorCommand& m) {
  ::otolith::ActuatorCommand c;
  c.sequence_number(m.sequence_number);
  c.stamp_ns(m.stamp_ns);
  c.source_stamp_ns(m.source_stamp_ns);
  c.mode(static_cast<::otolith::CueingMode>(m.mode));
  c.length(m.length);
  c.velocity(m.velocity);
  c.acceleration(m.acceleration);
  return c;
}

W::ActuatorCommand convert(const ::otolith::ActuatorCommand& c) {
  W::ActuatorCommand m;
  m.sequence_number = c.sequence_number();
  m.stamp_ns = c.stamp_ns();
  m.source_stamp_ns = c.source_stamp_ns();
  m.mode = static_cast<std::uint32_t>(c.mode());
  m.length = c.length();
  m.velocity = c.velocity();
  m.acceleration = c.acceleration();
  return m;
}

::otolith::CueingStatus convert(const W::CueingStatus& m) {
  ::otolith::CueingStatus s;
  s.sequence_number(m.sequence_number);
  s.stamp_ns(m.stamp_ns);
  s.mode(static_cast<::otolith::CueingMode>(m.mode));
  s.algorithm(m.algorithm);
  s.felt_vehicle_specific_force(to_idl(m.felt_vehicle_specific_force));
  s.felt_vehicle_angular_velocity(to_idl(m.felt_vehicle_angular_velocity));
  s.felt_platform_specific_force(to_idl(m.felt_platform_specific_force));
  s.felt_platform_angular_velocity(to_idl(m.felt_platform_angular_velocity));
  s.position_usage(m.position_usage);
  s.input_age_s(m.input_age_s);
  s.rejected_samples(m.rejected_samples);
  s.step_time_us(m.step_time_us);
  s.period_jitter_us(m.period_jitter_us);
  s.limiter_active(m.limiter_active);
  return s;
}

W::CueingStatus convert(const ::otolith::CueingStatus& s) {
  W::CueingStatus m;
  m.sequence_number = s.sequence_number();
  m.stamp_ns = s.stamp_ns();
  m.mode = static_cast<std::uint32_t>(s.mode());
  m.algorithm = s.algorithm();
  m.felt_vehicle_specific_force = from_idl(s.felt_vehicle_specific_force());
  m.felt_vehicle_angular_velocity = from_idl(s.felt_vehicle_angular_velocity());
  m.felt_platform_specific_force = from_idl(s.felt_platform_specific_force());
  m.felt_platform_angular_velocity = from_idl(s.felt_platform_angular_velocity());
  m.position_usage = s.position_usage();
  m.input_age_s = s.input_age_s();
  m.rejected_samples = s.rejected_samples();
  m.step_time_us = s.step_time_us();
  m.period_jitter_us = s.period_jitter_us();
  m.limiter_active = s.limiter_active();
  return m;
}

::otolith::DriveStatus convert(const W::DriveStatus& m) {
  ::otolith::DriveStatus s;
  s.sequence_number(m.sequence_number);
  s.stamp_ns(m.stamp_ns);
  s.protocol(m.protocol);
  s.port(m.port);
  s.state(m.state);
  s.rate_hz(m.rate_hz);
  s.measured_rate_hz(m.measured_rate_hz);
  s.frames_sent(m.frames_sent);
  s.frames_dropped(m.frames_dropped);
  s.write_errors(m.write_errors);
  s.holds(m.holds);
  s.parks(m.parks);
  s.last_hold_reason(m.last_hold_reason);
  s.last_error(m.last_error);
  s.link_up(m.link_up);
  s.values(m.values);
  s.latency_p50_us(m.latency_p50_us);
  s.latency_p99_us(m.latency_p99_us);
  return s;
}

W::DriveStatus convert(const ::otolith::DriveStatus& s) {
  W::DriveStatus m;
  m.sequence_number = s.sequence_number();
  m.stamp_ns = s.stamp_ns();
  m.protocol = s.protocol();
  m.port = s.port();
  m.state = s.state();
  m.rate_hz = s.rate_hz();
  m.measured_rate_hz = s.measured_rate_hz();
  m.frames_sent = s.frames_sent();
  m.frames_dropped = s.frames_dropped();
  m.write_errors = s.write_errors();
  m.holds = s.holds();
  m.parks = s.parks();
  m.last_hold_reason = s.last_hold_reason();
  m.last_error = s.last_error();
  m.link_up = s.link_up();
  m.values = s.values();
  m.latency_p50_us = s.latency_p50_us();
  m.latency_p99_us = s.latency_p99_us();
  return m;
}

::otolith::PreviewSample convert(const W::PreviewSample& m) {
  ::otolith::PreviewSample s;
  s.dt_s(m.dt_s);
  motion_to_idl(m, s);
  return s;
}

W::PreviewSample convert(const ::otolith::PreviewSample& s) {
  W::PreviewSample m;
  m.dt_s = s.dt_s();
  motion_from_idl(s, m);
  return m;
}

::otolith::VehiclePreview convert(const W::VehiclePreview& m) {
  ::otolith::VehiclePreview p;
  p.sequence_number(m.sequence_number);
  p.stamp_ns(m.stamp_ns);
  p.state_sequence_number(m.state_sequence_number);
  p.count(m.count);
  for (std::size_t i = 0; i < m.samples.size(); ++i) p.samples()[i] = convert(m.samples[i]);
  return p;
}

W::VehiclePreview convert(const ::otolith::VehiclePreview& p) {
  W::VehiclePreview m;
  m.sequence_number = p.sequence_number();
  m.stamp_ns = p.stamp_ns();
  m.state_sequence_number = p.state_sequence_number();
  m.count = p.count();
  for (std::size_t i = 0; i < m.samples.size(); ++i) m.samples[i] = convert(p.samples()[i]);
  return m;
}

::otolith::DriverInput convert(const W::DriverInput& m) {
  ::otolith::DriverInput d;
  d.sequence_number(m.sequence_number);
  d.stamp_ns(m.stamp_ns);
  d.throttle(m.throttle);
  d.brake(m.brake);
  d.steering_wheel_angle(m.steering_wheel_angle);
  d.steering_wheel_rate(m.steering_wheel_rate);
  return d;
}

W::DriverInput convert(const ::otolith::DriverInput& d) {
  W::DriverInput m;
  m.sequence_number = d.sequence_number();
  m.stamp_ns = d.stamp_ns();
  m.throttle = d.throttle();
  m.brake = d.brake();
  m.steering_wheel_angle = d.steering_wheel_angle();
  m.steering_wheel_rate = d.steering_wheel_rate();
  return m;
}

// The IDL type of each wire struct, and its type support.
template <typename Plain>
struct Idl;
template <>
struct Idl<W::VehicleState> {
  using Type = ::otolith::VehicleState;
  using PubSub = ::otolith::VehicleStatePubSubType;
};
template <>
struct Idl<W::PlatformCommand> {
  using Type = ::otolith::PlatformCommand;
  using PubSub = ::otolith::PlatformCommandPubSubType;
};
template <>
struct Idl<W::CueingStatus> {
  using Type = ::otolith::CueingStatus;
  using PubSub = ::otolith::CueingStatusPubSubType;
};
template <>
struct Idl<W::ActuatorCommand> {
  using Type = ::otolith::ActuatorCommand;
  using PubSub = ::otolith::ActuatorCommandPubSubType;
};
template <>
struct Idl<W::DriveStatus> {
  using Type = ::otolith::DriveStatus;
  using PubSub = ::otolith::DriveStatusPubSubType;
};
template <>
struct Idl<W::VehiclePreview> {
  using Type = ::otolith::VehiclePreview;
  using PubSub = ::otolith::VehiclePreviewPubSubType;
};
template <>
struct Idl<W::DriverInput> {
  using Type = ::otolith::DriverInput;
  using PubSub = ::otolith::DriverInputPubSubType;
};

// Takes every sample and hands it, converted, to a callback.
template <typename Plain>
class Listener : public dds::DataReaderListener {
 public:
  explicit Listener(std::function<void(const Plain&, PublicationId)> on_sample) : on_sample_(std::move(on_sample)) {}
  void on_data_available(dds::DataReader* reader) override {
    typename Idl<Plain>::Type sample;
    dds::SampleInfo info;
    while (reader->take_next_sample(&sample, &info) == ReturnCode_t::RETCODE_OK) {
      if (info.valid_data) on_sample_(convert(sample), publication_id(info.publication_handle));
    }
  }

 private:
  std::function<void(const Plain&, PublicationId)> on_sample_;
};

// A callback that does not ask which publication a sample came from.
template <typename Plain>
std::function<void(const Plain&, PublicationId)> from_any_publication(std::function<void(const Plain&)> on_sample) {
  return [f = std::move(on_sample)](const Plain& m, PublicationId) { f(m); };
}

// Converts and writes; false when the topic was not advertised.
template <typename Plain>
bool write_on(dds::DataWriter* writer, const Plain& message) {
  if (writer == nullptr) return false;
  auto sample = convert(message);
  return writer->write(&sample);
}

std::mutex factory_mutex;  // profile loading is process-wide
}  // namespace

struct WireParticipant::Impl : FastDdsEntities {
  dds::DataWriter* vehicle_writer = nullptr;
  dds::DataWriter* command_writer = nullptr;
  dds::DataWriter* status_writer = nullptr;
  dds::DataWriter* actuator_writer = nullptr;
  dds::DataWriter* drive_status_writer = nullptr;
  dds::DataWriter* preview_writer = nullptr;
  dds::DataWriter* driver_writer = nullptr;
  dds::DataReader* vehicle_reader = nullptr;

  template <typename Plain>
  dds::DataWriter* advertise(const std::string& topic) {
    return writer<typename Idl<Plain>::PubSub>(topic, dds::DATAWRITER_QOS_DEFAULT);
  }

  template <typename Plain>
  dds::DataReader* subscribe(const std::string& topic, std::function<void(const Plain&, PublicationId)> on_sample) {
    // Default QoS (best effort, volatile: compatible with any writer) but a deeper history than
    // KEEP_LAST 1, so that every sample of a burst reaches the input gate: with depth 1 a valid
    // sample followed at once by an invalid one would be overwritten, and the valid one lost.
    dds::DataReaderQos qos = dds::DATAREADER_QOS_DEFAULT;
    qos.history().kind = dds::KEEP_LAST_HISTORY_QOS;
    qos.history().depth = 64;
    return reader<typename Idl<Plain>::PubSub>(topic, qos, std::make_unique<Listener<Plain>>(std::move(on_sample)));
  }
};

WireParticipant::WireParticipant(const WireSettings& settings) : impl_(std::make_unique<Impl>()) {
  auto* factory = dds::DomainParticipantFactory::get_instance();
  {
    std::lock_guard<std::mutex> lock(factory_mutex);
    if (!settings.profile_file.empty() &&
        factory->load_XML_profiles_file(settings.profile_file) != ReturnCode_t::RETCODE_OK)
      throw std::runtime_error("DDS: cannot load profile file " + settings.profile_file);
    if (!settings.profile.empty()) {
      impl_->participant =
          factory->create_participant_with_profile(static_cast<dds::DomainId_t>(settings.domain), settings.profile);
    } else {
      dds::DomainParticipantQos qos = dds::PARTICIPANT_QOS_DEFAULT;
      qos.name(settings.participant_name);
      impl_->participant = factory->create_participant(static_cast<dds::DomainId_t>(settings.domain), qos);
    }
  }
  if (impl_->participant == nullptr)
    throw std::runtime_error("DDS: cannot create a participant on domain " + std::to_string(settings.domain) +
                             (settings.profile.empty() ? "" : " with profile " + settings.profile));
  impl_->publisher = impl_->participant->create_publisher(dds::PUBLISHER_QOS_DEFAULT);
  impl_->subscriber = impl_->participant->create_subscriber(dds::SUBSCRIBER_QOS_DEFAULT);
  if (impl_->publisher == nullptr || impl_->subscriber == nullptr)
    throw std::runtime_error("DDS: cannot create publisher/subscriber");
}

WireParticipant::~WireParticipant() {
  if (impl_->participant == nullptr) return;
  impl_->participant->delete_contained_entities();
  dds::DomainParticipantFactory::get_instance()->delete_participant(impl_->participant);
}

void WireParticipant::subscribe_vehicle_state(const std::string& topic,
                                              std::function<void(const W::VehicleState&, PublicationId)> on_sample) {
  impl_->vehicle_reader = impl_->subscribe(topic, std::move(on_sample));
}
void WireParticipant::subscribe_platform_command(const std::string& topic,
                                                 std::function<void(const W::PlatformCommand&)> on_sample) {
  impl_->subscribe(topic, from_any_publication(std::move(on_sample)));
}
void WireParticipant::subscribe_cueing_status(const std::string& topic,
                                              std::function<void(const W::CueingStatus&)> on_sample) {
  impl_->subscribe(topic, from_any_publication(std::move(on_sample)));
}
void WireParticipant::subscribe_actuator_command(const std::string& topic,
                                                 std::function<void(const W::ActuatorCommand&)> on_sample) {
  impl_->subscribe(topic, from_any_publication(std::move(on_sample)));
}
void WireParticipant::subscribe_drive_status(const std::string& topic,
                                             std::function<void(const W::DriveStatus&)> on_sample) {
  impl_->subscribe(topic, from_any_publication(std::move(on_sample)));
}
void WireParticipant::subscribe_vehicle_preview(
    const std::string& topic, std::function<void(const W::VehiclePreview&, PublicationId)> on_sample) {
  impl_->subscribe(topic, std::move(on_sample));
}
void WireParticipant::subscribe_driver_input(const std::string& topic,
                                             std::function<void(const W::DriverInput&, PublicationId)> on_sample) {
  impl_->subscribe(topic, std::move(on_sample));
}

void WireParticipant::advertise_vehicle_state(const std::string& topic) {
  impl_->vehicle_writer = impl_->advertise<W::VehicleState>(topic);
}
void WireParticipant::advertise_platform_command(const std::string& topic) {
  impl_->command_writer = impl_->advertise<W::PlatformCommand>(topic);
}
void WireParticipant::advertise_cueing_status(const std::string& topic) {
  impl_->status_writer = impl_->advertise<W::CueingStatus>(topic);
}
void WireParticipant::advertise_actuator_command(const std::string& topic) {
  impl_->actuator_writer = impl_->advertise<W::ActuatorCommand>(topic);
}
void WireParticipant::advertise_drive_status(const std::string& topic) {
  impl_->drive_status_writer = impl_->advertise<W::DriveStatus>(topic);
}
void WireParticipant::advertise_vehicle_preview(const std::string& topic) {
  impl_->preview_writer = impl_->advertise<W::VehiclePreview>(topic);
}
void WireParticipant::advertise_driver_input(const std::string& topic) {
  impl_->driver_writer = impl_->advertise<W::DriverInput>(topic);
}
bool WireParticipant::actuator_command_advertised() const {
  return impl_->actuator_writer != nullptr;
}

bool WireParticipant::write(const W::VehicleState& message) {
  return write_on(impl_->vehicle_writer, message);
}
bool WireParticipant::write(const W::PlatformCommand& message) {
  return write_on(impl_->command_writer, message);
}
bool WireParticipant::write(const W::ActuatorCommand& message) {
  return write_on(impl_->actuator_writer, message);
}
bool WireParticipant::write(const W::CueingStatus& message) {
  return write_on(impl_->status_writer, message);
}
bool WireParticipant::write(const W::DriveStatus& message) {
  return write_on(impl_->drive_status_writer, message);
}
bool WireParticipant::write(const W::VehiclePreview& message) {
  return write_on(impl_->preview_writer, message);
}
bool WireParticipant::write(const W::DriverInput& message) {
  return write_on(impl_->driver_writer, message);
}

int WireParticipant::platform_command_subscribers() const {
  return matched_subscribers(impl_->command_writer);
}
int WireParticipant::vehicle_state_subscribers() const {
  return matched_subscribers(impl_->vehicle_writer);
}
int WireParticipant::vehicle_state_publishers() const {
  return matched_publishers(impl_->vehicle_reader);
}
dds::DomainParticipant* WireParticipant::native_participant() const {
  return impl_->participant;
}

}  // namespace otolith_wire

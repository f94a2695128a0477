#include "server/dds/ros2_wire.hpp"

#include <fastdds/dds/subscriber/SampleInfo.hpp>

#include <stdexcept>
#include <vector>

#include "geometry_msgsPubSubTypes.h"
#include "nav_msgsPubSubTypes.h"
#include "sensor_msgsPubSubTypes.h"
#include "server/dds/fastdds_entities.hpp"

namespace otolith_wire {
namespace dds = eprosima::fastdds::dds;
namespace gm = geometry_msgs::msg::dds_;
namespace {

std::array<double, 3> from_idl(const gm::Vector3_& v) {
  return {v.x(), v.y(), v.z()};
}

RosImu convert(const sensor_msgs::msg::dds_::Imu_& m) {
  RosImu r;
  r.stamp_sec = m.header().stamp().sec();
  r.stamp_nanosec = m.header().stamp().nanosec();
  r.orientation = {m.orientation().x(), m.orientation().y(), m.orientation().z(), m.orientation().w()};
  r.orientation_covariance0 = m.orientation_covariance()[0];
  r.angular_velocity = from_idl(m.angular_velocity());
  r.angular_velocity_covariance0 = m.angular_velocity_covariance()[0];
  r.linear_acceleration = from_idl(m.linear_acceleration());
  r.linear_acceleration_covariance0 = m.linear_acceleration_covariance()[0];
  return r;
}

RosOdometry convert(const nav_msgs::msg::dds_::Odometry_& m) {
  RosOdometry r;
  r.stamp_sec = m.header().stamp().sec();
  r.stamp_nanosec = m.header().stamp().nanosec();
  r.linear = from_idl(m.twist().twist().linear());
  r.angular = from_idl(m.twist().twist().angular());
  return r;
}

template <typename Idl, typename Plain>
class Listener : public dds::DataReaderListener {
 public:
  explicit Listener(std::function<void(const Plain&, const RosSampleOrigin&)> on_sample)
      : on_sample_(std::move(on_sample)) {}
  void on_data_available(dds::DataReader* reader) override {
    dds::SampleInfo info;
    while (reader->take_next_sample(&sample_, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      RosSampleOrigin origin;
      origin.publication = publication_id(info.publication_handle);
      origin.writer_sequence = info.sample_identity.sequence_number().to64long();
      on_sample_(convert(sample_), origin);
    }
  }

 private:
  Idl sample_;  // reused: its strings keep their capacity
  std::function<void(const Plain&, const RosSampleOrigin&)> on_sample_;
};

gm::Vector3_ vector3(const std::array<double, 3>& v) {
  gm::Vector3_ out;
  out.x(v[0]);
  out.y(v[1]);
  out.z(v[2]);
  return out;
}

builtin_interfaces::msg::dds_::Time_ stamp(const RosPlatformOutput& o) {
  builtin_interfaces::msg::dds_::Time_ t;
  t.sec(o.stamp_sec);
  t.nanosec(o.stamp_nanosec);
  return t;
}
}  // namespace

struct Ros2Wire::Impl : FastDdsEntities {
  dds::DataReader* imu_reader = nullptr;
  dds::DataWriter* pose_writer = nullptr;
  dds::DataWriter* twist_writer = nullptr;
  dds::DataWriter* joint_writer = nullptr;
  RosOutputTopics output_topics;
  geometry_msgs::msg::dds_::PoseStamped_ pose;
  geometry_msgs::msg::dds_::TwistStamped_ twist;
  sensor_msgs::msg::dds_::JointState_ joints;

  // ROS 2's default QoS profile (rmw_qos_profile_default): reliable, volatile, keep last 10.
  template <typename PubSubType>
  dds::DataWriter* advertise(const std::string& topic) {
    dds::DataWriterQos qos = dds::DATAWRITER_QOS_DEFAULT;
    qos.reliability().kind = dds::RELIABLE_RELIABILITY_QOS;
    qos.durability().kind = dds::VOLATILE_DURABILITY_QOS;
    qos.history().kind = dds::KEEP_LAST_HISTORY_QOS;
    qos.history().depth = 10;
    return writer<PubSubType>(topic, qos);
  }

  // Best effort and volatile: the least a reader can ask, so it matches a ROS 2 publisher with
  // sensor-data QoS (best effort, keep last 5) and one with the default (reliable, keep last 10),
  // volatile or transient-local. History 64 as for VehicleState: every sample of a burst reaches
  // the input gate.
  template <typename PubSubType, typename Idl, typename Plain>
  dds::DataReader* subscribe(const std::string& topic,
                             std::function<void(const Plain&, const RosSampleOrigin&)> on_sample) {
    dds::DataReaderQos qos = dds::DATAREADER_QOS_DEFAULT;
    qos.reliability().kind = dds::BEST_EFFORT_RELIABILITY_QOS;
    qos.durability().kind = dds::VOLATILE_DURABILITY_QOS;
    qos.history().kind = dds::KEEP_LAST_HISTORY_QOS;
    qos.history().depth = 64;
    return reader<PubSubType>(topic, qos, std::make_unique<Listener<Idl, Plain>>(std::move(on_sample)));
  }
};

Ros2Wire::Ros2Wire(WireParticipant& participant) : impl_(std::make_unique<Impl>()) {
  impl_->participant = participant.native_participant();
  if (impl_->participant == nullptr) throw std::runtime_error("DDS: no participant for the ROS 2 topics");
  impl_->publisher = impl_->participant->create_publisher(dds::PUBLISHER_QOS_DEFAULT);
  impl_->subscriber = impl_->participant->create_subscriber(dds::SUBSCRIBER_QOS_DEFAULT);
  if (impl_->publisher == nullptr || impl_->subscriber == nullptr)
    throw std::runtime_error("DDS: cannot create the ROS 2 publisher/subscriber");
}

Ros2Wire::~Ros2Wire() {
  // Readers first (no callback after this), then writers, then the topics; the participant is the
  // WireParticipant's and outlives this.
  impl_->subscriber->delete_contained_entities();
  impl_->participant->delete_subscriber(impl_->subscriber);
  impl_->publisher->delete_contained_entities();
  impl_->participant->delete_publisher(impl_->publisher);
  for (auto* t : impl_->topics) impl_->participant->delete_topic(t);
}

void Ros2Wire::subscribe_imu(const std::string& topic,
                             std::function<void(const RosImu&, const RosSampleOrigin&)> on_sample) {
  impl_->imu_reader = impl_->subscribe<sensor_msgs::msg::dds_::Imu_PubSubType, sensor_msgs::msg::dds_::Imu_>(
      topic, std::move(on_sample));
}

void Ros2Wire::subscribe_odometry(const std::string& topic,
                                  std::function<void(const RosOdometry&, const RosSampleOrigin&)> on_sample) {
  impl_->subscribe<nav_msgs::msg::dds_::Odometry_PubSubType, nav_msgs::msg::dds_::Odometry_>(topic,
                                                                                             std::move(on_sample));
}

void Ros2Wire::advertise_outputs(const RosOutputTopics& topics) {
  impl_->output_topics = topics;
  if (!topics.pose.empty()) impl_->pose_writer = impl_->advertise<gm::PoseStamped_PubSubType>(topics.pose);
  if (!topics.twist.empty()) impl_->twist_writer = impl_->advertise<gm::TwistStamped_PubSubType>(topics.twist);
  if (!topics.joint_state.empty())
    impl_->joint_writer = impl_->advertise<sensor_msgs::msg::dds_::JointState_PubSubType>(topics.joint_state);
  impl_->pose.header().frame_id(topics.frame_id);
  impl_->twist.header().frame_id(topics.frame_id);
  impl_->joints.header().frame_id(topics.frame_id);
  impl_->joints.name(std::vector<std::string>(topics.joint_names.begin(), topics.joint_names.end()));
  impl_->joints.position(std::vector<double>(6, 0.0));
  impl_->joints.velocity(std::vector<double>(6, 0.0));
}

bool Ros2Wire::outputs_advertised() const {
  return impl_->pose_writer != nullptr || impl_->twist_writer != nullptr || impl_->joint_writer != nullptr;
}

bool Ros2Wire::write(const RosPlatformOutput& o) {
  bool ok = true;
  if (impl_->pose_writer != nullptr) {
    auto& m = impl_->pose;
    m.header().stamp(stamp(o));
    m.pose().position().x(o.position[0]);
    m.pose().position().y(o.position[1]);
    m.pose().position().z(o.position[2]);
    m.pose().orientation().x(o.orientation[0]);
    m.pose().orientation().y(o.orientation[1]);
    m.pose().orientation().z(o.orientation[2]);
    m.pose().orientation().w(o.orientation[3]);
    ok = impl_->pose_writer->write(&m) && ok;
  }
  if (impl_->twist_writer != nullptr) {
    auto& m = impl_->twist;
    m.header().stamp(stamp(o));
    m.twist().linear(vector3(o.linear_velocity));
    m.twist().angular(vector3(o.angular_velocity));
    ok = impl_->twist_writer->write(&m) && ok;
  }
  if (impl_->joint_writer != nullptr) {
    auto& m = impl_->joints;
    m.header().stamp(stamp(o));
    for (std::size_t i = 0; i < 6; ++i) {
      m.position()[i] = o.leg_length[i];
      m.velocity()[i] = o.leg_velocity[i];
    }
    ok = impl_->joint_writer->write(&m) && ok;
  }
  return ok;
}

int Ros2Wire::imu_publishers() const {
  return matched_publishers(impl_->imu_reader);
}

}  // namespace otolith_wire

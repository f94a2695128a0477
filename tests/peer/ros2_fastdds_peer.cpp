// ros2_fastdds_peer: a ROS 2 node's view of the wire, without ROS: Fast DDS with ROS 2's type
// names (idl/ros2/, compiled by fastddsgen), topic prefix "rt/" and QoS. Test peer for the server's
// dds.input: ros2_imu and dds.ros2.publish (tests/integration/ros2_test.cpp).
//
//   ros2_fastdds_peer --domain N --manoeuvre rest|accelerate|brake|turn-right --duration S
//       [--rest S] [--rate HZ] [--qos default|sensor] [--imu-topic rt/imu]
//       [--odometry-topic rt/odom] [--record-outputs FILE.csv] [--bad-every K]
//
// Publishes sensor_msgs/msg/Imu (and with --odometry-topic nav_msgs/msg/Odometry at half the rate)
// of tests/peer/ros2_manoeuvre.h; header.stamp is CLOCK_REALTIME like a ROS node's clock. QoS:
// `default` is ROS 2's default profile (reliable, volatile, keep last 10), `sensor` its sensor-data
// profile (best effort, volatile, keep last 5). Waits up to 10 s for the server's reader, then
// prints "start_stamp_ns=N" on stderr (the stamp of t = 0). --bad-every K: every K-th Imu sample
// carries a NaN linear_acceleration.x. --record-outputs: also subscribes to
// rt/otolith/platform/{pose,twist,joint_states} and writes every sample received as CSV rows
//   pose,stamp_ns,px,py,pz,qx,qy,qz,qw,frame_id
//   twist,stamp_ns,lx,ly,lz,ax,ay,az,frame_id
//   joints,stamp_ns,name1..name6,p1..p6,v1..v6,efforts
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include <time.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <mutex>
#include <string>
#include <thread>

#include "geometry_msgsPubSubTypes.h"
#include "nav_msgsPubSubTypes.h"
#include "ros2_manoeuvre.h"
#include "sensor_msgsPubSubTypes.h"

namespace fdds = eprosima::fastdds::dds;
namespace gm = geometry_msgs::msg::dds_;

namespace {
std::int64_t realtime_ns() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

builtin_interfaces::msg::dds_::Time_ ros_time(std::int64_t ns) {
  builtin_interfaces::msg::dds_::Time_ t;
  t.sec(static_cast<std::int32_t>(ns / 1'000'000'000));
  t.nanosec(static_cast<std::uint32_t>(ns % 1'000'000'000));
  return t;
}
std::int64_t ns_of(const builtin_interfaces::msg::dds_::Time_& t) {
  return static_cast<std::int64_t>(t.sec()) * 1'000'000'000 + t.nanosec();
}

gm::Vector3_ v3(const double* v) {
  gm::Vector3_ o;
  o.x(v[0]);
  o.y(v[1]);
  o.z(v[2]);
  return o;
}

[[noreturn]] void usage(const char* why) {
  std::fprintf(stderr, "ros2_fastdds_peer: %s\n", why);
  std::exit(2);
}

class Recorder : public fdds::DataReaderListener {
 public:
  Recorder(std::ofstream& out, std::mutex& mutex, int kind) : out_(out), mutex_(mutex), kind_(kind) {}
  void on_data_available(fdds::DataReader* reader) override {
    fdds::SampleInfo info;
    std::lock_guard<std::mutex> lock(mutex_);
    char line[2048];
    if (kind_ == 0) {
      gm::PoseStamped_ m;
      while (reader->take_next_sample(&m, &info) == ReturnCode_t::RETCODE_OK) {
        if (!info.valid_data) continue;
        const auto& p = m.pose();
        std::snprintf(line, sizeof line, "pose,%lld,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%s\n",
                      static_cast<long long>(ns_of(m.header().stamp())), p.position().x(), p.position().y(),
                      p.position().z(), p.orientation().x(), p.orientation().y(), p.orientation().z(),
                      p.orientation().w(), m.header().frame_id().c_str());
        out_ << line;
      }
    } else if (kind_ == 1) {
      gm::TwistStamped_ m;
      while (reader->take_next_sample(&m, &info) == ReturnCode_t::RETCODE_OK) {
        if (!info.valid_data) continue;
        const auto& t = m.twist();
        std::snprintf(line, sizeof line, "twist,%lld,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%s\n",
                      static_cast<long long>(ns_of(m.header().stamp())), t.linear().x(), t.linear().y(), t.linear().z(),
                      t.angular().x(), t.angular().y(), t.angular().z(), m.header().frame_id().c_str());
        out_ << line;
      }
    } else {
      sensor_msgs::msg::dds_::JointState_ m;
      while (reader->take_next_sample(&m, &info) == ReturnCode_t::RETCODE_OK) {
        if (!info.valid_data) continue;
        std::string row = "joints," + std::to_string(ns_of(m.header().stamp()));
        if (m.name().size() != 6 || m.position().size() != 6 || m.velocity().size() != 6) {
          out_ << row << ",malformed\n";
          continue;
        }
        for (const auto& n : m.name()) row += "," + n;
        for (double v : m.position()) row += "," + std::to_string(v);
        for (double v : m.velocity()) row += "," + std::to_string(v);
        row += "," + std::to_string(m.effort().size());
        out_ << row << '\n';
      }
    }
  }

 private:
  std::ofstream& out_;
  std::mutex& mutex_;
  int kind_;
};
}  // namespace

int main(int argc, char** argv) {
  int domain = -1;
  double duration_s = 0, rest_s = 2.0, rate_hz = 200.0;
  std::string qos_name = "default", imu_topic = "rt/imu", odometry_topic, record;
  long bad_every = 0;
  ros2_manoeuvre manoeuvre = ROS2_REST;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (i + 1 >= argc) usage(("missing value after " + a).c_str());
    const char* v = argv[++i];
    if (a == "--domain")
      domain = std::atoi(v);
    else if (a == "--duration")
      duration_s = std::atof(v);
    else if (a == "--rest")
      rest_s = std::atof(v);
    else if (a == "--rate")
      rate_hz = std::atof(v);
    else if (a == "--qos")
      qos_name = v;
    else if (a == "--imu-topic")
      imu_topic = v;
    else if (a == "--odometry-topic")
      odometry_topic = v;
    else if (a == "--record-outputs")
      record = v;
    else if (a == "--bad-every")
      bad_every = std::atol(v);
    else if (a == "--manoeuvre") {
      if (!ros2_manoeuvre_parse(v, &manoeuvre)) usage("unknown manoeuvre");
    } else
      usage(("unknown option " + a).c_str());
  }
  if (domain < 0 || duration_s <= 0 || rate_hz <= 0 || (qos_name != "default" && qos_name != "sensor"))
    usage("need --domain N --duration S (and --qos default|sensor)");

  auto* factory = fdds::DomainParticipantFactory::get_instance();
  const char* profiles = std::getenv("OTOLITH_LOOPBACK_PROFILE");
  fdds::DomainParticipant* participant = nullptr;
  if (profiles != nullptr && factory->load_XML_profiles_file(profiles) == ReturnCode_t::RETCODE_OK)
    participant = factory->create_participant_with_profile(domain, "otolith_loopback");
  else
    participant = factory->create_participant(domain, fdds::PARTICIPANT_QOS_DEFAULT);
  if (participant == nullptr) usage("cannot create a participant");
  fdds::TypeSupport imu_type(new sensor_msgs::msg::dds_::Imu_PubSubType());
  fdds::TypeSupport odometry_type(new nav_msgs::msg::dds_::Odometry_PubSubType());
  imu_type.register_type(participant);
  odometry_type.register_type(participant);
  fdds::Publisher* publisher = participant->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
  fdds::Subscriber* subscriber = participant->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);

  fdds::DataWriterQos qos = fdds::DATAWRITER_QOS_DEFAULT;
  qos.durability().kind = fdds::VOLATILE_DURABILITY_QOS;
  qos.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
  if (qos_name == "sensor") {
    qos.reliability().kind = fdds::BEST_EFFORT_RELIABILITY_QOS;
    qos.history().depth = 5;
  } else {
    qos.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
    qos.history().depth = 10;
  }
  fdds::Topic* imu_t = participant->create_topic(imu_topic, imu_type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  fdds::DataWriter* imu_writer = publisher->create_datawriter(imu_t, qos);
  fdds::DataWriter* odometry_writer = nullptr;
  if (!odometry_topic.empty()) {
    fdds::Topic* t = participant->create_topic(odometry_topic, odometry_type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
    odometry_writer = publisher->create_datawriter(t, qos);
  }
  if (imu_writer == nullptr || (!odometry_topic.empty() && odometry_writer == nullptr)) usage("cannot create writers");

  std::ofstream out;
  std::mutex out_mutex;
  std::vector<std::unique_ptr<Recorder>> recorders;
  if (!record.empty()) {
    out.open(record);
    fdds::TypeSupport pose_type(new gm::PoseStamped_PubSubType());
    fdds::TypeSupport twist_type(new gm::TwistStamped_PubSubType());
    fdds::TypeSupport joint_type(new sensor_msgs::msg::dds_::JointState_PubSubType());
    pose_type.register_type(participant);
    twist_type.register_type(participant);
    joint_type.register_type(participant);
    const std::pair<const char*, std::string> outputs[] = {
        {"rt/otolith/platform/pose", pose_type.get_type_name()},
        {"rt/otolith/platform/twist", twist_type.get_type_name()},
        {"rt/otolith/platform/joint_states", joint_type.get_type_name()}};
    fdds::DataReaderQos rq = fdds::DATAREADER_QOS_DEFAULT;  // reliable, as `ros2 topic echo` asks by default
    rq.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
    rq.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
    rq.history().depth = 100;
    for (int k = 0; k < 3; ++k) {
      fdds::Topic* t = participant->create_topic(outputs[k].first, outputs[k].second, fdds::TOPIC_QOS_DEFAULT);
      recorders.push_back(std::make_unique<Recorder>(out, out_mutex, k));
      if (subscriber->create_datareader(t, rq, recorders.back().get()) == nullptr) usage("cannot create readers");
    }
  }

  // Wait for the server's Imu reader.
  for (int i = 0; i < 1000; ++i) {
    fdds::PublicationMatchedStatus st;
    imu_writer->get_publication_matched_status(st);
    if (st.current_count > 0) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  const std::int64_t start = realtime_ns();
  std::fprintf(stderr, "start_stamp_ns=%lld\n", static_cast<long long>(start));
  const auto period = std::chrono::duration<double>(1.0 / rate_hz);
  const auto t0 = std::chrono::steady_clock::now();
  sensor_msgs::msg::dds_::Imu_ imu;
  imu.header().frame_id("imu_link");
  nav_msgs::msg::dds_::Odometry_ odometry;
  odometry.header().frame_id("odom");
  odometry.child_frame_id("base_link");
  long k = 0;
  for (;; ++k) {
    const auto when =
        t0 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(period * static_cast<double>(k));
    std::this_thread::sleep_until(when);
    const double t = static_cast<double>(k) / rate_hz;
    if (t > duration_s) break;
    ros2_motion m;
    ros2_motion_at(manoeuvre, t, rest_s, &m);
    const std::int64_t stamp = start + static_cast<std::int64_t>(std::llround(t * 1e9));
    imu.header().stamp(ros_time(stamp));
    imu.orientation().x(m.q[0]);
    imu.orientation().y(m.q[1]);
    imu.orientation().z(m.q[2]);
    imu.orientation().w(m.q[3]);
    imu.angular_velocity(v3(m.w));
    imu.linear_acceleration(v3(m.a));
    if (bad_every > 0 && (k + 1) % bad_every == 0)
      imu.linear_acceleration().x(std::numeric_limits<double>::quiet_NaN());
    imu_writer->write(&imu);
    if (odometry_writer != nullptr && k % 2 == 0) {
      odometry.header().stamp(ros_time(stamp));
      odometry.twist().twist().linear(v3(m.v));
      odometry.twist().twist().angular(v3(m.w));
      odometry_writer->write(&odometry);
    }
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // the last outputs
  participant->delete_contained_entities();
  factory->delete_participant(participant);
  std::fprintf(stderr, "published=%ld\n", k);
  return 0;
}

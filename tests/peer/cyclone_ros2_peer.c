/* cyclone_ros2_peer: a ROS 2 IMU driver's view of the wire on a second DDS vendor (Cyclone DDS,
 * the other ROS 2 middleware), without ROS: the C types come from idl/ros2/ through Cyclone's own
 * idlc (-x final, as rmw_cyclonedds puts ROS messages on the wire), the type names are ROS 2's
 * (sensor_msgs::msg::dds_::Imu_), the topic "rt/imu", the QoS ROS 2's sensor-data profile (best
 * effort, volatile, keep last 5) or with --qos default its default profile (reliable, keep last 10).
 *
 *   cyclone_ros2_peer --domain N --manoeuvre rest|accelerate|brake|turn-right --duration S
 *                     [--rest S] [--rate HZ] [--qos sensor|default] [--imu-topic rt/imu]
 *
 * Publishes the manoeuvre of tests/peer/ros2_manoeuvre.h (REP-103) with header.stamp on
 * CLOCK_REALTIME, after waiting up to 10 s for a matched reader; prints "start_stamp_ns=N" (the
 * stamp of t = 0) on stderr. Networking as cyclone_peer.c: CYCLONEDDS_URI, else loopback only.
 */
#define _POSIX_C_SOURCE 200809L

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "cyclone_loopback.h"
#include "dds/dds.h"
#include "sensor_msgs.h"
#include "ros2_manoeuvre.h"

static int64_t clock_ns(clockid_t id) {
  struct timespec ts;
  clock_gettime(id, &ts);
  return (int64_t)ts.tv_sec * 1000000000LL + ts.tv_nsec;
}

static void usage(const char *why) {
  fprintf(stderr, "cyclone_ros2_peer: %s\n", why);
  exit(2);
}

int main(int argc, char **argv) {
  long domain = -1;
  double duration_s = 0, rest_s = 2.0, rate_hz = 200.0;
  const char *qos_name = "sensor", *imu_topic = "rt/imu";
  enum ros2_manoeuvre manoeuvre = ROS2_REST;
  for (int i = 1; i < argc; i += 2) {
    if (i + 1 >= argc) usage("missing value");
    const char *a = argv[i], *v = argv[i + 1];
    if (strcmp(a, "--domain") == 0) domain = strtol(v, NULL, 10);
    else if (strcmp(a, "--duration") == 0) duration_s = strtod(v, NULL);
    else if (strcmp(a, "--rest") == 0) rest_s = strtod(v, NULL);
    else if (strcmp(a, "--rate") == 0) rate_hz = strtod(v, NULL);
    else if (strcmp(a, "--qos") == 0) qos_name = v;
    else if (strcmp(a, "--imu-topic") == 0) imu_topic = v;
    else if (strcmp(a, "--manoeuvre") == 0) {
      if (!ros2_manoeuvre_parse(v, &manoeuvre)) usage("unknown manoeuvre");
    } else usage("unknown option");
  }
  if (domain < 0 || duration_s <= 0 || rate_hz <= 0 ||
      (strcmp(qos_name, "sensor") != 0 && strcmp(qos_name, "default") != 0))
    usage("need --domain N --duration S (and --qos sensor|default)");

  const char *uri = getenv("CYCLONEDDS_URI");
  dds_entity_t domain_handle = 0;
  if (uri == NULL || uri[0] == '\0') domain_handle = dds_create_domain((dds_domainid_t)domain, loopback_config);
  (void)domain_handle;
  dds_entity_t participant = dds_create_participant((dds_domainid_t)domain, NULL, NULL);
  if (participant < 0) usage("cannot create a participant");
  dds_entity_t topic = dds_create_topic(participant, &sensor_msgs_msg_dds__Imu__desc, imu_topic, NULL, NULL);
  if (topic < 0) usage("cannot create the topic");
  dds_qos_t *qos = dds_create_qos();
  dds_qset_durability(qos, DDS_DURABILITY_VOLATILE);
  if (strcmp(qos_name, "sensor") == 0) {
    dds_qset_reliability(qos, DDS_RELIABILITY_BEST_EFFORT, 0);
    dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, 5);
  } else {
    dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, DDS_MSECS(100));
    dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, 10);
  }
  dds_entity_t writer = dds_create_writer(participant, topic, qos, NULL);
  dds_delete_qos(qos);
  if (writer < 0) usage("cannot create the writer");

  for (int i = 0; i < 1000; ++i) {
    dds_publication_matched_status_t st;
    if (dds_get_publication_matched_status(writer, &st) == DDS_RETCODE_OK && st.current_count > 0) break;
    dds_sleepfor(DDS_MSECS(10));
  }
  const int64_t start = clock_ns(CLOCK_REALTIME);
  fprintf(stderr, "start_stamp_ns=%lld\n", (long long)start);
  const int64_t t0 = clock_ns(CLOCK_MONOTONIC);
  sensor_msgs_msg_dds__Imu_ imu;
  memset(&imu, 0, sizeof imu);
  imu.header.frame_id = "imu_link";
  long k = 0;
  for (;; ++k) {
    const double t = (double)k / rate_hz;
    if (t > duration_s) break;
    const int64_t due = t0 + (int64_t)(t * 1e9);
    const int64_t now = clock_ns(CLOCK_MONOTONIC);
    if (due > now) dds_sleepfor(due - now);
    struct ros2_motion m;
    ros2_motion_at(manoeuvre, t, rest_s, &m);
    const int64_t stamp = start + (int64_t)(t * 1e9 + 0.5);
    imu.header.stamp.sec = (int32_t)(stamp / 1000000000LL);
    imu.header.stamp.nanosec = (uint32_t)(stamp % 1000000000LL);
    imu.orientation.x = m.q[0];
    imu.orientation.y = m.q[1];
    imu.orientation.z = m.q[2];
    imu.orientation.w = m.q[3];
    imu.angular_velocity.x = m.w[0];
    imu.angular_velocity.y = m.w[1];
    imu.angular_velocity.z = m.w[2];
    imu.linear_acceleration.x = m.a[0];
    imu.linear_acceleration.y = m.a[1];
    imu.linear_acceleration.z = m.a[2];
    if (dds_write(writer, &imu) != DDS_RETCODE_OK) fprintf(stderr, "write failed\n");
  }
  dds_sleepfor(DDS_MSECS(300));
  dds_delete(participant);
  fprintf(stderr, "published=%ld\n", k);
  return 0;
}

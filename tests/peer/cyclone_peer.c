/* cyclone_peer: a second-vendor DDS test peer for Otolith, written against Cyclone DDS (C API)
 * from the public contract only (docs/reference/dds.md, idl/otolith.idl). Default QoS everywhere.
 *
 *   cyclone_peer --domain N --duration S [--rate HZ] [--publish brake|idle|none]
 *                [--nan-every K] [--record FILE.csv] [--stop-publishing-after S]
 *                [--record-actuators FILE.csv] [--network loopback|stock]
 *
 * Publishes otolith::VehicleState on otolith/vehicle_state (with --publish), always subscribes to
 * otolith::PlatformCommand on otolith/platform_command, optionally records every command received
 * as CSV (and, with --record-actuators, every otolith::ActuatorCommand on otolith/actuator_command,
 * docs/reference/dds.md#actuatorcommand-out), runs for --duration seconds and prints one JSON line
 * with counts on stdout.
 *
 * Build (see tests/peer/README.md):
 *   idlc -x final -o BUILD idl/otolith.idl
 *   gcc -O2 -Wall -Wextra -o BUILD/cyclone_peer tests/peer/cyclone_peer.c BUILD/otolith.c \
 *       -IBUILD -lddsc
 *
 * Networking (--network loopback, the default): with CYCLONEDDS_URI set, Cyclone's configuration
 * comes from it (use tests/peer/cyclone-loopback.xml). Without it, the peer uses the same
 * loopback-only configuration, built in, so it never talks on anything but 127.0.0.1 unless told to.
 * --network stock: Cyclone's own defaults, as a ROS 2 node on rmw_cyclonedds without CYCLONEDDS_URI
 * (its choice of interface, multicast discovery); refused when CYCLONEDDS_URI is set. Only inside a
 * private network namespace (tests/integration/stock_peer_test.cpp).
 */
#define _POSIX_C_SOURCE 200809L

#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <signal.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "cyclone_loopback.h"
#include "dds/dds.h"
#include "otolith.h"

#define GRAVITY 9.80665
#define BRAKE_ONSET_S 2.0
#define BRAKE_DECELERATION 6.0
#define CRUISE_SPEED 20.0
#define TAKE_BATCH 32

enum manoeuvre { PUBLISH_NONE, PUBLISH_IDLE, PUBLISH_BRAKE };

struct options {
  long domain;
  double duration_s;
  double rate_hz;
  enum manoeuvre publish;
  long long nan_every; /* 0: never */
  const char *record;  /* NULL: don't record */
  const char *record_actuators; /* NULL: don't subscribe to ActuatorCommand */
  double stop_after_s; /* < 0: never stop before the end */
  bool stock_network;  /* --network stock: Cyclone's defaults, no configuration at all */
};

static volatile sig_atomic_t interrupted = 0;

static void on_signal(int sig)
{
  (void)sig;
  interrupted = 1;
}

static int64_t monotonic_ns(void)
{
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (int64_t)ts.tv_sec * 1000000000LL + ts.tv_nsec;
}

/* Non-negative seconds to nanoseconds, rounded (no libm needed: the build links only ddsc). */
static int64_t ns_of_s(double s)
{
  return (int64_t)(s * 1e9 + 0.5);
}

static void usage(FILE *f)
{
  fputs("usage: cyclone_peer --domain N --duration S [--rate HZ] [--publish brake|idle|none]"
        " [--nan-every K] [--record FILE.csv] [--stop-publishing-after S]"
        " [--record-actuators FILE.csv] [--network loopback|stock]\n", f);
}

static int bad_argument(const char *what, const char *value)
{
  if (value)
    fprintf(stderr, "cyclone_peer: %s: '%s'\n", what, value);
  else
    fprintf(stderr, "cyclone_peer: %s\n", what);
  return 2;
}

static bool parse_double(const char *s, double *out)
{
  char *end;
  errno = 0;
  double v = strtod(s, &end);
  if (errno != 0 || end == s || *end != '\0' || !isfinite(v))
    return false;
  *out = v;
  return true;
}

static bool parse_long(const char *s, long long *out)
{
  char *end;
  errno = 0;
  long long v = strtoll(s, &end, 10);
  if (errno != 0 || end == s || *end != '\0')
    return false;
  *out = v;
  return true;
}

/* Returns 0 on success, 2 (after printing one line on stderr) on bad arguments, -1 for --help. */
static int parse_options(int argc, char **argv, struct options *o)
{
  bool have_domain = false, have_duration = false;
  o->domain = 0;
  o->duration_s = 0.0;
  o->rate_hz = 200.0;
  o->publish = PUBLISH_NONE;
  o->nan_every = 0;
  o->record = NULL;
  o->record_actuators = NULL;
  o->stop_after_s = -1.0;
  o->stock_network = false;

  for (int i = 1; i < argc; i++) {
    const char *a = argv[i];
    if (strcmp(a, "--help") == 0 || strcmp(a, "-h") == 0)
      return -1;
    if (strncmp(a, "--", 2) != 0)
      return bad_argument("unexpected argument", a);
    if (i + 1 >= argc)
      return bad_argument("missing value for option", a);
    const char *v = argv[++i];
    if (strcmp(a, "--domain") == 0) {
      long long d;
      if (!parse_long(v, &d) || d < 0 || d > 232) /* DDSI port mapping allows 0..232 */
        return bad_argument("--domain must be an integer in 0..232", v);
      o->domain = (long)d;
      have_domain = true;
    } else if (strcmp(a, "--duration") == 0) {
      if (!parse_double(v, &o->duration_s) || o->duration_s <= 0.0 || o->duration_s > 86400.0)
        return bad_argument("--duration must be a number of seconds in (0, 86400]", v);
      have_duration = true;
    } else if (strcmp(a, "--rate") == 0) {
      if (!parse_double(v, &o->rate_hz) || o->rate_hz <= 0.0 || o->rate_hz > 10000.0)
        return bad_argument("--rate must be a frequency in (0, 10000] Hz", v);
    } else if (strcmp(a, "--publish") == 0) {
      if (strcmp(v, "brake") == 0)
        o->publish = PUBLISH_BRAKE;
      else if (strcmp(v, "idle") == 0)
        o->publish = PUBLISH_IDLE;
      else if (strcmp(v, "none") == 0)
        o->publish = PUBLISH_NONE;
      else
        return bad_argument("--publish must be brake, idle or none", v);
    } else if (strcmp(a, "--nan-every") == 0) {
      if (!parse_long(v, &o->nan_every) || o->nan_every < 1)
        return bad_argument("--nan-every must be a positive integer", v);
    } else if (strcmp(a, "--record-actuators") == 0) {
      if (v[0] == '\0')
        return bad_argument("--record-actuators needs a file name", NULL);
      o->record_actuators = v;
    } else if (strcmp(a, "--record") == 0) {
      if (v[0] == '\0')
        return bad_argument("--record needs a file name", NULL);
      o->record = v;
    } else if (strcmp(a, "--network") == 0) {
      if (strcmp(v, "loopback") == 0)
        o->stock_network = false;
      else if (strcmp(v, "stock") == 0)
        o->stock_network = true;
      else
        return bad_argument("--network must be loopback or stock", v);
    } else if (strcmp(a, "--stop-publishing-after") == 0) {
      if (!parse_double(v, &o->stop_after_s) || o->stop_after_s < 0.0)
        return bad_argument("--stop-publishing-after must be a non-negative number of seconds", v);
    } else {
      return bad_argument("unknown option", a);
    }
  }
  if (!have_domain)
    return bad_argument("--domain is required", NULL);
  if (!have_duration)
    return bad_argument("--duration is required", NULL);
  const char *uri = getenv("CYCLONEDDS_URI");
  if (o->stock_network && uri != NULL && uri[0] != '\0')
    return bad_argument("--network stock: CYCLONEDDS_URI is set (stock means no configuration)", uri);
  return 0;
}

/* The vehicle state of the manoeuvre at t seconds after the start of the run. */
static void make_state(enum manoeuvre m, double t, otolith_VehicleState *s)
{
  memset(s, 0, sizeof(*s));
  s->specific_force.z = -GRAVITY;
  if (m == PUBLISH_BRAKE) {
    if (t < BRAKE_ONSET_S) {
      s->velocity.x = CRUISE_SPEED;
    } else {
      double v = CRUISE_SPEED - BRAKE_DECELERATION * (t - BRAKE_ONSET_S);
      s->specific_force.x = -BRAKE_DECELERATION;
      s->velocity.x = v > 0.0 ? v : 0.0;
    }
  }
}

static void record_header(FILE *f)
{
  fputs("recv_ns,sequence_number,stamp_ns,source_stamp_ns,mode,x,y,z,roll,pitch,yaw,"
        "vx,vy,vz,droll,dpitch,dyaw,ax,ay,az,ddroll,ddpitch,ddyaw\n", f);
}

static void record_vec3(FILE *f, const otolith_Vec3 *v)
{
  fprintf(f, ",%.17g,%.17g,%.17g", v->x, v->y, v->z);
}

static void record_command(FILE *f, int64_t recv_ns, const otolith_PlatformCommand *c)
{
  fprintf(f, "%" PRId64 ",%" PRIu64 ",%" PRId64 ",%" PRId64 ",%d", recv_ns, c->sequence_number,
          c->stamp_ns, c->source_stamp_ns, (int)c->mode);
  record_vec3(f, &c->position);
  record_vec3(f, &c->euler);
  record_vec3(f, &c->velocity);
  record_vec3(f, &c->euler_rate);
  record_vec3(f, &c->acceleration);
  record_vec3(f, &c->euler_acceleration);
  fputc('\n', f);
}

static void record_actuator_command(FILE *f, int64_t recv_ns, const otolith_ActuatorCommand *c)
{
  fprintf(f, "%" PRId64 ",%" PRIu64 ",%" PRId64 ",%" PRId64 ",%d", recv_ns, c->sequence_number,
          c->stamp_ns, c->source_stamp_ns, (int)c->mode);
  for (int i = 0; i < 6; i++)
    fprintf(f, ",%.17g", c->length[i]);
  for (int i = 0; i < 6; i++)
    fprintf(f, ",%.17g", c->velocity[i]);
  for (int i = 0; i < 6; i++)
    fprintf(f, ",%.17g", c->acceleration[i]);
  fputc('\n', f);
}

/* A reader or (as_writer) a writer with default QoS on a new topic `name`; on failure, says which
 * call refused and returns its negative code. */
static dds_entity_t create_endpoint(dds_entity_t participant, const dds_topic_descriptor_t *desc, const char *name,
                                    bool as_writer)
{
  dds_entity_t topic = dds_create_topic(participant, desc, name, NULL, NULL);
  if (topic < 0) {
    fprintf(stderr, "cyclone_peer: dds_create_topic(%s): %s\n", name, dds_strretcode(topic));
    return topic;
  }
  dds_entity_t e = as_writer ? dds_create_writer(participant, topic, NULL, NULL)
                             : dds_create_reader(participant, topic, NULL, NULL);
  if (e < 0)
    fprintf(stderr, "cyclone_peer: %s(%s): %s\n", as_writer ? "dds_create_writer" : "dds_create_reader", name,
            dds_strretcode(e));
  return e;
}

int main(int argc, char **argv)
{
  struct options opt;
  int rc = parse_options(argc, argv, &opt);
  if (rc == -1) {
    usage(stdout);
    return 0;
  }
  if (rc != 0)
    return rc; /* one line on stderr already */

  FILE *rec = NULL;
  if (opt.record) {
    rec = fopen(opt.record, "w");
    if (!rec) {
      fprintf(stderr, "cyclone_peer: cannot open '%s' for writing: %s\n", opt.record, strerror(errno));
      return 2;
    }
    record_header(rec);
  }
  FILE *act_rec = NULL;
  if (opt.record_actuators) {
    act_rec = fopen(opt.record_actuators, "w");
    if (!act_rec) {
      fprintf(stderr, "cyclone_peer: cannot open '%s' for writing: %s\n", opt.record_actuators, strerror(errno));
      if (rec)
        fclose(rec);
      return 2;
    }
    fputs("recv_ns,sequence_number,stamp_ns,source_stamp_ns,mode,l1,l2,l3,l4,l5,l6,"
          "v1,v2,v3,v4,v5,v6,a1,a2,a3,a4,a5,a6\n", act_rec);
  }

  struct sigaction sa;
  memset(&sa, 0, sizeof(sa));
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, NULL);
  sigaction(SIGTERM, &sa, NULL);

  int exit_code = 1;
  dds_entity_t domain = 0;
  const char *uri = getenv("CYCLONEDDS_URI");
  if (!opt.stock_network && (uri == NULL || uri[0] == '\0')) {
    domain = dds_create_domain((dds_domainid_t)opt.domain, loopback_config);
    if (domain < 0) {
      fprintf(stderr, "cyclone_peer: dds_create_domain: %s\n", dds_strretcode(domain));
      goto out_file;
    }
  }
  dds_entity_t participant = dds_create_participant((dds_domainid_t)opt.domain, NULL, NULL);
  if (participant < 0) {
    fprintf(stderr, "cyclone_peer: dds_create_participant: %s\n", dds_strretcode(participant));
    goto out_domain;
  }

  dds_entity_t reader = create_endpoint(participant, &otolith_PlatformCommand_desc, "otolith/platform_command", false);
  if (reader < 0)
    goto out_participant;

  dds_entity_t act_reader = 0;
  if (act_rec) {
    act_reader = create_endpoint(participant, &otolith_ActuatorCommand_desc, "otolith/actuator_command", false);
    if (act_reader < 0)
      goto out_participant;
  }

  dds_entity_t writer = 0;
  if (opt.publish != PUBLISH_NONE) {
    writer = create_endpoint(participant, &otolith_VehicleState_desc, "otolith/vehicle_state", true);
    if (writer < 0)
      goto out_participant;
  }

  dds_entity_t waitset = dds_create_waitset(participant);
  dds_entity_t readcond = dds_create_readcondition(reader, DDS_ANY_STATE);
  if (waitset < 0 || readcond < 0 || dds_waitset_attach(waitset, readcond, 0) < 0) {
    fprintf(stderr, "cyclone_peer: cannot set up the waitset\n");
    goto out_participant;
  }
  if (act_reader > 0) {
    dds_entity_t act_cond = dds_create_readcondition(act_reader, DDS_ANY_STATE);
    if (act_cond < 0 || dds_waitset_attach(waitset, act_cond, 1) < 0) {
      fprintf(stderr, "cyclone_peer: cannot set up the waitset\n");
      goto out_participant;
    }
  }
  uint64_t actuators_received = 0;
  otolith_ActuatorCommand acts[TAKE_BATCH];
  void *act_ptrs[TAKE_BATCH];
  dds_sample_info_t act_infos[TAKE_BATCH];
  for (int i = 0; i < TAKE_BATCH; i++)
    act_ptrs[i] = &acts[i];

  uint64_t published = 0, received = 0, nan_published = 0;
  int first_mode = -1, last_mode = -1;
  bool write_failed = false;

  const int64_t period_ns = ns_of_s(1.0 / opt.rate_hz);
  const int64_t t0 = monotonic_ns();
  const int64_t t_end = t0 + ns_of_s(opt.duration_s);
  const int64_t t_stop_pub =
    opt.stop_after_s < 0.0 ? INT64_MAX : t0 + ns_of_s(opt.stop_after_s);
  int64_t next_pub = t0;

  otolith_PlatformCommand cmds[TAKE_BATCH];
  void *ptrs[TAKE_BATCH];
  dds_sample_info_t infos[TAKE_BATCH];
  for (int i = 0; i < TAKE_BATCH; i++)
    ptrs[i] = &cmds[i];

  while (!interrupted) {
    int64_t now = monotonic_ns();
    if (now >= t_end)
      break;
    bool publishing = writer > 0 && next_pub < t_stop_pub;
    int64_t deadline = t_end;
    if (publishing && next_pub < deadline)
      deadline = next_pub;
    if (deadline > now + DDS_MSECS(50)) /* stay responsive to SIGINT/SIGTERM */
      deadline = now + DDS_MSECS(50);
    if (deadline > now)
      (void)dds_waitset_wait(waitset, NULL, 0, deadline - now);

    int n;
    while ((n = dds_take(reader, ptrs, infos, TAKE_BATCH, TAKE_BATCH)) > 0) {
      int64_t recv_ns = monotonic_ns();
      for (int i = 0; i < n; i++) {
        if (!infos[i].valid_data)
          continue;
        const otolith_PlatformCommand *c = &cmds[i];
        received++;
        if (first_mode < 0)
          first_mode = (int)c->mode;
        last_mode = (int)c->mode;
        if (rec)
          record_command(rec, recv_ns, c);
      }
    }

    while (act_reader > 0 && (n = dds_take(act_reader, act_ptrs, act_infos, TAKE_BATCH, TAKE_BATCH)) > 0) {
      int64_t recv_ns = monotonic_ns();
      for (int i = 0; i < n; i++) {
        if (!act_infos[i].valid_data)
          continue;
        actuators_received++;
        record_actuator_command(act_rec, recv_ns, &acts[i]);
      }
    }

    now = monotonic_ns();
    if (publishing && now >= next_pub && now < t_end) {
      otolith_VehicleState s;
      make_state(opt.publish, (double)(now - t0) * 1e-9, &s);
      s.sequence_number = published + 1;
      s.stamp_ns = now;
      if (opt.nan_every > 0 && s.sequence_number % (uint64_t)opt.nan_every == 0) {
        s.specific_force.x = NAN;
        nan_published++;
      }
      dds_return_t wr = dds_write(writer, &s);
      if (wr < 0) {
        if (!write_failed)
          fprintf(stderr, "cyclone_peer: dds_write: %s\n", dds_strretcode(wr));
        write_failed = true;
      } else {
        published++;
      }
      next_pub += period_ns;
      if (next_pub <= now - 10 * period_ns) /* fell far behind (machine busy): don't burst */
        next_pub = now + period_ns;
    }
  }

  printf("{\"published\": %" PRIu64 ", \"received\": %" PRIu64 ", ", published, received);
  if (first_mode < 0)
    printf("\"first_mode\": null, \"last_mode\": null, ");
  else
    printf("\"first_mode\": %d, \"last_mode\": %d, ", first_mode, last_mode);
  printf("\"nan_published\": %" PRIu64 ", \"actuators_received\": %" PRIu64 "}\n", nan_published,
         actuators_received);
  fflush(stdout);
  exit_code = 0;

out_participant:
  {
    dds_return_t dr = dds_delete(participant);
    if (dr < 0) {
      fprintf(stderr, "cyclone_peer: dds_delete(participant): %s\n", dds_strretcode(dr));
      exit_code = 1;
    }
  }
out_domain:
  if (domain > 0)
    (void)dds_delete(domain);
out_file:
  if (act_rec && fclose(act_rec) != 0) {
    fprintf(stderr, "cyclone_peer: error writing '%s': %s\n", opt.record_actuators, strerror(errno));
    exit_code = 1;
  }
  if (rec && fclose(rec) != 0) {
    fprintf(stderr, "cyclone_peer: error writing '%s': %s\n", opt.record, strerror(errno));
    exit_code = 1;
  }
  return exit_code;
}

/* The manoeuvres the ROS 2 test peers publish, written by hand in ROS's own frame (REP-103: body x
 * forward, y left, z up; an accelerometer at rest reads +9.81 up), shared by the Fast DDS peer
 * (C++) and the Cyclone DDS peer (C). Nothing here knows the server's frame.
 *
 * Timeline (tau = time since the manoeuvre's onset, after `rest_s` at rest):
 *   rest        a = (0, 0, +g), w = 0
 *   accelerate  a = (+3, 0, +g); w = (0, -0.02, 0)  (nose pitching up: -y rotation in FLU)
 *               odometry v = (5 + 3 tau, +0.5, +0.2)   (forward, drifting left, rising)
 *   brake       a = (-6, 0, +g); w = (0, +0.02, 0)  (nose pitching down)
 *               odometry v = (max(20 - 6 tau, 0), +0.5, +0.2)
 *   turn-right  a = (0, -4, +g) (centripetal, towards the right = -y); w = (-0.02, 0, -0.4 r(tau))
 *               with r ramping 0 -> 1 over 0.5 s (clockwise seen from above = -z; rolling out of
 *               the turn, left side down = -x); odometry v = (10, +0.5, +0.2)
 * Orientation: the integral of w as Z-Y-X Euler angles (roll, pitch, yaw) of REP-103, as a
 * quaternion q = qz(yaw) qy(pitch) qx(roll).
 */
#ifndef OTOLITH_ROS2_MANOEUVRE_H
#define OTOLITH_ROS2_MANOEUVRE_H

#include <math.h>
#include <string.h>

#define ROS2_GRAVITY 9.80665

enum ros2_manoeuvre { ROS2_REST, ROS2_ACCELERATE, ROS2_BRAKE, ROS2_TURN_RIGHT };

struct ros2_motion {
  double a[3], w[3], euler[3], q[4] /* x y z w */, v[3];
};

static inline int ros2_manoeuvre_parse(const char* s, enum ros2_manoeuvre* out) {
  if (strcmp(s, "rest") == 0)
    *out = ROS2_REST;
  else if (strcmp(s, "accelerate") == 0)
    *out = ROS2_ACCELERATE;
  else if (strcmp(s, "brake") == 0)
    *out = ROS2_BRAKE;
  else if (strcmp(s, "turn-right") == 0)
    *out = ROS2_TURN_RIGHT;
  else
    return 0;
  return 1;
}

static inline void ros2_motion_at(enum ros2_manoeuvre m, double t, double rest_s, struct ros2_motion* o) {
  const double tau = t - rest_s;
  memset(o, 0, sizeof *o);
  o->a[2] = ROS2_GRAVITY;
  if (tau >= 0.0) {
    switch (m) {
      case ROS2_REST:
        break;
      case ROS2_ACCELERATE:
        o->a[0] = 3.0;
        o->w[1] = -0.02;
        o->euler[1] = -0.02 * tau;
        o->v[0] = 5.0 + 3.0 * tau;
        break;
      case ROS2_BRAKE:
        o->a[0] = -6.0;
        o->w[1] = 0.02;
        o->euler[1] = 0.02 * tau;
        o->v[0] = 20.0 - 6.0 * tau > 0.0 ? 20.0 - 6.0 * tau : 0.0;
        break;
      case ROS2_TURN_RIGHT: {
        const double r = tau < 0.5 ? tau / 0.5 : 1.0;
        const double yaw_integral = tau < 0.5 ? 0.4 * tau * tau : 0.4 * (0.25 + (tau - 0.5)); /* of 0.4 r */
        o->a[1] = -4.0;
        o->w[0] = -0.02;
        o->w[2] = -0.4 * r;
        o->euler[0] = -0.02 * tau;
        o->euler[2] = -yaw_integral;
        o->v[0] = 10.0;
        break;
      }
    }
    if (m != ROS2_REST) {
      o->v[1] = 0.5;
      o->v[2] = 0.2;
    }
  } else if (m != ROS2_REST) {
    o->v[0] = m == ROS2_BRAKE ? 20.0 : m == ROS2_TURN_RIGHT ? 10.0 : 5.0;
  }
  {
    const double cr = cos(o->euler[0] / 2), sr = sin(o->euler[0] / 2);
    const double cp = cos(o->euler[1] / 2), sp = sin(o->euler[1] / 2);
    const double cy = cos(o->euler[2] / 2), sy = sin(o->euler[2] / 2);
    o->q[3] = cr * cp * cy + sr * sp * sy;
    o->q[0] = sr * cp * cy - cr * sp * sy;
    o->q[1] = cr * sp * cy + sr * cp * sy;
    o->q[2] = cr * cp * sy - sr * sp * cy;
  }
}

#endif

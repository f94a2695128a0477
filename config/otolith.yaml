# Otolith configuration. Every field is optional: an absent field takes the default shown here.
# Units are SI; degrees appear only where the field name says so (_deg, _deg_s, _deg_s2).
# A wrong field, type or value is rejected with file, line and field, and nothing is applied.

dds:
  domain: 0
  # Fast DDS XML profile, relative to this file. The default is loopback-only (127.0.0.1, unicast,
  # no multicast) so the demo and the tests never leave the machine. On a rig, point this at a
  # profile for the rig's network, or set profile_file: "" and profile: "" for Fast DDS's defaults
  # (multicast discovery on every interface). See README, "Running on a rig".
  profile_file: dds-loopback.xml
  profile: otolith_loopback
  topics:
    vehicle_state: otolith/vehicle_state
    platform_command: otolith/platform_command
    cueing_status: otolith/cueing_status

loop:
  rate_hz: 100              # platform command rate; the Chalmers platform's minimum for smooth motion
  input_timeout_ms: 100     # older input than this parks the platform
  park_timeout_s: 30        # SIGINT/SIGTERM: longest time spent parking before exiting anyway
  status_divider: 10        # publish CueingStatus every N ticks (10 Hz at 100 Hz)
  realtime_priority: 0      # SCHED_FIFO priority of the control loop (needs CAP_SYS_NICE); 0 = off

engage:
  auto_engage: true         # engage by itself when fresh input arrives; false: wait for an operator
  engage_time_s: 2.0        # the vehicle's motion is faded in over this time (smoothstep)
  neutral_return:           # PARKING / FAULT: the way back to neutral, slow enough not to be felt
    translation_speed_m_s: 0.05
    rotation_speed_deg_s: 2.6          # below every canal threshold [T Table 3.1]
    translation_acceleration_m_s2: 0.3
    rotation_acceleration_deg_s2: 5.7
    gain_1_s: 1.0

http:
  listen: 127.0.0.1:8080

platform:
  # Workspace of the Chalmers simulator [T Tables 2.1, 2.2]. Another rig: its own limits here.
  limits:
    x:     {min_m: -0.18, max_m: 0.18, velocity_m_s: 0.3,  acceleration_m_s2: 5.88399}
    y:     {min_m: -0.27, max_m: 0.27, velocity_m_s: 0.5,  acceleration_m_s2: 5.88399}
    z:     {min_m: -0.26, max_m: 0.26, velocity_m_s: 0.25, acceleration_m_s2: 5.88399}
    roll:  {min_deg: -22, max_deg: 22, velocity_deg_s: 30, acceleration_deg_s2: 500}
    pitch: {min_deg: -23, max_deg: 25, velocity_deg_s: 30, acceleration_deg_s2: 500}
    yaw:   {min_deg: -23, max_deg: 23, velocity_deg_s: 40, acceleration_deg_s2: 400}
  safety_limiter:
    braking_fraction: 0.25           # share of each acceleration limit kept for stopping at a bound
    tracking_frequency_rad_s: 15.0   # how fast the limited command rejoins the request
  # Simulator driver's head relative to the platform frame origin, platform body axes [m]
  # (z down: negative is above the origin).
  simulator_head_offset_m: [0.0, 0.0, -1.0]

vehicle:
  # Vehicle driver's head relative to the vehicle reference point (where VehicleState's specific
  # force is given), vehicle body axes [m]: left seat, about 0.65 m above the centre of gravity.
  head_offset_m: [0.0, -0.37, -0.65]

vestibular:
  # Reid & Nahon (1985) [T Tables 3.1, 3.2].
  canals:
    roll:  {t_long_s: 6.1,  t_short_s: 0.1, t_adapt_s: 30, threshold_deg_s: 3.0}
    pitch: {t_long_s: 5.3,  t_short_s: 0.1, t_adapt_s: 30, threshold_deg_s: 3.6}
    yaw:   {t_long_s: 10.2, t_short_s: 0.1, t_adapt_s: 30, threshold_deg_s: 2.6}
  otoliths:
    x: {tau_long_s: 5.33, tau_short_s: 0.66, tau_adapt_s: 13.2, gain: 0.4, threshold_m_s2: 0.17}
    y: {tau_long_s: 5.33, tau_short_s: 0.66, tau_adapt_s: 13.2, gain: 0.4, threshold_m_s2: 0.17}
    z: {tau_long_s: 5.33, tau_short_s: 0.66, tau_adapt_s: 13.2, gain: 0.4, threshold_m_s2: 0.28}

# The algorithm the server starts with (see `otolith algorithms`).
algorithm: classical

algorithms:
  # Classical washout [T §3.1.2.1]; vectors are (x, y, z) or (roll, pitch, yaw) or, for tilt,
  # (pitch, roll). Defaults keep every built-in scenario inside the workspace without the safety
  # limiter acting (README, "How the defaults were chosen").
  classical:
    translation_scale: [0.4, 0.4, 0.4]
    translation_limit_m_s2: [2.0, 2.0, 2.5]
    translation_hp_frequency_rad_s: [4.0, 4.0, 3.0]
    translation_hp_damping: [1.0, 1.0, 1.0]
    translation_hp_break_frequency_rad_s: [1.0, 1.0, 0.8]
    tilt_scale: [0.6, 0.6]
    tilt_lp_frequency_rad_s: [1.0, 1.0]
    tilt_lp_damping: [1.0, 1.0]
    tilt_rate_limit_deg_s: [2.9, 2.4]        # 80 % of the canal thresholds
    tilt_angle_limit_deg: [13.0, 13.0]        # g(1 - cos 13°) < 0.28 m/s² (z otolith)
    tilt_tracking_gain_1_s: 5.0
    tilt_acceleration_limit_deg_s2: [10.0, 10.0]
    rotation_scale: [0.5, 0.5, 0.5]
    rotation_limit_deg_s: [20.0, 20.0, 25.0]
    rotation_hp_frequency_rad_s: [1.0, 1.0, 1.0]
    rotation_hp_damping: [1.0, 1.0, 1.0]

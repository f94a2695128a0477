# Otolith configuration. Every field is optional: an absent field takes its built-in default, which
# is not always the value shipped here (docs/reference/configuration.md lists both).
# Units are SI; degrees appear only where the field name says so (_deg, _deg_s, _deg_s2).
# A wrong field, type or value is rejected with file, line and field, and nothing is applied.

dds:
  domain: 0
  # Fast DDS XML profile, relative to this file. The default is this computer only (shared memory
  # and UDP on 127.0.0.1: nothing the server sends leaves the machine), and it finds DDS and ROS 2
  # participants on this computer with their stock configuration (Fast DDS, Cyclone DDS). On a rig
  # with other computers, point this at a profile for the rig's network (dds-rig.xml), or set
  # profile_file: "" and profile: "" for Fast DDS's defaults (every interface). See
  # docs/guide/installing.md#dds-who-finds-whom and docs/guide/rig.md#3-dds-on-the-rigs-network.
  # dds-loopback.xml: the same without shared memory.
  profile_file: dds-same-host-shm.xml
  profile: otolith_loopback
  topics:
    vehicle_state: otolith/vehicle_state
    platform_command: otolith/platform_command
    cueing_status: otolith/cueing_status
    actuator_command: otolith/actuator_command   # the same motion per leg (docs/reference/dds.md)
    drive_status: otolith/drive_status           # `otolith drive`'s state, shown in /api/status (docs/guide/drive.md)
    # Prediction inputs a simulator may publish (docs/guide/preview.md): its own preview of the car's
    # next seconds, and the driver's pedals and steering wheel. The server works without them.
    vehicle_preview: otolith/VehiclePreview
    driver_input: otolith/DriverInput
  # Where the vehicle's motion comes from: otolith (otolith::VehicleState on topics.vehicle_state)
  # or ros2_imu (sensor_msgs/msg/Imu, optionally with nav_msgs/msg/Odometry, from a ROS 2 node on
  # this DDS domain: CARLA's ROS bridge, Gazebo, AWSIM, an IMU driver; no ROS needed here). See
  # docs/reference/dds.md#ros-2-on-the-wire for the frame conversion (REP-103 -> ours) and the QoS.
  input: otolith
  ros2:
    imu_topic: /imu                  # ROS 2 topic names; on the wire "rt/imu" etc.
    odometry_topic: ""               # e.g. /odom: the body velocity (twist in child_frame_id); "" = none
    angular_acceleration_filter_s: 0.02   # the angular acceleration is derived from the rate (the
                                     # Imu has none): one-pole low-pass with this time constant; 0 = raw
    publish: false                   # true: the platform as ROS 2 topics (RViz, Foxglove, ros2 bag)
    pose_topic: /otolith/platform/pose                # geometry_msgs/msg/PoseStamped
    twist_topic: /otolith/platform/twist              # geometry_msgs/msg/TwistStamped
    joint_state_topic: /otolith/platform/joint_states # sensor_msgs/msg/JointState, legs leg1..leg6 [m, m/s]
    frame_id: otolith_neutral        # header.frame_id: REP-103 axes at the simulator frame origin at neutral

loop:
  rate_hz: 100              # platform command rate; the Chalmers platform's minimum for smooth motion
  input_timeout_ms: 100     # older input than this parks the platform
  park_timeout_s: 30        # SIGINT/SIGTERM: longest time spent parking before exiting anyway
  status_divider: 10        # publish CueingStatus every N ticks (10 Hz at 100 Hz)
  realtime_priority: 0      # SCHED_FIFO priority of the control loop (needs CAP_SYS_NICE); 0 = off. The
                            # command thread (the commands' DDS writes) then runs one below it, the DDS
                            # input thread two below, the I/O thread (status, logs, recorder) three
                            # below. A rig: 80 (docs/guide/rig.md#4-timing)
  lock_memory: false        # mlockall() at start so no page fault can stall the loop (a rig: true; needs
                            # CAP_IPC_LOCK or a large enough RLIMIT_MEMLOCK, else a warning)
  cpu: -1                   # pin the control loop to this CPU (-1: no pinning). A rig: a core kept free of
                            # other work (e.g. isolcpus), not CPU 0
  phase_lock_to_input: false  # slew the loop's tick phase (at most 2 % of a period per tick) so that it
                            # computes phase_offset_ms after the newest sample arrives: input-to-command
                            # latency is then one DDS hop plus the offset, not up to one input period
                            # more. For a vehicle publishing at a fixed rate that is a multiple of
                            # loop.rate_hz.
  phase_offset_ms: 0.3      # the phase lock's margin for the input's delivery jitter (at most half a
                            # period): a sample later than this waits a whole period

engage:
  auto_engage: true         # engage by itself when fresh input arrives; false: wait for an operator
  engage_time_s: 2.0        # the vehicle's motion is faded in over this time (smoothstep)
  switch_blend_s: 1.0       # run-time algorithm switch: both run and their commands are blended
  neutral_return:           # PARKING / FAULT: the way back to neutral, slow enough not to be felt
    translation_speed_m_s: 0.05
    rotation_speed_deg_s: 2.6          # below every canal threshold [T Table 3.1]
    translation_acceleration_m_s2: 0.3
    rotation_acceleration_deg_s2: 5.7
    gain_1_s: 1.0
  oscillation_watchdog:     # FAULT and park on sustained full-authority swinging of roll, pitch or yaw:
    energy_fraction: 0.25   # its mean (v / v_max)^2 over the window may not reach this (a slow 0.5 Hz
    energy_window_s: 10.0   # square wave: 0.38 in roll; every built-in drive: 0.107 at most)

http:
  listen: 127.0.0.1:8080    # dashboard and HTTP API; "" disables them. Loopback only by default.
  token: ""                 # when set, every state-changing request needs "Authorization: Bearer <token>"
  sessions_dir: /tmp/otolith-sessions   # recorded sessions (ENGAGE to PARK); installed (the package, cmake --install):
                            # /var/lib/otolith/sessions, the service's state directory (docs/guide/installing.md)
  max_session_mb: 200       # a session's CSV stops growing beyond this (its metrics still cover it all)
  max_session_mcap_mb: 1000 # its MCAP (about 5x the CSV per row: 1000 MB is about 100 min at 100 Hz)
  max_sessions_total_mb: 3000  # all sessions together: the oldest are deleted first, keeping room for one more
  stream_rate_hz: 25        # WebSocket frames per second
  # Limits and web security (docs/reference/http-api.md#web-security). A non-loopback listen (e.g.
  # 0.0.0.0:8080) refuses to start without a token unless allow_unauthenticated: true.
  max_connections: 64       # open TCP connections, HTTP and WebSocket together (1..1000); 503 beyond
  max_websocket_clients: 16 # of those, /ws clients (0..max_connections); 503 beyond
  allowed_hosts: []         # Host names besides the listen address, "name" or "name:port" (e.g. a reverse proxy's)
  allowed_origins: []       # Origins besides the dashboard's own (http://<Host>) for POST/PUT and /ws, e.g. "https://rig.example"
  allow_unauthenticated: false

# Alert rules every dashboard page evaluates on the stream (docs/guide/dashboard.md#alert-rules):
# a signal of the frame (in the units the dashboard shows), above or below a value, for_s seconds.
# dashboard:
#   alerts:
#     - {name: loop jitter, signal: timing.period_jitter_p99_us, above: 500, for_s: 2}
#     - {name: little headroom, signal: headroom, below: 10}

platform:
  # Workspace of the Chalmers simulator [T Tables 2.1, 2.2]. Another rig: its own limits here.
  limits:
    x:     {min_m: -0.18, max_m: 0.18, velocity_m_s: 0.3,  acceleration_m_s2: 5.88399}
    y:     {min_m: -0.27, max_m: 0.27, velocity_m_s: 0.5,  acceleration_m_s2: 5.88399}
    z:     {min_m: -0.26, max_m: 0.26, velocity_m_s: 0.25, acceleration_m_s2: 5.88399}
    roll:  {min_deg: -22, max_deg: 22, velocity_deg_s: 30, acceleration_deg_s2: 500}
    pitch: {min_deg: -23, max_deg: 25, velocity_deg_s: 30, acceleration_deg_s2: 500}
    yaw:   {min_deg: -23, max_deg: 23, velocity_deg_s: 40, acceleration_deg_s2: 400}
  # The rig as a 6-6 Stewart platform (docs/reference/kinematics.md; how these defaults were
  # derived: docs/design/kinematics.md#the-default-rig). Base joints in the base frame, platform
  # joints in the platform frame (origin = the point PlatformCommand.position moves), x forward, y
  # right, z down [m].
  kinematics:
    base_joints_m:     [[0.984808, -0.173648, 0.0], [0.984808, 0.173648, 0.0], [-0.342020, 0.939693, 0.0],
                        [-0.642788, 0.766044, 0.0], [-0.642788, -0.766044, 0.0], [-0.342020, -0.939693, 0.0]]
    platform_joints_m: [[0.494975, -0.494975, 0.0], [0.494975, 0.494975, 0.0], [0.181173, 0.676148, 0.0],
                        [-0.676148, 0.181173, 0.0], [-0.676148, -0.181173, 0.0], [0.181173, -0.676148, 0.0]]
    base_to_platform_m: [0.0, 0.0, -2.5]   # platform joint plane 2.5 m above the base's at neutral
    actuator: {min_length_m: 1.880, max_length_m: 3.375, velocity_m_s: 1.21, acceleration_m_s2: 20.5}
  # What the safety limiter enforces: actuators (the legs alone, limited in leg space: the box no
  # longer bounds the command), box (the limits above, per DOF) or both (the box's and the legs').
  workspace: both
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
  # (roll, pitch), written by name where they differ ({roll: …, pitch: …}: the tilt pairs were
  # (pitch, roll) until 2026-12-24, so a list of two unequal values is refused). Defaults keep
  # every built-in scenario inside the workspace without the safety limiter acting
  # (docs/results/washout-defaults.md).
  classical:
    translation_scale: [0.4, 0.4, 0.4]
    translation_limit_m_s2: [2.0, 2.0, 2.5]
    translation_hp_frequency_rad_s: [4.0, 4.0, 3.0]
    translation_hp_damping: [1.0, 1.0, 1.0]
    translation_hp_break_frequency_rad_s: [1.0, 1.0, 0.8]
    tilt_scale: [0.6, 0.6]
    tilt_lp_frequency_rad_s: [1.0, 1.0]
    tilt_lp_damping: [1.0, 1.0]
    tilt_rate_limit_deg_s: {roll: 3.0, pitch: 3.6}  # the canal thresholds: the canal guard keeps the felt rate within 80 % of them
    tilt_angle_limit_deg: [13.0, 13.0]        # g(1 - cos 13°) < 0.28 m/s² (z otolith)
    tilt_tracking_gain_1_s: 5.0
    tilt_acceleration_limit_deg_s2: [10.0, 10.0]
    tilt_felt_rate_fraction: 0.8   # tilt slowed so the canals feel at most 80 % of their threshold (canal guard); 0.85 and 0.9 leave 7 and 9 false roll cues on the slalom (the others are at 0.9)
    # Yaw (the third elements): chosen by `otolith tune` on 2026-12-18, re-chosen on 2026-12-23 over
    # the ten built-in scenarios; how: docs/results/tuning.md#classical-yaw
    rotation_scale: [0.5, 0.5, 0.23]
    rotation_limit_deg_s: [20.0, 20.0, 25.0]
    rotation_hp_frequency_rad_s: [1.0, 1.0, 0.5]
    rotation_hp_damping: [1.0, 1.0, 0.9]
  # Coordinated adaptive washout [T §3.1.2.2], docs/design/adaptive.md. Vectors (x, y, z),
  # (roll, pitch, yaw) or, for tilt, (roll, pitch), by name where they differ.
  # How the defaults were chosen: docs/results/washout-defaults.md#adaptive
  adaptive:
    specific_force_scale: [0.6, 0.6, 0.5]        # as the classical's overall cue level
    specific_force_limit_m_s2: [5.0, 5.0, 3.0]   # clips only the hardest braking
    angular_velocity_scale: [0.5, 0.5, 0.5]
    angular_velocity_limit_deg_s: [20.0, 20.0, 25.0]
    translation_damping_1_s: [7.0, 6.0, 6.0]     # d: about critical damping of e
    translation_stiffness_1_s2: [12.0, 9.0, 9.0] # e: x_ss = p f / e stays inside ±0.18 m
    tilt_washout_1_s: [0.5, 0.5]                 # e_θ: tilt returns in ~2 s (0: standard form)
    yaw_washout_1_s: 0.5
    translation_gain: [0.25, 0.3, 0.3]           # p₀; surge lower: its velocity limit is 0.3 m/s
    translation_gain_min: [0.0, 0.0, 0.0]
    translation_gain_max: [0.6, 0.6, 0.6]
    rotation_gain: [0.5, 0.5, 0.5]
    rotation_gain_min: [0.0, 0.0, 0.0]
    rotation_gain_max: [1.0, 1.0, 1.0]
    tilt_gain: [0.05, 0.05]                      # e_θ/g: sustained tilt = f/g
    tilt_gain_min: [0.0, 0.0]
    tilt_gain_max: [0.055, 0.055]                # more tilt demand saturates the rate: false cues
    tilt_rate_error_weight: [1.0, 1.0]
    velocity_weight: [1.0, 1.0, 1.0]
    displacement_weight: [10.0, 10.0, 10.0]
    yaw_angle_weight: 1.0
    gain_return_weight: 1.0
    translation_adaptation_rate: [0.5, 0.5, 0.5]
    rotation_adaptation_rate: [0.5, 0.5, 0.5]
    tilt_adaptation_rate: [0.0, 0.0]             # off: the instantaneous gradient of p_xθ raised the run's J (+1.4 %, +7.7 % on two drives; 0.001 before)
    tilt_rate_limit_deg_s: {roll: 3.0, pitch: 3.6}   # the canal thresholds: the canal guard keeps the felt rate (a reversal too) within 90 %
    tilt_angle_limit_deg: [13.0, 13.0]           # g(1 - cos 13°) < 0.28 m/s² (z otolith)
    tilt_acceleration_limit_deg_s2: [10.0, 10.0]
    tilt_felt_rate_fraction: 0.9   # tilt slowed so the canals feel at most 90 % of their threshold (canal guard); 0.8 before 2026-12-21, see classical
    yaw_acceleration_limit_deg_s2: 100.0
  # Optimal washout [T §3.1.2.3], docs/design/optimal.md: LQ weights of the continuous cost, sampled
  # exactly at the loop rate; gains from the discrete Riccati equation (SLICOT).
  # How the defaults were chosen: docs/results/washout-defaults.md#optimal
  optimal:
    specific_force_scale: [0.6, 0.6, 0.5]
    specific_force_limit_m_s2: [5.0, 5.0, 3.0]
    angular_velocity_scale: [0.5, 0.5, 0.5]
    angular_velocity_limit_deg_s: [20.0, 20.0, 25.0]
    otolith_error_weight: [1.0, 1.0, 1.0]        # Q on felt f error
    canal_error_weight: [10.0, 10.0, 10.0]       # Q on felt ω error: ~thresholds ratio (0.17 vs 0.05)²
    displacement_integral_weight: [1.0, 1.0, 1.0]
    displacement_weight: [30.0, 20.0, 30.0]
    velocity_weight: [10.0, 5.0, 10.0]
    acceleration_weight: [0.02, 0.02, 0.02]
    tilt_weight: [0.1, 0.1]                      # small: tilt coordination is cheap
    tilt_rate_weight: [1.0, 1.0]
    yaw_weight: [1.0, 10.0]                      # ∫ψ, ψ
    yaw_rate_weight: 1.0
    input_bandwidth_rad_s: [1.0, 1.0, 2.0]       # γ: driving manoeuvres are below ~1 rad/s
    angular_input_bandwidth_rad_s: [2.0, 2.0, 1.0]
    tilt_rate_limit_deg_s: {roll: 3.0, pitch: 3.6}   # the canal thresholds: the canal guard keeps the felt rate within 90 % of them
    tilt_angle_limit_deg: [13.0, 13.0]
    tilt_acceleration_limit_deg_s2: [10.0, 10.0]
    tilt_felt_rate_fraction: 0.9   # tilt slowed so the canals feel at most 90 % of their threshold (canal guard); 0.8 before 2026-12-21, see classical
    yaw_acceleration_limit_deg_s2: 100.0
    riccati_residual_tolerance: 1.0e-9
  # Nonlinear optimal washout [T §3.1.2.4], docs/design/nonlinear.md: the optimal filter with
  # R_d = R_d0 (1 + α), α = α_max tanh(k Σ(q/q_max)² / α_max); Riccati refined on line (Newton).
  # R_d0 is 40-50 % of the optimal's R_d (small cues last longer), α_max = 8 makes it up to ~4x the
  # optimal's at large displacement.
  nonlinear:
    specific_force_scale: [0.6, 0.6, 0.5]
    specific_force_limit_m_s2: [5.0, 5.0, 3.0]
    angular_velocity_scale: [0.5, 0.5, 0.5]
    angular_velocity_limit_deg_s: [20.0, 20.0, 25.0]
    otolith_error_weight: [1.0, 1.0, 1.0]
    canal_error_weight: [10.0, 10.0, 10.0]
    displacement_integral_weight: [1.0, 1.0, 1.0]
    displacement_weight: [12.0, 8.0, 12.0]       # R_d0
    velocity_weight: [5.0, 2.5, 5.0]             # R_d0
    acceleration_weight: [0.02, 0.02, 0.02]
    tilt_weight: [0.1, 0.1]
    tilt_rate_weight: [1.0, 1.0]
    yaw_weight: [1.0, 10.0]
    yaw_rate_weight: 1.0
    input_bandwidth_rad_s: [1.0, 1.0, 2.0]
    angular_input_bandwidth_rad_s: [2.0, 2.0, 1.0]
    tilt_rate_limit_deg_s: {roll: 3.0, pitch: 3.6}   # the canal thresholds: the canal guard keeps the felt rate within 90 % of them
    tilt_angle_limit_deg: [13.0, 13.0]
    tilt_acceleration_limit_deg_s2: [10.0, 10.0]
    tilt_felt_rate_fraction: 0.9   # tilt slowed so the canals feel at most 90 % of their threshold (canal guard); 0.8 before 2026-12-21, see classical
    yaw_acceleration_limit_deg_s2: 100.0
    riccati_residual_tolerance: 1.0e-9
    alpha_gain: 100.0                            # k: α ≈ 4 at 20 % of the travel, ≈ 0 below 5 %
    alpha_max: 8.0
    alpha_tolerance: 0.01                        # re-solve when α moved by more
    newton_iterations_per_tick: 1                # one Newton step per channel and tick at most
  # Model predictive cueing [T §3.2.5, §4.6]. profile: thesis (Ts 0.05 s, Hp 18, Hu = Hc = 6),
  # platform-rate (Ts 0.01 s, a 2 s horizon: Hp 200 with 8 blocked moves, workspace constraints at
  # all 200 steps: the configuration the thesis found impossible in real time [T §4.4]) or custom.
  # weights_preset: platform [T Tables 4.5, 4.6] (tuned by the thesis on its real platform with a
  # driver, for the thesis' plant), simulation [T Tables 4.3, 4.4], or custom (q_weights, s_weights,
  # r_weights). Shipped: custom, the weights below; how they were chosen:
  # docs/results/tuning.md#mpc-weights The horizon: 2 s (Hp 40 at the thesis' Ts until 2026-12-24:
  # docs/results/prediction.md#a-2-s-horizon), at Ts 0.02 s (Hp 100; 0.05 s until the evening of
  # 2026-12-24): the MPC answers a bump or an onset 20 ms after it instead of up to 50 ms. Gap closed
  # to the rules oracle over the ten built-in drives 0.350 -> 0.390, none below 0.29 (bumpy-road was
  # 0.15; 0.377 and 0.27 with the steering wheel's rate low-passed, below); why, and what went with
  # it: docs/results/mpc.md#a-002-s-sample-time. Its six moves are
  # held 1, 2, 4, 8, 16, 32 steps (they reach 1.26 s). `profile: thesis` is the thesis' 0.9 s;
  # `weights_preset: platform` restores the thesis' weights.
  mpc:
    profile: custom
    sample_time_s: 0.02                          # custom profile only
    prediction_horizon: 100                      # custom profile only: 2 s
    move_blocks: [1, 2, 4, 8, 16, 32]            # custom profile only: Hu = 6 moves, held 1, 2, 4, 8, 16, 32 steps
    constraint_horizon: 14                       # custom profile only: 0.28 s (12 steps stop the tilt at 15 °/s²)
    # Each new move ramps in over this share of Ts (whole loop ticks): at 1 over both ticks of the
    # 0.02 s step. At 0.6 (one tick) the rates change twice as fast as the move bounds below say:
    # yaw reached the platform's 400 °/s² (the limiter acted) and, on a drive with the driver's
    # steering noise, roll's acceleration reversals tripped the oscillation watchdog.
    input_ramp_fraction: 1.0
    weights_preset: custom
    # (ω̂x ω̂y ω̂z f̂x f̂y f̂z φ θ ψ px vx py vy pz vz); the platform preset: 20000 20000 300 6 3 10 60 60 25 20 20 20 20 30 15
    q_weights: [3838.1, 862.38, 2358.7, 11.295, 24.67, 1681.9, 480.95, 115.33, 25, 32.554, 0.14018, 0.2, 56.786, 30, 15]
    # (φ̇r θ̇r ψ̇ ax ay az φ̇a θ̇a); the platform preset: 1 1 1 1 1 1 20 20
    s_weights: [0.00010203, 110.23, 1320.6, 0.010922, 0.0001, 0.0001, 20, 31.86]
    # the platform preset: 1 1 1 0.1 0.1 0.1 20 20
    r_weights: [0.00061741, 0.0001, 0.0001, 1.3648, 1.0e-05, 3.0898, 0.0020224, 31400]
    reference_method: 2                          # 2: the simplified vehicle model, its inputs held (docs/design/mpc.md#references); 1: the signals held (the thesis' best); 3; preview (eval only)
    # Methods 2 and 3: the simplified vehicle model's car: mass [kg], yaw inertia [kg m²], centre of
    # gravity to front and rear axle [m], front and rear axle cornering stiffness [N/rad]. The
    # default is the thesis' XC90 [T eq. 3.25] (the built-in scenarios' car); set the rig's car.
    vehicle_model: [2081.0, 4512.6, 1.3242, 1.5328, 93358.0, 105942.0]
    tilt_rate_limit_deg_s: {roll: 3.0, pitch: 3.6}   # the canal thresholds; the canal guard below keeps the felt total rate within 90 % of them
    rotation_rate_limit_deg_s: [27.0, 26.4, 36.0]  # 90 % of the platform's rates (pitch: less the tilt rate, the sum within the platform's)
    acceleration_limit_m_s2: [5.3, 5.3, 5.3]     # 90 % of 0.6 g
    rotation_acceleration_limit_deg_s2: 200.0
    tilt_acceleration_limit_deg_s2: 15.0         # (at Ts 0.02 s Hc ≥ 12 steps stop 3.6 °/s; 10, the washouts', would need 18)
    jerk_limit_m_s3: 40.0
    vertical_tilt_fraction: 0.9                  # tilt pair in an octagon: combined tilt felt vertically ≤ 0.9 × 0.28 m/s²
    terminal_weight: 0.13332                     # (tuned as the weights) Riccati washout cost at the horizon's end (0: the thesis' none)
    # Once the car stands still (under standstill_speed_m_s after moving faster), the reference is the
    # simulator driver's own after-effect, not the car driver's (which, K(τ_A s+1)/(τ_L s+1), swings
    # the other way and decays with τ_L = 5.33 s), and the angles' and positions' weights are
    # standstill_washout_gain times larger: nothing is left to cue but the return to neutral (issue
    # 10: within 5 % in 10 s). Why 100: docs/results/tuning.md#standstill-gain
    standstill_speed_m_s: 0.1
    standstill_washout_gain: 100.0
    # Felt rotation (issue 10): a linear canal per axis on the platform's total roll, pitch and yaw
    # rate bounds each move's rate so that, held (and then stopped: the after-effect of a long
    # rotation), it is felt within rotation_felt_fraction × the threshold where the car's felt rate is
    # under it (as the washouts' tilt_felt_rate_fraction), and within [−that, rotation_cue_fraction ×
    # the car's] where the car's is perceived: no rotation the car does not make, none of the wrong
    # sign, none outlasting the car's. Why 0.9 / 0.6: docs/results/tuning.md#felt-rotation-fraction
    rotation_felt_fraction: 0.9
    rotation_cue_fraction: 0.55                  # (0.6 until the evening of 2026-12-24: at Ts 0.02 s it let 2 false yaw cues through on the slalom)
    # A yaw while the cab is tilted is felt in roll and pitch (ψ̇ sin θ, ψ̇ sin φ cos θ): each move's
    # yaw rate keeps that share within 2 °/s, which the tilts (15 °/s²) can take back in the 0.18 s a
    # yaw stops at its bound. Unbounded, a yaw at 28 °/s stopped with the cab pitched 10.6° was felt in
    # roll on held-out braking-into-turn with a real car's pedal lags; 3 °/s still let 5 through. Why:
    # docs/results/mpc.md#the-yaws-share-of-roll-and-pitch
    yaw_tilt_leak_deg_s: 2.0
    # The prediction of the car's f̂x, f̂z and roll and pitch rates (f̂x: the part the vehicle model does
    # not explain) holds their running mean over reference_mean_time_s plus the present deviation from
    # it decayed with reference_vibration_time_s (0: held, the thesis): a rough road's vibration does
    # not persist over the horizon. Why 0.05 s / 1 s: docs/results/tuning.md#vibration-decay
    reference_vibration_time_s: 0.05
    reference_mean_time_s: 1.0
    # With DriverInput the model steers ahead by the wheel's present rate, low-passed over
    # steering_rate_filter_s, decaying over steering_wheel[1] s (steering ratio, T; the code's default
    # T is 0.3 s). At Ts 0.02 s T 0.2 s (shipped until then) made the pedal model worse than none on
    # double-lane-change (2.773 against 2.719), and with a driver's 1 Hz steering jitter the wheel's
    # raw rate made false yaw cues (slalom 5, braking-into-turn 8) and false lateral force on
    # bumpy-road (140 samples, felt worse than the classical washout); at 0.05 s over a 0.1 s low-pass
    # none of that. Why: docs/results/prediction.md#the-steering-wheels-rate-low-passed
    steering_wheel: [16.0, 0.05]
    steering_rate_filter_s: 0.1
    felt_sign_fraction: 0.5                      # where the car's felt f̂x/f̂y is beyond its threshold, a_x/a_y ≤ half that threshold the other way
    # False specific-force cues as a cost (issue 24): at every 0.1 s of the horizon the platform's felt
    # f̂x, f̂y, f̂z beyond half its threshold where the car's felt force does not make that cue (under
    # the threshold, or felt the other way) costs 10 × (e/τ + (e/τ)²). Why 10 / 0.5:
    # docs/results/mpc.md#false-cue-cost
    false_cue_weight: 10.0
    false_cue_fraction: 0.5
    false_cue_interval_s: 0.1
    # Heave (issue 24, bumpy-road): a bump predicted just over the f̂z threshold may peak under it, and
    # the platform's felt force lags the car's where a felt bump ends; the car's f̂z counts as felt only
    # beyond 1.75 × the threshold, and the f̂z slack weighs 10 × more (f̂z's tracking weight is 400 ×
    # f̂x's in thresholds). Why: docs/results/mpc.md#heave-false-cues
    false_cue_margin: {x: 0, y: 0, z: 0.75}
    false_cue_axis_weights: {x: 1, y: 1, z: 30}  # (10 at Ts 0.05 s; at 0.02 s 10 f̂z false cues on thesis-lane-change-brake)
    # The simulator driver's head in the plant (the otoliths feel ω̇ × r, as the evaluator does at
    # platform.simulator_head_offset_m): {x: 0, y: 0, z: -1} is 0.3 % better in felt score over the ten
    # built-in drives but makes more false cues on five (braking-into-turn f_x 221 -> 282): off. Why:
    # docs/results/mpc.md#head-offset
    head_offset_m: {x: 0, y: 0, z: 0}
    leg_constraint_interval_s: 0.04              # workspace actuators/both: leg-length rows every 0.04 s of the horizon (every 2nd step; platform-rate 0.05: every 5th)
    braking_constraint_interval_s: 0.04          # the limiter's braking curve in the workspace rows every 2nd step
    leg_rows: violated                           # violated: a leg step's rows enter the QP only where the solution breaks them (the same optimum); all: every row in every QP
    workspace_margin: 0.95                       # the MPC keeps 5 % of every displacement and velocity in reserve (and of each leg's half stroke)
    max_iterations: 200
    time_budget_us: 0                            # 0: none (a budget makes eval results machine-dependent)
    max_consecutive_failures: 10

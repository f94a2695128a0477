platform:
  limits:
    x: {min_m: -0.2, max_m: 0.2, velocity_m_s: 0.5}
    roll: {min_deg: -20, max_deg: 20}
  simulator_head_offset_m: [0, 0, -1.1]
vestibular:
  canals:
    roll: {t_long_s: 6.1, threshold_deg_s: 3}

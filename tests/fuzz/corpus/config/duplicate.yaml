loop:
  rate_hz: 100
  rate_hz: 200
algorithms:
  classical:
    tilt_scale: [0.5, 0.5]
    bogus: 1

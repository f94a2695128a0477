loop:
  rate_hz: 500
  input_timeout_ms: 50
algorithm: mpc
algorithms:
  mpc:
    profile: custom

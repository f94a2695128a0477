http:
  listen: "[::1]:8080"
  token: secret
dds:
  domain: 7
  topics: {vehicle_state: a, platform_command: b, cueing_status: c}

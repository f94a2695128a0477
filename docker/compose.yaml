# The server and a vehicle simulator in two containers sharing one host network namespace, so the
# default loopback-only DDS profile works between them unchanged.
#   docker compose -f docker/compose.yaml up --build
services:
  otolith:
    build: {context: .., dockerfile: docker/Dockerfile}
    network_mode: host
    stop_signal: SIGTERM          # parks the platform, then exits 0
    stop_grace_period: 40s        # longer than loop.park_timeout_s
  simulator:
    build: {context: .., dockerfile: docker/Dockerfile}
    network_mode: host
    entrypoint: ["/usr/local/bin/otolith", "sim"]
    command: ["--scenario", "thesis-accelerate-lane-change-brake", "--loop",
              "--config", "/usr/local/etc/otolith/otolith.yaml"]
    depends_on: [otolith]

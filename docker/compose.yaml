# The server and a looping vehicle simulator, two containers of the image docker/Dockerfile builds
# (docs/guide/installing.md, "Docker"):
#   docker compose -f docker/compose.yaml up --build
# Not run here (no container engine on the development machines); the image's contents are checked
# by scripts/test-image-chroot.sh.
#
# - network_mode: host: DDS discovery and data between the two containers and with DDS and ROS 2
#   participants on the host, on the default profile (this computer only: 127.0.0.1 and shared
#   memory), and the dashboard on the host's 127.0.0.1:8080.
# - ipc: host: the default profile's Fast DDS shared memory lives in /dev/shm. Two containers with
#   /dev/shm of their own would both try shared memory (same host, same addresses) and never get a
#   sample across; with the host's IPC namespace they share it (with each other and with the host).
#   Without it, use dds-loopback.xml (UDP only) in both.
# - Real time (loop.realtime_priority, loop.lock_memory in the configuration): the server runs as
#   the non-root user otolith, and Docker gives a non-root process no capabilities (no ambient
#   set), so what lets it use SCHED_FIFO and mlockall are the limits: rtprio 99 and memlock
#   unlimited. cap_add puts SYS_NICE and IPC_LOCK in the container's bounding set, for a process
#   run as root in it (`docker compose exec -u 0 otolith chrt -p PID` to look). On a cgroup v1
#   host Docker also needs --cpu-rt-runtime for SCHED_FIFO; Debian 12 uses cgroup v2.
# - Sessions go to the named volume (the packaged configuration records to /var/lib/otolith/sessions).
services:
  otolith:
    build: {context: .., dockerfile: docker/Dockerfile}
    image: otolith:0.1.0
    network_mode: host
    ipc: host
    cap_add: [SYS_NICE, IPC_LOCK]
    ulimits:
      rtprio: 99
      memlock: -1
    volumes:
      - otolith-state:/var/lib/otolith
    stop_signal: SIGTERM          # parks the platform, then exits 0
    stop_grace_period: 40s        # longer than loop.park_timeout_s (30 s)
    restart: on-failure
  simulator:
    image: otolith:0.1.0
    network_mode: host
    ipc: host
    entrypoint: ["/usr/bin/otolith", "sim"]
    command: ["--scenario", "thesis-accelerate-lane-change-brake", "--loop",
              "--config", "/etc/otolith/otolith.yaml"]
    depends_on:
      otolith: {condition: service_healthy}
volumes:
  otolith-state:

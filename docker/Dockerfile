# Otolith as a container image, from the Debian package (docs/guide/installing.md, "Docker").
# Build from the repository root (the root .dockerignore keeps build trees, .git and node_modules
# out of the context):
#   docker build -f docker/Dockerfile -t otolith:0.1.0 .
#
# Two stages:
#   build    Debian 12 with the toolchain: scripts/install-deps.sh (the same packages as a
#            developer machine), the `otolith` binary only, then cpack -> otolith_<version>_amd64.deb
#   runtime  the same Debian 12, and only that package installed with apt (its dependencies from
#            Debian; the binary stripped, about 5 MB): no toolchain, no sources, no build tree. Runs
#            as the package's system user `otolith`, HEALTHCHECK on GET /api/status.
#
# No container engine runs on the machines this project is developed on, so this file has not been
# built by Docker here. What was checked instead: scripts/test-image-chroot.sh follows this file's
# instructions (FROM, COPY, RUN, USER, ENTRYPOINT, CMD, HEALTHCHECK) in a debootstrap'd Debian 12
# root and checks the runtime stage (packages, files, user, the entrypoint serving, the
# healthcheck answering). The base tag is pinned to a point release; move it deliberately.
ARG DEBIAN_IMAGE=debian:12.15-slim

FROM ${DEBIAN_IMAGE} AS build
COPY scripts/install-deps.sh /src/scripts/install-deps.sh
RUN /src/scripts/install-deps.sh
COPY . /src
RUN cmake -S /src -B /build -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
      -DOTOLITH_BUILD_TESTS=OFF -DOTOLITH_BUILD_BENCHMARKS=OFF \
 && cmake --build /build --target otolith otolith_packaging_files \
 && cd /build && cpack -G DEB --config /build/CPackConfig.cmake

FROM ${DEBIAN_IMAGE} AS runtime
COPY --from=build /build/packaging/otolith_*_amd64.deb /tmp/
# The package creates the otolith user and its directories; nothing is enabled or started (no
# systemd here: the container's process is the server itself).
RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends /tmp/otolith_*_amd64.deb \
 && rm -rf /var/lib/apt/lists/* /tmp/otolith_*_amd64.deb
USER otolith
WORKDIR /var/lib/otolith
# The dashboard and HTTP API: the packaged configuration listens on 127.0.0.1:8080, which with
# `network_mode: host` (docker/compose.yaml) is the host's loopback. To reach it through a
# published port instead, pass --http 0.0.0.0:8080 and set http.token (the server refuses a
# non-loopback listen without one).
EXPOSE 8080
# bash's /dev/tcp, so nothing is installed for it (no curl in the slim image): healthy when
# /api/status answers 200 on the packaged listen address (the Host header must name it).
HEALTHCHECK --interval=10s --timeout=5s --start-period=30s --retries=3 \
  CMD ["/bin/bash", "-c", "exec 3<>/dev/tcp/127.0.0.1/8080 && printf 'GET /api/status HTTP/1.1\\r\\nHost: 127.0.0.1:8080\\r\\nConnection: close\\r\\n\\r\\n' >&3 && timeout 4 head -n 1 <&3 | grep -q ' 200 '"]
# SIGTERM parks the platform, then the server exits 0 (within loop.park_timeout_s).
STOPSIGNAL SIGTERM
ENTRYPOINT ["/usr/bin/otolith", "serve"]
CMD ["--config", "/etc/otolith/otolith.yaml"]

#!/usr/bin/env bash
# Installs every Debian 12 package Otolith needs to build, run and test.
# Idempotent; run as root (or through sudo). The Dockerfile runs this same script.
#   scripts/install-deps.sh          build + run dependencies
#   scripts/install-deps.sh --test   also the test peers (Cyclone DDS, Chromium, Node.js), clang
#                                    with its sanitizer and libFuzzer runtimes (scripts/sanitize.sh)
#                                    and debootstrap + systemd-nspawn (scripts/test-package.sh,
#                                    scripts/test-image-chroot.sh)
set -euo pipefail

runtime_and_build=(
  build-essential cmake ninja-build pkg-config git ca-certificates
  libfastrtps-dev libfastcdr-dev fastddsgen
  libeigen3-dev libyaml-cpp-dev libboost-dev nlohmann-json3-dev
  libslicot-dev liblapack-dev libblas-dev gfortran
  libsystemd-dev
  coinor-libipopt-dev libnlopt-cxx-dev
  file                               # cpack -G DEB: dpkg-shlibdeps needs it (cmake/packaging.cmake)
  nodejs
)
test_only=(
  libgtest-dev libgmock-dev libbenchmark-dev
  cyclonedds-dev cyclonedds-tools
  iproute2 util-linux procps
  chromium
  r-cran-quadprog
  clang libclang-rt-14-dev clang-format   # sanitize.sh; check-format.sh (ctest format.clang_format)
  debootstrap systemd-container binutils python3   # test-package.sh, test-image-chroot.sh
  rt-tests                           # cyclictest: scripts/measure-latency.sh --cyclictest
)

packages=("${runtime_and_build[@]}")
# npm: Debian's package, unless the machine's Node.js already ships its own npm
# (NodeSource's nodejs conflicts with Debian's npm).
command -v npm >/dev/null || packages+=(npm)
if [[ "${1:-}" == "--test" ]]; then packages+=("${test_only[@]}"); fi

if [[ $(id -u) -ne 0 ]]; then
  if command -v sudo >/dev/null; then exec sudo "$0" "$@"; fi
  echo "install-deps.sh: must run as root (or have sudo)" >&2; exit 2
fi

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]} == 0)); then
  echo "install-deps.sh: all ${#packages[@]} packages already installed"; exit 0
fi

echo "install-deps.sh: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
# Refresh the package lists when they are missing or older than a day.
if [[ -z "$(find /var/lib/apt/lists -maxdepth 1 -name '*Packages*' -mmin -1440 2>/dev/null | head -1)" ]]; then
  apt-get update
fi
apt-get install -y --no-install-recommends "${missing[@]}"

#!/usr/bin/env bash
# Quick start, command 1: install what is missing (build and run dependencies only), build only the
# `otolith` executable, and run the server with its built-in vehicle simulator on the default
# configuration (loopback DDS). Ctrl-C parks and exits.
#   scripts/demo.sh [SCENARIO]      (default: thesis-accelerate-lane-change-brake)
# The test suite is not compiled: a build directory this script configures has OTOLITH_BUILD_TESTS
# and OTOLITH_BUILD_BENCHMARKS off; scripts/test.sh turns them on again (and installs their
# packages) when it runs later in the same directory.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build="${OTOLITH_BUILD_DIR:-$root/build}"
"$root/scripts/install-deps.sh"
if [[ ! -f "$build/CMakeCache.txt" ]]; then
  cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE="${OTOLITH_BUILD_TYPE:-RelWithDebInfo}" \
    -DOTOLITH_BUILD_TESTS=OFF -DOTOLITH_BUILD_BENCHMARKS=OFF
fi
cmake --build "$build" -j "${OTOLITH_JOBS:-$(nproc)}" --target otolith
exec "$build/otolith" serve --demo "${1:-thesis-accelerate-lane-change-brake}"

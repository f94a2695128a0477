#!/usr/bin/env bash
# Configures and builds Otolith in ./build (or $OTOLITH_BUILD_DIR). Extra arguments go to cmake.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build="${OTOLITH_BUILD_DIR:-$root/build}"
jobs="${OTOLITH_JOBS:-$(nproc)}"
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE="${OTOLITH_BUILD_TYPE:-RelWithDebInfo}" "$@"
cmake --build "$build" -j "$jobs"

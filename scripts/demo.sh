#!/usr/bin/env bash
# Quick start, command 1: install what is missing, build, and run the server with its built-in
# vehicle simulator on the default configuration (loopback DDS). Ctrl-C parks and exits.
#   scripts/demo.sh [SCENARIO]      (default: thesis-accelerate-lane-change-brake)
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
"$root/scripts/install-deps.sh"
"$root/scripts/build.sh"
exec "${OTOLITH_BUILD_DIR:-$root/build}/otolith" serve --demo "${1:-thesis-accelerate-lane-change-brake}"

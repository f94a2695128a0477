#!/usr/bin/env bash
# Quick start, command 2: install what is missing (with the test peers), build, and run the whole
# test suite. DDS tests run inside a private network namespace when one can be made (root or user
# namespaces), so nothing can leave the machine; otherwise they still use the loopback-only profile.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build="${OTOLITH_BUILD_DIR:-$root/build}"
"$root/scripts/install-deps.sh" --test
"$root/scripts/build.sh"
cd "$build"
run_ctest="ctest --output-on-failure --timeout 300 -j 2"
if unshare -n true 2>/dev/null; then
  echo "test.sh: running the suite in a private network namespace (loopback only)"
  exec unshare -n sh -c "ip link set lo up && ip link set lo multicast on && \
    ip route add 224.0.0.0/4 dev lo && exec $run_ctest"
fi
echo "test.sh: no network namespace available; DDS tests use the loopback-only profile"
exec $run_ctest

#!/usr/bin/env bash
# Quick start, command 2: install what is missing (with the test peers), build, and run the whole
# test suite. DDS tests run inside a private network namespace when one can be made (root or user
# namespaces), so nothing can leave the machine; otherwise they still use the loopback-only profile.
# Then the Debian package in a clean root (scripts/test-package.sh) and the container image's
# runtime stage from it (scripts/test-image-chroot.sh; OTOLITH_SKIP_PACKAGE_TEST=1 skips both) and,
# unless OTOLITH_QUICK=1, scripts/sanitize.sh: the unit tests under ASan/UBSan and a bounded run of
# every fuzzer (CI runs all of them).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build="${OTOLITH_BUILD_DIR:-$root/build}"
"$root/scripts/install-deps.sh" --test
"$root/scripts/build.sh" -DOTOLITH_BUILD_TESTS=ON -DOTOLITH_BUILD_BENCHMARKS=ON
cd "$build"
# A test that fails is run once more (--repeat until-pass:2): the integration, drive (pseudo-terminal)
# and browser tests time real processes on a shared 2-core machine, and CI must not go red on a
# load-induced miss; ctest still prints the failed first run, so a flake stays visible in the log.
run_ctest="ctest --output-on-failure --timeout 300 -j 2 --repeat until-pass:2"
suite_started=$(date +%s)
if unshare -n true 2>/dev/null; then
  echo "test.sh: running the suite in a private network namespace (loopback only)"
  unshare -n sh -c "ip link set lo up && ip link set lo multicast on && \
    ip route add 224.0.0.0/4 dev lo && exec $run_ctest"
else
  echo "test.sh: no network namespace available; DDS tests use the loopback-only profile"
  $run_ctest
fi
echo "test.sh: main suite passed in $(($(date +%s) - suite_started)) s"
# The Debian package in a clean Debian 12 root (scripts/test-package.sh), then the image's runtime
# stage from it (scripts/test-image-chroot.sh). Cold (no root cached in the build tree, as on CI's
# clean clone) on the 2-core VM at load ~12 (2026-12-24): 418 s, 378 s of it debootstrap from
# Debian's mirror, + 20 s for the image; 3 min 20 s cold when it was less loaded. Needs root.
if [[ "${OTOLITH_SKIP_PACKAGE_TEST:-0}" == 1 ]]; then
  echo "test.sh: OTOLITH_SKIP_PACKAGE_TEST=1: package test skipped"
elif [[ $(id -u) -ne 0 ]] && ! sudo -n true 2>/dev/null; then
  echo "test.sh: not root and no sudo: package test (scripts/test-package.sh) skipped"
else
  package_started=$(date +%s)
  timeout 900 "$root/scripts/test-package.sh" "$build"
  echo "test.sh: package test passed in $(($(date +%s) - package_started)) s"
  # docker/Dockerfile's runtime stage from that package, in the same clean root (no container
  # engine here; the build stage's compile is what the build above already did).
  image_started=$(date +%s)
  OTOLITH_IMAGE_DEB="$(ls "$build"/packaging/otolith_*_amd64.deb)" timeout 600 "$root/scripts/test-image-chroot.sh" "$build"
  echo "test.sh: image check passed in $(($(date +%s) - image_started)) s"
fi
if [[ "${OTOLITH_QUICK:-0}" == 1 ]]; then
  echo "test.sh: OTOLITH_QUICK=1: sanitizer and fuzz runs skipped"
  exit 0
fi
extras_started=$(date +%s)
"$root/scripts/sanitize.sh"
echo "test.sh: sanitizer and fuzz runs passed in $(($(date +%s) - extras_started)) s"

#!/usr/bin/env bash
# The Debian package, end to end: build otolith_<version>_amd64.deb from a build tree (cpack), install
# it with apt into a clean Debian 12 root (debootstrap; its dependencies from Debian), and check it
# there: the files and conffiles, the binary stripped, the otolith user and the ownerships, the
# commands run as that user, `systemd-analyze verify` on the installed unit, the unit neither enabled
# nor started, and the service itself running and answering /api/status (see "The service" below).
#
#   scripts/test-package.sh [BUILD_DIR]        (default $OTOLITH_BUILD_DIR or ./build; as root)
#
# The clean root is made once and kept under BUILD_DIR/package-test/ (base/: debootstrap's minbase
# plus systemd, the apt lists and a cache of the .debs apt downloads), so a second run is fast. Each
# run installs into a throw-away overlay on top of it (a copy when overlayfs cannot be mounted), so
# every run starts from the clean root. OTOLITH_PACKAGE_TEST_REFRESH=1 makes the root anew;
# OTOLITH_PACKAGE_TEST_NO_NSPAWN=1 runs the service without booting the root (step 5).
# Everything the service does runs in a private network namespace (loopback only).
set -euo pipefail
root_dir="$(cd "$(dirname "$0")/.." && pwd)"
build="$(cd "${1:-${OTOLITH_BUILD_DIR:-$root_dir/build}}" && pwd)"
work="$build/package-test"
base="$work/base"
mirror="${OTOLITH_DEBIAN_MIRROR:-http://deb.debian.org/debian}"
started=$(date +%s)
phase_started=$started
phase() {  # phase NAME: prints the time the previous phase took
  local now; now=$(date +%s)
  echo "test-package: [$((now - phase_started)) s] $1"
  phase_started=$now
}
fail() { echo "test-package: FAILED: $*" >&2; exit 1; }
[[ -f "$root_dir/CMakeLists.txt" && -f "$root_dir/docker/Dockerfile" ]] || fail "run it from the repository ($root_dir is not one)"

if [[ $(id -u) -ne 0 ]]; then
  if command -v sudo >/dev/null; then exec sudo OTOLITH_BUILD_DIR="$build" "$0" "$@"; fi
  fail "must run as root (debootstrap, chroot, mounts)"
fi
mkdir -p "$work"
exec 9>"$work/lock"
flock -n 9 || fail "another test-package.sh runs on $build"

missing=()
for tool in debootstrap:debootstrap readelf:binutils dpkg-shlibdeps:dpkg-dev file:file systemd-nspawn:systemd-container; do
  command -v "${tool%%:*}" >/dev/null || missing+=("${tool#*:}")
done
if ((${#missing[@]})); then
  echo "test-package: installing ${missing[*]}"
  DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends "${missing[@]}" >/dev/null
fi

# --- 1. The package ------------------------------------------------------------------------------
cmake --build "$build" --target otolith otolith_packaging_files >/dev/null
rm -f "$build"/packaging/otolith_*.deb
(cd "$build" && cpack -G DEB --config "$build/CPackConfig.cmake" >/dev/null) || fail "cpack"
deb=$(ls "$build"/packaging/otolith_*_amd64.deb)
echo "test-package: $(basename "$deb"), $(du -k "$deb" | cut -f1) kB"
phase "package built"

# --- 2. The clean Debian 12 root (cached) --------------------------------------------------------
if [[ "${OTOLITH_PACKAGE_TEST_REFRESH:-0}" == 1 || ! -f "$base/.otolith-base-ready" ]]; then
  rm -rf "$base"
  echo "test-package: debootstrap bookworm (minbase) into $base"
  debootstrap --variant=minbase --include=systemd,systemd-sysv,dbus bookworm "$base" "$mirror" >"$work/debootstrap.log" 2>&1 ||
    { tail -20 "$work/debootstrap.log"; fail "debootstrap (log: $work/debootstrap.log)"; }
  printf 'deb %s bookworm main\ndeb %s bookworm-updates main\n' "$mirror" "$mirror" >"$base/etc/apt/sources.list"
  chroot "$base" apt-get update >"$work/apt-update.log" 2>&1 || fail "apt-get update in the root"
  chroot "$base" apt-get clean
  touch "$base/.otolith-base-ready"
  phase "clean root made"
fi
mkdir -p "$work/apt-archives/partial"

# --- 3. A throw-away root for this run, the package installed by apt -----------------------------
run="$work/run"
mounts=()
cleanup() {
  set +e
  for ((i = ${#mounts[@]} - 1; i >= 0; i--)); do umount -l "${mounts[i]}" 2>/dev/null; done
  # Whatever an interrupted run left mounted under $run (the host's /dev, /proc, /sys among them)
  # is unmounted before anything is deleted, and rm never crosses into another file system.
  awk -v p="$run/" 'index($2, p) == 1 {print $2}' /proc/mounts | sort -r | while read -r m; do umount -l "$m"; done
  rm -rf --one-file-system "$run"
}
trap cleanup EXIT
cleanup
mkdir -p "$run/upper" "$run/work" "$run/root"
if mount -t overlay overlay -o "lowerdir=$base,upperdir=$run/upper,workdir=$run/work" "$run/root" 2>/dev/null; then
  mounts+=("$run/root")
  layer="overlay"
else
  cp -a "$base/." "$run/root/"
  layer="copy"
fi
r="$run/root"
api_mounts=()
for m in proc sys dev; do mount --rbind "/$m" "$r/$m" && mount --make-rslave "$r/$m" && api_mounts+=("$r/$m"); done
mounts+=("${api_mounts[@]}")
mount --bind "$work/apt-archives" "$r/var/cache/apt/archives" && mounts+=("$r/var/cache/apt/archives")
cp "$deb" "$r/tmp/"
in_root() { chroot "$r" "$@"; }
export DEBIAN_FRONTEND=noninteractive
in_root apt-get install -y --no-install-recommends "/tmp/$(basename "$deb")" >"$work/apt-install.log" 2>&1 ||
  { tail -30 "$work/apt-install.log"; fail "apt install of the package (log: $work/apt-install.log)"; }
grep -E "^(Setting up|Unpacking) " "$work/apt-install.log" | sed 's/^/  /' | head -3
echo "  ... $(grep -c '^Setting up ' "$work/apt-install.log") packages set up ($layer of the clean root)"
phase "installed with apt"

# --- 4. What the package put there ---------------------------------------------------------------
for f in /usr/bin/otolith /etc/otolith/otolith.yaml /etc/otolith/dds-loopback.xml /etc/otolith/dds-same-host-shm.xml \
         /etc/otolith/dds-rig.xml /lib/systemd/system/otolith.service /usr/share/doc/otolith/README.md \
         /usr/share/doc/otolith/installing.md /usr/share/doc/otolith/copyright; do
  [[ -f "$r$f" ]] || fail "$f is not installed"
done
conffiles=$(in_root dpkg-query -W -f='${Conffiles}\n' otolith | awk 'NF {print $1}' | sort | tr '\n' ' ')
[[ "$conffiles" == "/etc/otolith/dds-loopback.xml /etc/otolith/dds-rig.xml /etc/otolith/dds-same-host-shm.xml /etc/otolith/otolith.yaml " ]] ||
  fail "conffiles: $conffiles"
if readelf -S "$r/usr/bin/otolith" | grep -qE '\.symtab|\.debug_info'; then fail "/usr/bin/otolith is not stripped"; fi
echo "  /usr/bin/otolith stripped, $(du -k "$r/usr/bin/otolith" | cut -f1) kB; conffiles: $conffiles"
depends=$(in_root dpkg-query -W -f='${Depends}' otolith)
[[ "$depends" == *libfastrtps* && "$depends" == *adduser* ]] || fail "Depends: $depends"
echo "  Depends: $depends"

# The user, and who owns what.
pw=$(in_root getent passwd otolith) || fail "no otolith user"
IFS=: read -r _ _ uid _ _ home shell <<<"$pw"
((uid < 1000)) || fail "otolith is not a system user (uid $uid)"
[[ "$home" == /var/lib/otolith && "$shell" == /usr/sbin/nologin ]] || fail "otolith user: $pw"
in_root getent group otolith >/dev/null || fail "no otolith group"
check_stat() {  # PATH EXPECTED ("owner:group mode")
  local got; got=$(in_root stat -c '%U:%G %a' "$1")
  [[ "$got" == "$2" ]] || fail "$1 is $got, expected $2"
}
check_stat /etc/otolith "root:otolith 1775"
check_stat /etc/otolith/otolith.yaml "otolith:otolith 640"
check_stat /etc/otolith/dds-loopback.xml "root:root 644"
check_stat /var/lib/otolith "otolith:otolith 750"
echo "  user $pw; /etc/otolith root:otolith 1775, otolith.yaml otolith's 0640, /var/lib/otolith otolith's"

# Its commands, as that user.
as_otolith() { chroot --userspec=otolith:otolith "$r" env -i HOME=/var/lib/otolith PATH=/usr/bin:/bin "$@"; }
as_otolith /usr/bin/otolith --help >/dev/null || fail "otolith --help as otolith"
n=$(as_otolith /usr/bin/otolith scenarios | wc -l)
((n >= 5)) || fail "otolith scenarios as otolith: $n lines"
as_otolith /usr/bin/otolith kinematics --config /etc/otolith/otolith.yaml >/dev/null || fail "the installed configuration does not load"
echo "  otolith --help, otolith scenarios ($n lines), the installed configuration: fine as otolith"

# The unit: verified by the root's own systemd, not enabled, not started.
in_root systemd-analyze verify /lib/systemd/system/otolith.service >"$work/verify.log" 2>&1 ||
  { cat "$work/verify.log"; fail "systemd-analyze verify"; }
[[ ! -s "$work/verify.log" ]] || { cat "$work/verify.log"; fail "systemd-analyze verify printed warnings"; }
enabled=$(in_root systemctl is-enabled otolith.service 2>/dev/null || true)
[[ "$enabled" == disabled ]] || fail "otolith.service is '$enabled' after install (expected disabled)"
echo "  systemd-analyze verify: clean; otolith.service: $enabled"
phase "package checked"

# --- 5. The service ------------------------------------------------------------------------------
# First choice: boot the root with systemd-nspawn (its own network namespace: loopback only) and a
# one-shot unit that does what an administrator does — systemctl enable --now otolith — then asks
# /api/status, reads the service's process (user, capabilities, seccomp, locked memory, SCHED_FIFO
# threads), reloads it, stops it, and powers the container off. The installed configuration gets
# the rig's real-time settings first (loop.realtime_priority 80, loop.lock_memory true) so the
# unit's capabilities and system-call filter are shown to allow them. Where nspawn cannot boot a
# container, the unit's ExecStart runs instead as the unit would run it: user otolith, only
# CAP_SYS_NICE and CAP_IPC_LOCK (ambient, bounding), no new privileges, STATE_DIRECTORY set, its
# limits, in a private network namespace (without the unit's sandbox and filter, then).
sed -i -e 's/^  realtime_priority: 0 /  realtime_priority: 80 /' -e 's/^  lock_memory: false /  lock_memory: true  /' \
  "$r/etc/otolith/otolith.yaml"
grep -q '^  realtime_priority: 80 ' "$r/etc/otolith/otolith.yaml" && grep -q '^  lock_memory: true ' "$r/etc/otolith/otolith.yaml" ||
  fail "could not set the real-time settings in the installed configuration"
probe="$r/usr/local/sbin/otolith-status-probe"   # GET /api/status with bash alone (no curl in the root)
cat >"$probe" <<'PROBE'
#!/bin/bash
for i in $(seq 1 100); do
  if exec 3<>/dev/tcp/127.0.0.1/8080; then
    printf 'GET /api/status HTTP/1.1\r\nHost: 127.0.0.1:8080\r\nConnection: close\r\n\r\n' >&3
    timeout 5 cat <&3
    exit 0
  fi 2>/dev/null
  sleep 0.2
done
exit 1
PROBE
http="$r/usr/local/sbin/otolith-http"   # METHOD PATH [JSON]: the status line (bash alone)
cat >"$http" <<'HTTP'
#!/bin/bash
exec 3<>/dev/tcp/127.0.0.1/8080 || exit 1
body="${3:-}"
printf '%s %s HTTP/1.1\r\nHost: 127.0.0.1:8080\r\nContent-Type: application/json\r\nContent-Length: %d\r\nConnection: close\r\n\r\n%s' \
  "$1" "$2" "${#body}" "$body" >&3
timeout 5 head -n 1 <&3 | tr -d '\r'
HTTP
sample="$r/usr/local/sbin/otolith-sample-process"   # what a process is allowed: PID OUTDIR
cat >"$sample" <<'SAMPLE'
#!/bin/bash
grep -E "^(Uid|CapEff|CapAmb|CapBnd|NoNewPrivs|Seccomp|VmLck)" "/proc/$1/status" >"$2/service-status"
for t in /proc/$1/task/*; do chrt -p "${t##*/}"; done 2>/dev/null | grep -c SCHED_FIFO >"$2/service-fifo-threads"
SAMPLE
chmod 755 "$probe" "$sample" "$http"
cat >"$r/usr/local/sbin/otolith-package-test" <<'ONESHOT'
#!/bin/bash
# Runs once inside the booted root: what an administrator does after `apt install`.
out=/root/package-test
mkdir -p $out
systemctl enable --now otolith.service
/usr/local/sbin/otolith-status-probe >$out/status.http 2>&1
sleep 1
/usr/local/sbin/otolith-sample-process "$(systemctl show -p MainPID --value otolith.service)" $out
# PrivateDevices= gives the service a /dev of its own: its shared-memory segments must still be
# in the host's /dev/shm, where other processes' DDS finds them.
ls /dev/shm | grep -c '^fastrtps_' >$out/shm-segments
systemctl show otolith.service -p User -p ActiveState -p SubState >$out/service-show
# Save to file under the hardened unit: a changed parameter written into /etc/otolith with its
# backup (a tilt pair by element name: its order changed), then with the documented drop-in
# ReadOnlyPaths=/etc/otolith, refused (409).
change='{"algorithms": {"classical": {"tilt_scale": [0.55, 0.55]}}}'
{ /usr/local/sbin/otolith-http PUT /api/config "$change"; /usr/local/sbin/otolith-http POST /api/config/save
  ls /etc/otolith | grep -c '^otolith.yaml.bak-'; stat -c '%U %a' /etc/otolith/otolith.yaml
  grep -c 'tilt_scale: {roll: 0.55, pitch: 0.55}' /etc/otolith/otolith.yaml; } >$out/save 2>&1
systemctl reload otolith.service; sleep 1
systemctl is-active otolith.service >$out/after-reload
mkdir -p /etc/systemd/system/otolith.service.d
printf '[Service]\nReadOnlyPaths=/etc/otolith\n' >/etc/systemd/system/otolith.service.d/read-only.conf
systemctl daemon-reload; systemctl restart otolith.service
/usr/local/sbin/otolith-status-probe >/dev/null 2>&1
{ /usr/local/sbin/otolith-http PUT /api/config '{"algorithms": {"classical": {"tilt_scale": [0.5, 0.5]}}}'
  /usr/local/sbin/otolith-http POST /api/config/save; } >$out/save-read-only 2>&1
systemctl stop otolith.service
systemctl show otolith.service -p Result -p ExecMainStatus >$out/after-stop
journalctl -u otolith.service --no-pager >$out/service.log 2>&1
systemctl poweroff
ONESHOT
chmod 755 "$r/usr/local/sbin/otolith-package-test"
cat >"$r/etc/systemd/system/otolith-package-test.service" <<'UNIT'
[Unit]
Description=test-package.sh: enable and start otolith, ask /api/status, power off
After=multi-user.target
[Service]
Type=oneshot
ExecStart=/usr/local/sbin/otolith-package-test
UNIT
mkdir -p "$r/etc/systemd/system/multi-user.target.wants"
ln -sf /etc/systemd/system/otolith-package-test.service "$r/etc/systemd/system/multi-user.target.wants/otolith-package-test.service"
# nspawn brings its own /proc, /sys and /dev: the chroot's bind mounts go first.
for ((i = ${#api_mounts[@]} - 1; i >= 0; i--)); do umount -R "${api_mounts[i]}"; done
umount "$r/var/cache/apt/archives"
results="$r/root/package-test"
uid=$(chroot "$r" id -u otolith)
# --keep-unit --register=no: no bus to systemd or machined needed on the host.
if [[ "${OTOLITH_PACKAGE_TEST_NO_NSPAWN:-0}" != 1 ]] && timeout 180 systemd-nspawn --quiet --boot --keep-unit --register=no --private-network --capability=CAP_IPC_LOCK \
     -D "$r" >"$work/nspawn.log" 2>&1 && [[ -s "$results/status.http" ]]; then
  service_mode="systemd-nspawn --boot, systemctl enable --now otolith"
  grep -q 'User=otolith' "$results/service-show" && grep -q 'ActiveState=active' "$results/service-show" ||
    { cat "$results/service.log"; fail "under systemd: $(tr '\n' ' ' <"$results/service-show")"; }
  [[ "$(cat "$results/after-reload")" == active ]] || { cat "$results/service.log"; fail "systemctl reload: $(cat "$results/after-reload")"; }
  grep -q 'Result=success' "$results/after-stop" && grep -q 'ExecMainStatus=0' "$results/after-stop" ||
    { cat "$results/service.log"; fail "systemctl stop: $(tr '\n' ' ' <"$results/after-stop")"; }
  grep -qE '^Seccomp:\s+2$' "$results/service-status" || fail "no system-call filter: $(cat "$results/service-status")"
  (($(cat "$results/shm-segments") > 0)) || fail "the service's shared memory is not in the host's /dev/shm"
  mapfile -t save <"$results/save"
  [[ "${save[0]}" == *" 200 "* && "${save[1]}" == *" 200 "* && "${save[2]}" -ge 1 && "${save[3]}" == "otolith 640" && "${save[4]}" == 1 ]] ||
    { cat "$results/service.log"; fail "Save to file under the unit: $(tr '\n' '|' <"$results/save")"; }
  mapfile -t save_ro <"$results/save-read-only"
  [[ "${save_ro[0]}" == *" 200 "* && "${save_ro[1]}" == *" 409 "* ]] ||
    fail "Save to file with ReadOnlyPaths=/etc/otolith: $(tr '\n' '|' <"$results/save-read-only")"
  echo "  $(tr '\n' ' ' <"$results/service-show"); reload: active; stop: $(tr '\n' ' ' <"$results/after-stop")"
  echo "  its Fast DDS shared memory in the host's /dev/shm despite PrivateDevices=: $(cat "$results/shm-segments") segments"
  echo "  Save to file: ${save[1]}, a backup beside it, the file still otolith's 0640; with ReadOnlyPaths=/etc/otolith: ${save_ro[1]}"
else
  if [[ "${OTOLITH_PACKAGE_TEST_NO_NSPAWN:-0}" == 1 ]]; then
    echo "  systemd-nspawn skipped (OTOLITH_PACKAGE_TEST_NO_NSPAWN=1)"
  else
    echo "  systemd-nspawn --boot does not work here: $(grep -m1 -iE 'fail|error|refus|cannot' "$work/nspawn.log" || echo "no status file") (log: $work/nspawn.log)"
  fi
  echo "  so the unit's ExecStart runs as the unit would run it"
  rm -f "$r/etc/systemd/system/multi-user.target.wants/otolith-package-test.service"
  for m in proc sys dev; do mount --rbind "/$m" "$r/$m" && mount --make-rslave "$r/$m" && mounts+=("$r/$m"); done
  mkdir -p "$results"
  exec_start=$(sed -n 's/^ExecStart=//p' "$r/lib/systemd/system/otolith.service")
  [[ "$exec_start" == "/usr/bin/otolith serve --config /etc/otolith/otolith.yaml" ]] || fail "ExecStart=$exec_start"
  # The unit's LimitMEMLOCK/LimitNOFILE/LimitRTPRIO, User/Group, AmbientCapabilities,
  # CapabilityBoundingSet, NoNewPrivileges and StateDirectory's variable; loopback only.
  unshare -n bash -c '
    r=$1 out=$2 caps=+sys_nice,+ipc_lock
    ip link set lo up
    # Raising a hard limit needs CAP_SYS_RESOURCE, which root in a VM may lack; CAP_SYS_NICE and
    # CAP_IPC_LOCK make RLIMIT_RTPRIO and RLIMIT_MEMLOCK moot anyway.
    ulimit -n 4096 2>/dev/null; ulimit -l unlimited 2>/dev/null; ulimit -r 99 2>/dev/null
    chroot "$r" env -i STATE_DIRECTORY=/var/lib/otolith HOME=/var/lib/otolith PATH=/usr/bin:/bin \
      setpriv --reuid=otolith --regid=otolith --init-groups --inh-caps=$caps --ambient-caps=$caps \
              --bounding-set=-all,$caps --no-new-privs /usr/bin/otolith serve --config /etc/otolith/otolith.yaml \
      >"$out/service.log" 2>&1 &
    S=$!
    trap "kill -KILL $S 2>/dev/null" EXIT   # never left running, whatever happens below
    "$r/usr/local/sbin/otolith-status-probe" >"$out/status.http" 2>&1; probe=$?
    sleep 1
    "$r/usr/local/sbin/otolith-sample-process" $S "$out"
    kill -TERM $S; wait $S; echo "ExecMainStatus=$?" >"$out/after-stop"
    exit $probe' _ "$r" "$results" || { cat "$results/service.log"; fail "the service did not answer /api/status"; }
  service_mode="ExecStart as the unit runs it (systemd-nspawn could not boot here)"
  grep -q 'ExecMainStatus=0' "$results/after-stop" || { cat "$results/service.log"; fail "SIGTERM: $(cat "$results/after-stop")"; }
fi
# Both ways: it answered, as otolith, with CAP_SYS_NICE and CAP_IPC_LOCK and nothing else, no new
# privileges, memory locked and the loop on SCHED_FIFO without a warning.
grep -q '"mode"' "$results/status.http" || { cat "$results/service.log"; fail "/api/status: $(head -c 300 "$results/status.http")"; }
grep -qE "^Uid:\s+$uid\s" "$results/service-status" || fail "not run as otolith: $(cat "$results/service-status")"
grep -qE "^CapEff:\s+0*804000$" "$results/service-status" || fail "capabilities: $(cat "$results/service-status")"
grep -qE "^NoNewPrivs:\s+1$" "$results/service-status" || fail "NoNewPrivs: $(cat "$results/service-status")"
if grep -qiE "warning.*(realtime|mlockall|sched|lock_memory|priority)" "$results/service.log"; then
  cat "$results/service.log"; fail "real time refused"
fi
locked_kb=$(awk '/^VmLck/ {print $2}' "$results/service-status")
((${locked_kb:-0} > 0)) || fail "no memory locked (VmLck ${locked_kb:-?} kB)"
fifo=$(cat "$results/service-fifo-threads")
((fifo >= 1)) || { cat "$results/service.log"; fail "no SCHED_FIFO thread"; }
echo "  as otolith (uid $uid): CapEff CAP_SYS_NICE|CAP_IPC_LOCK only, NoNewPrivs 1, $(grep -E '^Seccomp:' "$results/service-status" | tr -s '\t ' ' '), $fifo SCHED_FIFO threads, $((locked_kb / 1024)) MB locked"
echo "  /api/status: $(head -1 "$results/status.http" | tr -d '\r'), $(grep -o '"mode":"[A-Z]*"' "$results/status.http" | head -1)"
cp "$results/service.log" "$work/service.log" 2>/dev/null || true
phase "service ran: $service_mode"
echo "test-package: passed in $(($(date +%s) - started)) s"

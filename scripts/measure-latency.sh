#!/usr/bin/env bash
# Measures a running `otolith serve` from outside with build/otolith_latency_probe (1 kHz input over
# DDS, input-to-command latency and tick period percentiles as JSON), idle or under an attack, in a
# private network namespace of its own (loopback only). A benchmark, not a test: it asserts nothing.
#   scripts/measure-latency.sh [--loop-rate HZ] [--priority N] [--cpu N] [--phase-lock] [--attack none|http|sighup|switch|ws] [--duration S] [--profile-file F.xml] [--cyclictest]
# --cyclictest: the machine measured beside the probe (rt-tests' cyclictest, one thread per CPU at
# SCHED_FIFO one below --priority, or 80 without it, 1 ms interval, for the probe's duration): a last JSON line
# {"cyclictest": [{"cpu", "p50_us", "p99_us", "max_us", "samples"}…]}. A tail the machine shows
# there too is the machine's, not the server's.
# --profile-file: the DDS profile (its participant profile must be named otolith_loopback) for the
# server and the probe alike, e.g. config/dds-same-host-shm.xml; default config/dds-loopback.xml.
# Needs root (or user namespaces) for the namespace; SCHED_FIFO needs CAP_SYS_NICE.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build="${OTOLITH_BUILD_DIR:-$root/build}"
loop_rate=100 priority=0 cpu=-1 attack=none duration=20 phase_lock=false cyclic=false profile_file="$root/config/dds-loopback.xml"
while (($#)); do
  case "$1" in
    --loop-rate) loop_rate="$2"; shift 2 ;;
    --priority) priority="$2"; shift 2 ;;
    --cpu) cpu="$2"; shift 2 ;;
    --phase-lock) phase_lock=true; shift ;;
    --attack) attack="$2"; shift 2 ;;
    --duration) duration="$2"; shift 2 ;;
    --profile-file) profile_file="$(realpath "$2")"; shift 2 ;;
    --cyclictest) cyclic=true; shift ;;
    *) echo "usage: $0 [--loop-rate HZ] [--priority N] [--cpu N] [--phase-lock] [--attack none|http|sighup|switch|ws] [--duration S] [--profile-file F.xml] [--cyclictest]" >&2; exit 2 ;;
  esac
done
if [[ -z "${OTOLITH_IN_NETNS:-}" ]]; then
  exec unshare -n env OTOLITH_IN_NETNS=1 bash -c 'ip link set lo up && ip link set lo multicast on && ip route add 224.0.0.0/4 dev lo && exec "$@"' \
    bash "$0" --loop-rate "$loop_rate" --priority "$priority" --cpu "$cpu" --attack "$attack" --duration "$duration" --profile-file "$profile_file" \
    $([[ $phase_lock == true ]] && echo --phase-lock) $([[ $cyclic == true ]] && echo --cyclictest)
fi
if [[ $cyclic == true ]] && ! command -v cyclictest >/dev/null; then
  echo "measure-latency: --cyclictest needs cyclictest (apt-get install rt-tests)" >&2; exit 2
fi
work="$(mktemp -d)"
trap 'kill $(jobs -p) 2>/dev/null || true; rm -rf "$work"' EXIT
port=18999
cat > "$work/otolith.yaml" <<YAML
dds:
  domain: 7
  profile_file: $profile_file
  profile: otolith_loopback
loop:
  rate_hz: $loop_rate
  realtime_priority: $priority
  lock_memory: $([[ $priority -gt 0 ]] && echo true || echo false)
  cpu: $cpu
  phase_lock_to_input: $phase_lock
engage:
  engage_time_s: 0.5
http:
  listen: 127.0.0.1:$port
  sessions_dir: $work/sessions
  max_connections: 400
  max_websocket_clients: 350
YAML
"$build/otolith" serve --config "$work/otolith.yaml" 2> "$work/serve.log" &
server=$!
for _ in $(seq 100); do curl -s -o /dev/null "http://127.0.0.1:$port/api/status" && break; sleep 0.1; done
end=$((SECONDS + duration + 8))
case "$attack" in
  none) ;;
  http)  # 4 clients hammering reads, bad bytes and malformed requests, bounded by time
    for c in 1 2 3 4; do
      (while ((SECONDS < end)); do
         curl -s -o /dev/null "http://127.0.0.1:$port/api/status"; curl -s -o /dev/null "http://127.0.0.1:$port/metrics"
         curl -s -o /dev/null --path-as-is "http://127.0.0.1:$port/$(printf '\xff')"
       done) &
    done ;;
  sighup) (while ((SECONDS < end)); do kill -HUP "$server" 2>/dev/null || break; sleep 0.001; done) & ;;
  switch)
    (i=0; while ((SECONDS < end)); do
       name=$([[ $((i % 2)) -eq 0 ]] && echo optimal || echo classical); i=$((i + 1))
       curl -s -o /dev/null -X POST -H 'Content-Type: application/json' -d "{\"name\": \"$name\"}" "http://127.0.0.1:$port/api/algorithm"
       sleep 0.05
     done) & ;;
  ws)
    if [[ -x "$build/otolith_soak" ]]; then
      "$build/otolith_soak" --port "$port" --clients 300 --duration "$((duration + 8))" --no-input > "$work/soak.log" 2>&1 &
    else
      echo "measure-latency: --attack ws needs build/otolith_soak" >&2; exit 2
    fi ;;
  *) echo "measure-latency: unknown attack '$attack'" >&2; exit 2 ;;
esac
if [[ $cyclic == true ]]; then
  cyclic_priority=$((priority > 1 ? priority - 1 : 80))  # below the loop: it never delays it
  # -h: a histogram in µs up to 100 ms (beyond it counted as overflows), one column per thread.
  cyclictest -q -m -p "$cyclic_priority" -i 1000 -t -a -D "${duration}s" -h 100000 > "$work/cyclictest.txt" 2>&1 &
  cyclic_pid=$!
fi
"$build/otolith_latency_probe" --domain 7 --profile-file "$profile_file" --profile otolith_loopback \
  --duration "$duration" --rate 1000 --loop-rate "$loop_rate"
if [[ $cyclic == true ]]; then
  wait "$cyclic_pid" || true
  # Percentiles per thread from the histogram's rows "latency count0 count1 …".
  awk '
    /^[0-9]+/ { for (c = 2; c <= NF; ++c) { n[c] += $c; h[c, $1 + 0] = $c } if ($1 + 0 > top) top = $1 + 0; cols = NF }
    /^# Max Latencies:/ { for (c = 4; c <= NF; ++c) mx[c - 2] = $c }
    /^# Histogram Overflows:/ { for (c = 4; c <= NF; ++c) of[c - 2] = $c }
    END {
      printf "{\"cyclictest\": ["
      for (c = 2; c <= cols; ++c) {
        total = n[c] + of[c]; s = 0; p50 = p99 = -1
        for (l = 0; l <= top; ++l) { s += h[c, l]; if (p50 < 0 && s >= 0.5 * total) p50 = l; if (p99 < 0 && s >= 0.99 * total) p99 = l }
        printf "%s{\"cpu\": %d, \"p50_us\": %d, \"p99_us\": %d, \"max_us\": %d, \"samples\": %d, \"overflows\": %d}", (c > 2 ? ", " : ""), c - 2, p50, p99, mx[c], total, of[c] + 0
      }
      print "]}"
    }' "$work/cyclictest.txt"
fi
kill -TERM "$server"; wait "$server" || true
grep -E "parked and stopped" "$work/serve.log" >&2 || tail -5 "$work/serve.log" >&2

#!/usr/bin/env bash
# The runs that look for bugs by machine (CI runs them after the main suite, see scripts/test.sh):
#   1. the unit tests built with AddressSanitizer + UndefinedBehaviorSanitizer (clang), any report
#      fatal (halt_on_error);
#   2. each libFuzzer target (tests/fuzz/) for OTOLITH_FUZZ_SECONDS (default 45 s) from its seed
#      corpus (tests/fuzz/corpus/TARGET); a crash leaves its input in $build/fuzz-artifacts/.
# One build directory ($OTOLITH_SANITIZE_BUILD_DIR, default build-sanitize) serves both: clang,
# -DOTOLITH_FUZZ=ON, so the whole tree is compiled with -fsanitize=fuzzer-no-link,address,undefined.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build="${OTOLITH_SANITIZE_BUILD_DIR:-$root/build-sanitize}"
seconds="${OTOLITH_FUZZ_SECONDS:-45}"
jobs="${OTOLITH_JOBS:-$(nproc)}"
started=$(date +%s)

# -O1 and line tables only, as fuzzing builds usually are: half the compile time of -O2 -g, and
# still the release configuration (NDEBUG) that runs on a rig.
CC=clang CXX=clang++ cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -gline-tables-only -DNDEBUG" \
  "-DCMAKE_C_FLAGS_RELWITHDEBINFO=-O1 -gline-tables-only -DNDEBUG" \
  -DOTOLITH_FUZZ=ON -DOTOLITH_BUILD_BENCHMARKS=OFF "$@"
cmake --build "$build" -j "$jobs" --target otolith_unit_tests otolith_fuzzers
built=$(date +%s)

export ASAN_OPTIONS="halt_on_error=1:abort_on_error=1:detect_leaks=1:strict_string_checks=1"
export UBSAN_OPTIONS="halt_on_error=1:abort_on_error=1:print_stacktrace=1"
echo "sanitize.sh: unit tests under ASan/UBSan"
(cd "$build" && ctest --output-on-failure --timeout 600 -j "$jobs" -L unit)
tested=$(date +%s)

mkdir -p "$build/fuzz-artifacts"
for target in motion_csv config http_api game_telemetry; do
  corpus="$build/fuzz-corpus/$target"  # grows across runs; the seeds in the tree stay as they are
  mkdir -p "$corpus"
  cp -n "$root/tests/fuzz/corpus/$target/"* "$corpus/" 2>/dev/null || true
  echo "sanitize.sh: fuzzing $target for ${seconds} s"
  "$build/otolith_fuzz_$target" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 \
    -max_len=16384 -print_final_stats=1 -artifact_prefix="$build/fuzz-artifacts/$target-" \
    "$corpus" 2>"$build/fuzz-$target.log" || {
    tail -60 "$build/fuzz-$target.log"
    echo "sanitize.sh: the $target fuzzer found a problem (input in $build/fuzz-artifacts/)" >&2
    exit 1
  }
  grep -E '^stat::(number_of_executed_units|average_exec_per_sec|peak_rss_mb)|^#[0-9]+.*DONE' \
    "$build/fuzz-$target.log" | tr '\n' ' '
  echo
done
echo "sanitize.sh: build $((built - started)) s, unit tests $((tested - built)) s, fuzzing $(($(date +%s) - tested)) s"

#!/bin/bash
# The systemd unit's exposure as `systemd-analyze security --offline=true` scores it, on the unit
# rendered in the build tree (the same template and settings as the one installed): fails above
# the limit (issue 26: 2.5; the unhardened unit scored 9.7). Skipped (77) without systemd-analyze.
#   unit_exposure.sh UNIT [LIMIT]
set -uo pipefail
unit="$1" limit="${2:-2.5}"
command -v systemd-analyze >/dev/null || { echo "systemd-analyze not found: skipped"; exit 77; }
# --threshold takes the exposure times ten, as an integer.
threshold=$(awk -v l="$limit" 'BEGIN { printf "%d", l * 10 + 0.5 }')
out=$(systemd-analyze security --offline=true --no-pager --threshold="$threshold" "$unit" 2>&1)
rc=$?
echo "$out" | grep -v '^✓'   # what it still counts against the unit, and the score
score=$(echo "$out" | sed -n 's/.*Overall exposure level for [^:]*: \([0-9.]*\).*/\1/p')
[[ -n "$score" ]] || { echo "no score in the output"; exit 1; }
if ((rc != 0)); then echo "exposure $score is above $limit"; exit 1; fi
echo "exposure $score (limit $limit)"

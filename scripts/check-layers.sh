#!/usr/bin/env bash
# The include graph's rooms: every #include "controllers/…" or "server/…" in controllers/ and
# server/ must point at the file's own room or at a room on a lower layer (docs/design/architecture.md).
# Exit 1 listing every arrow that runs back up (file:line: room -> room), 0 when there is none.
# Bash, git and awk only: CI's fresh machine has nothing more.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"

# Layer of each room, lowest first. A room may include rooms of a strictly lower layer and itself.
# A room is the first two path components (server/dds/ros2/x.hpp is in server/dds).
layers='
controllers/core 0
controllers/frames 1
controllers/lti 1
controllers/qp 1
controllers/riccati 1
controllers/vestibular 2
controllers/kinematics 2
controllers/platform 3
controllers/vehicle 3
controllers/prediction 3
controllers/algorithm 4
controllers/washout 4
controllers/classical 5
controllers/adaptive 5
controllers/optimal 5
controllers/mpc 5
controllers/oracle 5
controllers/nonlinear 6
controllers/registry 7
controllers/supervisor 7
controllers/evaluation 8
server/realtime 20
server/files 20
server/mcap 20
server/cli 20
server/config 21
server/dds 22
server/sessions 23
server/inputs 24
server/serve 25
server/eval 25
server/drive 25
server/http 26
server/tune 26
server/main 30
'

status=0
git ls-files 'controllers/*.cpp' 'controllers/*.hpp' 'server/*.cpp' 'server/*.hpp' |
  xargs awk -v layers="$layers" '
    function room(path,   parts, n) { n = split(path, parts, "/"); return parts[1] "/" parts[2] }
    BEGIN {
      n = split(layers, lines, "\n")
      for (i = 1; i <= n; i++) if (split(lines[i], f, " ") == 2) layer[f[1]] = f[2]
      status = 0
    }
    FNR == 1 {
      from = room(FILENAME)
      if (!(from in layer)) { print FILENAME ": room " from " has no layer in scripts/check-layers.sh" > "/dev/stderr"; status = 1 }
    }
    /^[ \t]*#[ \t]*include[ \t]+"(controllers|server)\// {
      if (!(from in layer)) next
      target = $0
      sub(/^[^"]*"/, "", target); sub(/".*$/, "", target)
      to = room(target)
      if (to == from) next
      if (!(to in layer)) {
        print FILENAME ":" FNR ": includes " target ", whose room " to " has no layer" > "/dev/stderr"; status = 1
      } else if (layer[to] + 0 >= layer[from] + 0) {
        print FILENAME ":" FNR ": " from " (layer " layer[from] ") -> " to " (layer " layer[to] "): " target > "/dev/stderr"
        status = 1
      }
    }
    END {
      if (status == 0) print "check-layers: no include runs back up"
      exit status
    }' || status=1
exit "$status"

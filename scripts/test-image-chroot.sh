#!/usr/bin/env bash
# docker/Dockerfile without Docker: no container engine runs on this project's machines, so this
# script follows the Dockerfile's instructions itself, stage by stage, in a debootstrap'd Debian 12
# root (the clean root scripts/test-package.sh keeps under BUILD_DIR/package-test/base, standing in
# for the pinned debian:12.x-slim image: a minbase bookworm, plus systemd), then checks what the
# runtime stage holds and that it serves:
#   - FROM: a fresh overlay on that root per stage; ARG, ENV, WORKDIR, USER, COPY (from the build
#     context filtered by .dockerignore, or --from a stage), RUN (chroot, /bin/sh -c), and the
#     image settings EXPOSE, HEALTHCHECK, STOPSIGNAL, ENTRYPOINT, CMD (JSON form) recorded.
#   - the runtime stage: the packages it added to the base (none of the toolchain, no -dev
#     package), no sources or build tree or .deb left, the size it adds, the binary stripped, its
#     USER; then ENTRYPOINT + CMD run as that USER in a private network namespace until the
#     HEALTHCHECK command succeeds, and STOPSIGNAL ends it with exit 0.
# What a chroot is not: no image layers or their cache, no cgroup limits, no capabilities or ulimits
# from compose, and the base is debootstrap's minbase rather than the slim image itself.
#
#   scripts/test-image-chroot.sh [BUILD_DIR]     (as root; BUILD_DIR as for test-package.sh)
#   OTOLITH_IMAGE_DEB=path.deb scripts/test-image-chroot.sh   the runtime stage only, the build
#       stage's package replaced by this one (e.g. the one test-package.sh built)
#   OTOLITH_IMAGE_EXTRA_CA=bundle.pem   behind a proxy that re-signs TLS (npm ci in the build stage
#       fails with SELF_SIGNED_CERT_IN_CHAIN otherwise): the CA bundle the RUN commands trust besides
#       Debian's (NODE_EXTRA_CA_CERTS), mounted for each RUN and left out of the layer. A real
#       `docker build` behind such a proxy needs the same (a build secret).
set -euo pipefail
root_dir="$(cd "$(dirname "$0")/.." && pwd)"
build="$(cd "${1:-${OTOLITH_BUILD_DIR:-$root_dir/build}}" && pwd)"
work="$build/package-test"
base="$work/base"
dockerfile="$root_dir/docker/Dockerfile"
started=$(date +%s)
phase_started=$started
phase() { local now; now=$(date +%s); echo "test-image: [$((now - phase_started)) s] $1"; phase_started=$now; }
fail() { echo "test-image: FAILED: $*" >&2; exit 1; }
[[ -f "$root_dir/CMakeLists.txt" && -f "$root_dir/docker/Dockerfile" ]] || fail "run it from the repository ($root_dir is not one)"
if [[ $(id -u) -ne 0 ]]; then
  if command -v sudo >/dev/null; then exec sudo OTOLITH_IMAGE_DEB="${OTOLITH_IMAGE_DEB:-}" OTOLITH_IMAGE_EXTRA_CA="${OTOLITH_IMAGE_EXTRA_CA:-}" "$0" "$build"; fi
  fail "must run as root (chroot, mounts)"
fi
[[ -f "$base/.otolith-base-ready" ]] || fail "no clean Debian 12 root in $base: run scripts/test-package.sh first"
exec 9>"$work/lock"
flock -n 9 || fail "test-package.sh or test-image-chroot.sh already runs on $build"
mkdir -p "$work/apt-archives/partial"

image="$work/image"
stage_mounts=() api=()
unmount_api() {
  local i
  for ((i = ${#api[@]} - 1; i >= 0; i--)); do umount -l "${api[i]}" 2>/dev/null; done
  api=()
}
cleanup() {
  set +e
  unmount_api
  for ((i = ${#stage_mounts[@]} - 1; i >= 0; i--)); do umount -l "${stage_mounts[i]}" 2>/dev/null; done
  stage_mounts=()
}
remove_image() {  # unmount whatever an interrupted run left under $image first; never cross file systems
  awk -v p="$image/" 'index($2, p) == 1 {print $2}' /proc/mounts | sort -r | while read -r m; do umount -l "$m"; done
  rm -rf --one-file-system "$image"
}
trap 'cleanup; remove_image' EXIT
remove_image
mkdir -p "$image"

# The build context: the repository as `docker build .` would send it, .dockerignore applied
# (Docker's rules: patterns relative to the root, `*` within a name, `**` across directories, a
# match excludes everything under it, trailing `/` ignored, `!` re-includes).
context="$image/context"
python3 - "$root_dir" "$context" <<'PY'
import os, re, shutil, sys
src, dst = sys.argv[1], sys.argv[2]
rules = []
for line in open(os.path.join(src, ".dockerignore")):
    line = line.strip()
    if not line or line.startswith("#"):
        continue
    negate = line.startswith("!")
    pat = os.path.normpath(line.lstrip("!").strip("/"))
    rx = ""
    i = 0
    while i < len(pat):
        if pat.startswith("**/", i): rx += "(?:.*/)?"; i += 3
        elif pat.startswith("**", i): rx += ".*"; i += 2
        elif pat[i] == "*": rx += "[^/]*"; i += 1
        elif pat[i] == "?": rx += "[^/]"; i += 1
        else: rx += re.escape(pat[i]); i += 1
    rules.append((negate, re.compile(rx + "$")))
def excluded(rel):
    parts = rel.split("/")
    out = False
    for negate, rx in rules:
        # a pattern matching the path or any directory above it
        if any(rx.match("/".join(parts[:k])) for k in range(1, len(parts) + 1)):
            out = not negate
    return out
n = 0
for dirpath, dirnames, filenames in os.walk(src):
    rel_dir = os.path.relpath(dirpath, src)
    rel_dir = "" if rel_dir == "." else rel_dir + "/"
    dirnames[:] = [d for d in dirnames if not excluded(rel_dir + d)]
    for f in filenames:
        rel = rel_dir + f
        if excluded(rel):
            continue
        os.makedirs(os.path.join(dst, rel_dir), exist_ok=True)
        shutil.copy2(os.path.join(src, rel), os.path.join(dst, rel), follow_symlinks=False)
        n += 1
print(f"test-image: build context {n} files ({src}, .dockerignore applied)")
PY
for must_not in build .git web/node_modules; do
  [[ ! -e "$context/$must_not" ]] || fail ".dockerignore lets $must_not into the context"
done
[[ -f "$context/CMakeLists.txt" && -f "$context/scripts/build.sh" ]] || fail ".dockerignore drops sources"

# The Dockerfile as instructions: continuation lines joined, comments dropped.
mapfile -t instructions < <(sed -e 's/\r$//' "$dockerfile" | awk '
  /^[ \t]*#/ && !cont { next }
  { line = cont ? line " " $0 : $0 }
  /\\$/ { sub(/\\$/, "", line); cont = 1; next }
  { cont = 0; if (line ~ /[^ \t]/) print line; line = "" }')

declare -A arg stage_root
stage="" root="" user=root workdir=/ env_list=() healthcheck="" entrypoint="" cmd="" stopsignal="" stages=()
expand() {  # ${NAME} and $NAME from ARG/ENV
  local s="$1" k
  for k in "${!arg[@]}"; do s="${s//\$\{$k\}/${arg[$k]}}"; s="${s//\$$k/${arg[$k]}}"; done
  printf '%s' "$s"
}
mount_api() {  # for RUN: the kernel's file systems, and a shared apt cache (outside the layer, as
               # the Debian images' docker-clean keeps downloaded .debs out of theirs)
  for m in proc sys dev; do mount --rbind "/$m" "$root/$m" && mount --make-rslave "$root/$m" && api+=("$root/$m"); done
  mount --bind "$work/apt-archives" "$root/var/cache/apt/archives" && api+=("$root/var/cache/apt/archives")
}
deb_override="${OTOLITH_IMAGE_DEB:-}"
for ins in "${instructions[@]}"; do
  keyword="${ins%% *}" rest="${ins#* }"
  keyword="${keyword^^}"
  case "$keyword" in
    ARG)
      name="${rest%%=*}"; value="${rest#*=}"; [[ "$rest" == *=* ]] || value=""
      arg[$name]="$value" ;;
    FROM)
      from=$(expand "${rest%% *}")
      stage=$(sed -n 's/.* [Aa][Ss] \([A-Za-z0-9_-]*\)$/\1/p' <<<"$rest")
      [[ "$from" =~ ^debian:12(\.[0-9]+)?-slim$ ]] || fail "FROM $from: only debian:12.x-slim is emulated"
      [[ "$(cut -d. -f1 "$base/etc/debian_version")" == 12 ]] || fail "the clean root is not Debian 12"
      unmount_api
      root="$image/$stage/root"
      mkdir -p "$image/$stage/upper" "$image/$stage/work" "$root"
      mount -t overlay overlay -o "lowerdir=$base,upperdir=$image/$stage/upper,workdir=$image/$stage/work" "$root" ||
        fail "overlayfs"
      stage_mounts+=("$root")
      stage_root[$stage]="$root"
      stages+=("$stage")
      user=root workdir=/ env_list=() healthcheck="" entrypoint="" cmd="" stopsignal=""
      phase "FROM $from AS $stage (standing in: $(cat "$base/etc/debian_version") minbase)" ;;
    COPY)
      from_stage=""
      if [[ "$rest" == --from=* ]]; then from_stage="${rest%% *}"; from_stage="${from_stage#--from=}"; rest="${rest#* }"; fi
      read -r -a parts <<<"$rest"
      dest="${parts[-1]}"; unset 'parts[-1]'
      [[ "$dest" == /* ]] || dest="$workdir/$dest"
      if [[ -n "$from_stage" ]]; then
        if [[ -n "$deb_override" && "$from_stage" == build ]]; then
          mkdir -p "$root$dest"; cp "$deb_override" "$root$dest/"
          echo "  COPY --from=build: replaced by $deb_override (OTOLITH_IMAGE_DEB)"
          continue
        fi
        src_root="${stage_root[$from_stage]:-}"
        [[ -n "$src_root" ]] || fail "COPY --from=$from_stage: no such stage"
      else
        src_root="$context"
      fi
      for p in "${parts[@]}"; do
        shopt -s nullglob
        matches=("$src_root"/$p)
        shopt -u nullglob
        ((${#matches[@]})) || fail "COPY $p: nothing matches"
        for m in "${matches[@]}"; do
          if [[ "$dest" == */ || ${#matches[@]} -gt 1 || ${#parts[@]} -gt 1 ]]; then mkdir -p "$root$dest"; fi
          if [[ -d "$m" ]]; then mkdir -p "$root$dest"; cp -a "$m/." "$root$dest/"; else
            if [[ -d "$root$dest" ]]; then cp -a "$m" "$root$dest/"; else mkdir -p "$(dirname "$root$dest")"; cp -a "$m" "$root$dest"; fi
          fi
        done
      done
      echo "  COPY ${from_stage:+--from=$from_stage }${parts[*]} $dest" ;;
    RUN)
      if [[ -n "$deb_override" && "$stage" == build ]]; then echo "  RUN skipped (the build stage, OTOLITH_IMAGE_DEB)"; continue; fi
      mount_api
      env_args=(PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin HOME=/root "${env_list[@]}")
      if [[ -n "${OTOLITH_IMAGE_EXTRA_CA:-}" ]]; then
        mkdir -p "$image/ca" && touch "$image/ca/extra-ca.pem"
        mkdir -p "$root/run/otolith-build-ca" && mount --bind "$image/ca" "$root/run/otolith-build-ca" && api+=("$root/run/otolith-build-ca")
        cp "$OTOLITH_IMAGE_EXTRA_CA" "$image/ca/extra-ca.pem"
        env_args+=(NODE_EXTRA_CA_CERTS=/run/otolith-build-ca/extra-ca.pem)
      fi
      userspec=()
      [[ "$user" == root ]] || userspec=(--userspec="$user:$user")
      echo "  RUN ${rest:0:110}$([[ ${#rest} -gt 110 ]] && echo ...)"
      chroot "${userspec[@]}" "$root" /usr/bin/env -i "${env_args[@]}" /bin/sh -c "cd '$workdir' && $rest" \
        >"$image/$stage.run.log" 2>&1 || { tail -30 "$image/$stage.run.log"; fail "RUN in stage $stage (log: $image/$stage.run.log)"; }
      unmount_api
      rmdir "$root/run/otolith-build-ca" 2>/dev/null || true
      phase "RUN done" ;;
    ENV) env_list+=("$(expand "$rest")") ;;
    WORKDIR) workdir="$rest"; mkdir -p "$root$workdir" ;;
    USER) user="$rest" ;;
    EXPOSE) echo "  EXPOSE $rest" ;;
    HEALTHCHECK) healthcheck="${rest#*CMD }" ;;
    STOPSIGNAL) stopsignal="$rest" ;;
    ENTRYPOINT) entrypoint="$rest" ;;
    CMD) cmd="$rest" ;;
    *) fail "instruction $keyword is not emulated" ;;
  esac
done
[[ "${stages[-1]}" == runtime ]] || fail "the last stage is ${stages[-1]}, expected runtime"
runtime="${stage_root[runtime]}"

# --- The runtime stage's contents --------------------------------------------------------------
added=$(comm -13 <(chroot "$base" dpkg-query -W -f='${Package}\n' | sort) <(chroot "$runtime" dpkg-query -W -f='${Package}\n' | sort))
echo "  packages the runtime stage adds ($(wc -l <<<"$added")): $(tr '\n' ' ' <<<"$added")"
toolchain=$(grep -E '^(gcc|g\+\+|cpp|clang|cmake|ninja-build|make|git|nodejs|npm|fastddsgen|build-essential|gfortran)(-[0-9.]+)?$|-dev$' <<<"$added" || true)
[[ -z "$toolchain" ]] || fail "the runtime stage holds build packages: $toolchain"
grep -qx otolith <<<"$added" || fail "the otolith package is not installed"
for p in /src /build; do [[ ! -e "$runtime$p" ]] || fail "$p is in the runtime stage"; done
[[ -z "$(ls "$runtime"/tmp/*.deb 2>/dev/null)" ]] || fail "the .deb is left in /tmp"
[[ -z "$(ls -A "$runtime/var/lib/apt/lists" 2>/dev/null | grep -v '^lock$\|^partial$\|^auxfiles$')" ]] || fail "apt lists left in the image"
if readelf -S "$runtime/usr/bin/otolith" | grep -qE '\.symtab|\.debug_info'; then fail "the binary is not stripped"; fi
layer_kb=$(du -sk "$image/runtime/upper" | cut -f1)
echo "  the runtime stage adds $((layer_kb / 1024)) MB to the base; /usr/bin/otolith $(du -k "$runtime/usr/bin/otolith" | cut -f1) kB, stripped"
[[ "$user" != root ]] || fail "the runtime stage runs as root"
chroot "$runtime" getent passwd "$user" >/dev/null || fail "USER $user does not exist in the runtime stage"
echo "  USER $user, WORKDIR $workdir, STOPSIGNAL ${stopsignal:-SIGTERM}, ENTRYPOINT $entrypoint, CMD $cmd"
phase "runtime stage checked"

# --- It serves: ENTRYPOINT + CMD as USER, HEALTHCHECK until it passes, STOPSIGNAL -----------------
json_args() { python3 -c 'import json,shlex,sys; print(" ".join(shlex.quote(a) for a in json.loads(sys.argv[1])))' "$1"; }
[[ "$entrypoint" == \[* && "$cmd" == \[* && "$healthcheck" == \[* ]] || fail "ENTRYPOINT, CMD and HEALTHCHECK must be JSON arrays"
run_line="$(json_args "$entrypoint") $(json_args "$cmd")"
health_line="$(json_args "$healthcheck")"
signal="${stopsignal:-SIGTERM}"
mount_api
unshare -n bash -c '
  root=$1 user=$2 workdir=$3 run=$4 health=$5 signal=$6 out=$7
  ip link set lo up
  as_user() { exec chroot "$root" /usr/bin/env -i PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin HOME="$workdir" \
                setpriv --reuid="$user" --regid="$user" --init-groups /bin/sh -c "cd \"$workdir\" && exec $1"; }
  as_user "$run" >"$out/serve.log" 2>&1 &
  S=$!
  trap "kill -KILL $S 2>/dev/null" EXIT   # never left running, whatever happens below
  healthy=1
  for i in $(seq 1 60); do
    if (as_user "$health") >/dev/null 2>&1; then healthy=0; echo "healthy after $i tries" >"$out/health"; break; fi
    sleep 0.5
  done
  kill -s "${signal#SIG}" $S; wait $S; echo $? >"$out/exit"
  exit $healthy' _ "$runtime" "$user" "$workdir" "$run_line" "$health_line" "$signal" "$image" ||
  { cat "$image/serve.log"; fail "HEALTHCHECK never passed"; }
[[ "$(cat "$image/exit")" == 0 ]] || { cat "$image/serve.log"; fail "exit $(cat "$image/exit") on $signal"; }
echo "  ENTRYPOINT+CMD as $user: HEALTHCHECK passed ($(cat "$image/health")); $signal: exit 0"
phase "image served"
echo "test-image: passed in $(($(date +%s) - started)) s"

#!/bin/bash
# The install rules (cmake/packaging.cmake) as the package uses them: `cmake --install BUILD
# --prefix /usr` into a scratch DESTDIR, then every file where the Debian layout wants it, the
# unit rendered with those paths and naming installed documentation, and the installed
# configuration equal to config/otolith.yaml but for http.sessions_dir, and loading.
#   check_install.sh BUILD SOURCE
set -euo pipefail
build="$1" source="$2"
dest=$(mktemp -d "${TMPDIR:-/tmp}/otolith-install-check.XXXXXX")
trap 'rm -rf "$dest"' EXIT
fail() { echo "check_install: $*" >&2; exit 1; }

DESTDIR="$dest" cmake --install "$build" --prefix /usr >/dev/null
for f in /usr/bin/otolith /etc/otolith/otolith.yaml /etc/otolith/dds-loopback.xml /etc/otolith/dds-same-host-shm.xml \
         /etc/otolith/dds-rig.xml /lib/systemd/system/otolith.service /usr/share/doc/otolith/README.md \
         /usr/share/doc/otolith/installing.md /usr/share/doc/otolith/copyright; do
  [[ -f "$dest$f" ]] || fail "$f not installed"
done
if [[ -f "${source}/CHANGELOG.md" && ! -f "${dest}/usr/share/doc/otolith/CHANGELOG.md" ]]; then
  fail "CHANGELOG.md exists but is not installed"
fi
[[ -z "$(find "$dest/usr" -path '*/etc/*' -print -quit)" ]] || fail "files under /usr/etc: $(find "$dest/usr" -path '*/etc/*')"

unit="$dest/lib/systemd/system/otolith.service"
grep -qx 'ExecStart=/usr/bin/otolith serve --config /etc/otolith/otolith.yaml' "$unit" || fail "ExecStart: $(grep ExecStart= "$unit")"
grep -qx 'ReadWritePaths=/etc/otolith' "$unit" || fail "ReadWritePaths: $(grep ReadWritePaths= "$unit")"
docs=$(sed -n 's/^Documentation=//p' "$unit")
[[ -n "$docs" ]] || fail "no Documentation= in the unit"
for uri in $docs; do
  [[ "$uri" == file://* ]] || continue
  [[ -f "$dest${uri#file://}" ]] || fail "Documentation=$uri is not installed"
done

# The installed configuration: one line differs, and it names the unit's state directory.
diff_lines=$(diff "$source/config/otolith.yaml" "$dest/etc/otolith/otolith.yaml" | grep -c '^[<>]' || true)
[[ "$diff_lines" == 2 ]] || fail "installed otolith.yaml differs from config/otolith.yaml in more than one line:
$(diff "$source/config/otolith.yaml" "$dest/etc/otolith/otolith.yaml")"
grep -q '^  sessions_dir: /var/lib/otolith/sessions ' "$dest/etc/otolith/otolith.yaml" || fail "sessions_dir not under /var/lib/otolith"
grep -qx 'StateDirectory=otolith' "$unit" || fail "the unit's StateDirectory is not otolith"
# It loads (every field validated), its DDS profile found beside it.
"$dest/usr/bin/otolith" kinematics --config "$dest/etc/otolith/otolith.yaml" >/dev/null || fail "the installed configuration does not load"
echo "check_install: $(find "$dest" -type f | wc -l) files in the Debian layout; unit, documentation and configuration consistent"

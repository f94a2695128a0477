#!/usr/bin/env bash
# Checks that every tracked C++ source is formatted by .clang-format (ctest format.clang_format,
# label static). Exit 1 naming each file clang-format would change and the command that fixes it.
# Needs clang-format (Debian 12: clang-format 14, scripts/install-deps.sh --test).
set -euo pipefail
root="$(cd "${1:-$(dirname "$0")/..}" && pwd)"
cd "$root"
if ! command -v clang-format >/dev/null; then
  echo "check-format: clang-format not found (apt-get install clang-format, or scripts/install-deps.sh --test)" >&2
  exit 2
fi
# The tracked sources when this is a git checkout, otherwise every source under the rooms.
if git -C "$root" rev-parse --is-inside-work-tree >/dev/null 2>&1; then
  mapfile -t files < <(git ls-files '*.cpp' '*.hpp' '*.h')
else
  mapfile -t files < <(find controllers server tests -name '*.cpp' -o -name '*.hpp' -o -name '*.h' | sort)
fi
# One clang-format for all files; each file it would change appears as "file:line:col: error: …".
mapfile -t bad < <(clang-format --style=file --dry-run --Werror "${files[@]}" 2>&1 >/dev/null |
                   sed -n 's/^\([^:]*\):[0-9]*:[0-9]*: error: .*/\1/p' | sort -u)
if ((${#bad[@]})); then
  printf 'check-format: not formatted: %s\n' "${bad[@]}" >&2
  echo "check-format: fix with: clang-format -i --style=file ${bad[*]}" >&2
  exit 1
fi
echo "check-format: ${#files[@]} sources formatted ($(clang-format --version | head -1))"

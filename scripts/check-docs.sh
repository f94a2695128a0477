#!/usr/bin/env bash
# Checks that the repository's documentation citations resolve (ctest docs.citations, label static).
#   scripts/check-docs.sh [ROOT]          (default: the repository this script is in)
# Fails (exit 1), naming file and line, on
#   - a citation of a *.md file in a tracked text file (code, tests, scripts, configuration, web
#     files, markdown outside docs/) that exists neither relative to the citing file nor relative to
#     ROOT, or whose #anchor is not a heading of that file;
#   - a relative link in README.md, CHANGELOG.md or docs/**/*.md whose target does not exist, or whose
#     #anchor is not a heading of the target (of the page itself for a bare #anchor);
#   - a bare reference to algorithms.md or interfaces.md, the documents that lived outside the
#     repository before docs/ (cite the docs/ page that carries the section instead).
# Anchors are made from headings as GitHub makes them: lower case, every character but letters,
# digits, spaces, '-' and '_' dropped, spaces to '-', a repeated heading suffixed -1, -2, ... Only
# ASCII letters are kept here (GitHub keeps other letters too), so an anchor on a heading with
# non-ASCII letters fails this check: keep cited headings ASCII.
# Files in PENDING may be linked before they exist (another change adds them): a note while they
# are absent, checked like any other once they exist.
# Bash, grep, awk and coreutils only: CI's fresh machine may have no Python.
set -uo pipefail
export LC_ALL=C

root="$(cd "${1:-$(dirname "$0")/..}" && pwd)"
cd "$root" || exit 2
self="scripts/check-docs.sh"
pending=""  # space-separated

work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

# Every file of the tree (tracked and untracked, not ignored), and the text files among them.
if git rev-parse --is-inside-work-tree >/dev/null 2>&1; then
  { git ls-files; git ls-files --others --exclude-standard; } | sort -u >"$work/all"
else
  find . -type f ! -path './.git/*' ! -path './build*' ! -path '*/node_modules/*' | sed 's|^\./||' | sort >"$work/all"
fi
grep -vxF -e "$self" "$work/all" | grep -vE '\.(png|jpg|ico)$|package-lock\.json$' | while IFS= read -r f; do
  [[ -f "$f" ]] && printf '%s\0' "$f"
done | xargs -0 -r grep -Il '' >"$work/text"
grep -E '\.md$' "$work/text" >"$work/markdown"
grep -E '^(README\.md|CHANGELOG\.md|docs/.*\.md)$' "$work/markdown" >"$work/pages"
# Files scanned for citations: every text file but the pages, whose links are checked instead.
grep -vxF -f "$work/pages" "$work/text" >"$work/cited" || true

# Anchors of every markdown page: "path<TAB>anchor".
tr '\n' '\0' <"$work/markdown" | xargs -0 -r awk '
  FNR == 1 { fenced = 0; delete seen }
  /^(```|~~~)/ { fenced = !fenced; next }
  fenced { next }
  /^##*[ \t]/ {
    h = $0
    level = match(h, /[^#]/) - 1
    if (level > 6) next
    sub(/^#+[ \t]+/, "", h); sub(/[ \t]+#+[ \t]*$/, "", h); sub(/[ \t]+$/, "", h)
    h = tolower(h)
    gsub(/[^a-z0-9 _-]/, "", h)
    gsub(/ /, "-", h)
    n = seen[h]++
    print FILENAME "\t" (n ? h "-" n : h)
  }' >"$work/anchors"

# Citations of *.md files outside the pages: "file<TAB>line<TAB>citation<TAB>cite".
tr '\n' '\0' <"$work/cited" | xargs -0 -r awk '{
  line = $0
  while (match(line, /[A-Za-z0-9_.\/-]*[A-Za-z0-9_-]\.md(#[A-Za-z0-9_-]+)?/)) {
    hit = substr(line, RSTART, RLENGTH)
    before = RSTART > 1 ? substr(line, RSTART - 1, 1) : ""
    line = substr(line, RSTART + RLENGTH)
    if (substr(hit, 1, 1) == "/") continue          # an absolute path (an installed file)
    if (before == "@" || before == ":") continue    # inside a URL or a template
    print FILENAME "\t" FNR "\t" hit "\tcite"
  }
}' >"$work/refs"

# Relative links of the pages: "file<TAB>line<TAB>target<TAB>link".
tr '\n' '\0' <"$work/pages" | xargs -0 -r awk '
  FNR == 1 { fenced = 0 }
  /^(```|~~~)/ { fenced = !fenced; next }
  fenced { next }
  {
    line = $0
    gsub(/`[^`]*`/, "", line)                        # no links inside code spans
    while (match(line, /\]\([^) \t]+([ \t]+"[^"]*")?\)/)) {
      t = substr(line, RSTART + 2, RLENGTH - 3)
      line = substr(line, RSTART + RLENGTH)
      sub(/[ \t].*$/, "", t)
      if (t ~ /^[a-zA-Z][a-zA-Z0-9+.-]*:/) continue   # http:, https:, mailto:, ...
      print FILENAME "\t" FNR "\t" t "\tlink"
    }
  }' >>"$work/refs"

# Resolve them all.
awk -F '\t' -v pending="$pending" '
  function normal(p,   n, parts, out, i, k) {      # "a/b/../c/./d" -> "a/c/d"
    n = split(p, parts, "/"); k = 0
    for (i = 1; i <= n; i++) {
      if (parts[i] == "" || parts[i] == ".") continue
      if (parts[i] == "..") { if (k > 0) k--; else out[++k] = ".."; continue }
      out[++k] = parts[i]
    }
    p = ""
    for (i = 1; i <= k; i++) p = p (i > 1 ? "/" : "") out[i]
    return p
  }
  function dir(p) { return p ~ /\// ? substr(p, 1, match(p, /\/[^\/]*$/) - 1) : "" }
  function join(d, p) { return d == "" ? p : d "/" p }
  FILENAME == ARGV[1] { exists[$1] = 1; n = split($1, parts, "/"); d = ""
                        for (i = 1; i < n; i++) { d = join(d, parts[i]); exists[d] = 1 }
                        next }
  FILENAME == ARGV[2] { anchor[$1 "#" $2] = 1; next }
  {
    file = $1; line = $2; ref = $3; kind = $4
    path = ref; frag = ""
    if (index(ref, "#")) { path = substr(ref, 1, index(ref, "#") - 1); frag = substr(ref, index(ref, "#") + 1) }
    target = ""
    if (path == "") target = file
    else {
      a = normal(join(dir(file), path)); b = normal(path)
      if (a in exists) target = a
      else if (kind == "cite" && (b in exists)) target = b
    }
    if (target == "") {
      if (index(" " pending " ", " " a " ") || (kind == "cite" && index(" " pending " ", " " b " "))) {
        printf "note: %s:%s: %s is pending (another change adds it)\n", file, line, path
        next
      }
      printf "%s:%s: %s %s: no such file in the repository\n", file, line,
             kind == "cite" ? "dangling citation" : "broken link", ref
      bad++
      next
    }
    if (frag != "") {
      if (target !~ /\.md$/) { printf "%s:%s: %s: an anchor into %s, which is not a markdown page\n", file, line, ref, target; bad++ }
      else if (!((target "#" frag) in anchor)) { printf "%s:%s: %s: %s has no heading with the anchor #%s\n", file, line, ref, target, frag; bad++ }
    }
  }
  END { exit bad > 0 }' "$work/all" "$work/anchors" "$work/refs"
status=$?

# Bare references to the documents that lived outside the repository.
if tr '\n' '\0' <"$work/text" | xargs -0 -r grep -nHE '(^|[^A-Za-z0-9_./-])(algorithms|interfaces)\.md' \
     | sed -E 's/^([^:]*:[0-9]+):.*$/\1: bare reference to a document outside the repository (algorithms.md or interfaces.md): cite the docs\/ page that carries it/' \
     | grep .; then
  status=1
fi

if ((status != 0)); then
  echo "check-docs: FAILED (each line above names the file and line)"
  exit 1
fi
echo "check-docs: $(grep -c 'cite$' "$work/refs") citations and $(grep -c 'link$' "$work/refs") links resolve"

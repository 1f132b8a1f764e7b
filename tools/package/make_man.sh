#!/usr/bin/env bash
# A manual page from the program's own --help and --version (help2man), gzipped as Debian installs them.
# usage: make_man.sh OUT.gz SECTION PROGRAM 'SHORT DESCRIPTION' [INCLUDE.h2m] [README.md]
#   INCLUDE.h2m: help2man's extra sections ([FILES], [SEE ALSO], ...);
#   README.md: its "## Configuration" table (| `key` | default | meaning |) becomes the CONFIGURATION section, so
#   the page lists the keys the daemon's reference lists.
set -euo pipefail
out="$1" section="$2" prog="$3" name="$4" include="${5:-}" readme="${6:-}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
args=(--no-info --section="$section" --name="$name" --output="$work/page")
: >"$work/include.h2m"
[ -n "$include" ] && cat "$include" >>"$work/include.h2m"
if [ -n "$readme" ]; then
  {
    echo '[CONFIGURATION]'
    echo 'One \fIkey\fR = \fIvalue\fR a line; a line starting with # is a comment. An unknown key, a key given twice'
    echo 'or a bad value stops legcald with the file, line and key named;'
    echo '.B legcald \-\-check\-config'
    echo 'prints the effective configuration. The keys, with their defaults:'
    awk -F'|' '
      /^## Configuration/ { on = 1; next }
      /^## / { on = 0 }
      on && /^\| `/ {
        key = $2; def = $3; what = $4
        for (i = 5; i < NF; i++) what = what "|" $i
        gsub(/`/, "", key); gsub(/`/, "", def); gsub(/`/, "", what)
        gsub(/^ +| +$/, "", key); gsub(/^ +| +$/, "", def); gsub(/^ +| +$/, "", what)
        gsub(/\\/, "\\\\", def); gsub(/\\/, "\\\\", what)
        gsub(/-/, "\\-", key)
        print ".TP"; print ".B " key; print what " (default: " def ")"
      }' "$readme"
  } >>"$work/include.h2m"
fi
[ -s "$work/include.h2m" ] && args+=(--include="$work/include.h2m")
# Run by its bare name, so the usage line help2man copies says "legcald", not the build path.
PATH="$(dirname "$prog"):$PATH" help2man "${args[@]}" "$(basename "$prog")"
gzip -9n <"$work/page" >"$out.tmp"
mv "$out.tmp" "$out"

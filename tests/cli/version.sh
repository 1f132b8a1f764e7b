#!/usr/bin/env bash
# Every program answers --version with "NAME VERSION" on one line and exit 0, VERSION being the project's
# (project(legcal VERSION ...)). usage: version.sh VERSION PROGRAM...
set -euo pipefail
version="$1"
shift
fail=0
for prog in "$@"; do
  name="$(basename "$prog")"
  rc=0
  out="$("$prog" --version 2>&1)" || rc=$?
  if [ "$rc" -ne 0 ] || [ "$out" != "$name $version" ]; then
    echo "FAIL: $name --version: exit $rc, printed '$out' (want '$name $version')" >&2
    fail=1
  else
    echo "ok: $out"
  fi
done
exit "$fail"

#!/usr/bin/env bash
# ctest wrapper: runs one libFuzzer target for a bounded time on a scratch copy of its committed seed corpus, and
# prints the executions reached. Skips (77) when the target is not built (the debug preset builds them).
# usage: run_fuzz.sh TARGET [--bin PATH] [SECONDS]     PATH default: build/debug/tests/fuzz/TARGET
set -u
target="$1"
shift
root="$(cd "$(dirname "$0")/../.." && pwd)"
bin="$root/build/debug/tests/fuzz/$target"
seconds="${LEGCAL_FUZZ_SECONDS:-5}"
while [ $# -gt 0 ]; do
  case "$1" in
    --bin) bin="$2"; shift 2 ;;
    *) seconds="$1"; shift ;;
  esac
done
if [ ! -x "$bin" ]; then
  echo "$bin not built: build the debug preset first (tools/run build debug)"
  exit 77
fi
seeds="$root/tests/fuzz/corpus/$target"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
# New inputs go to the scratch directory (first argument); the committed seeds are only read.
"$bin" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=1024 -print_final_stats=1 \
  -artifact_prefix="$work/" "$work" "$seeds" >"$work/log" 2>&1
rc=$?
execs="$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$work/log" | grep -o '[0-9]*$')"
if [ "$rc" -ne 0 ]; then
  tail -n 60 "$work/log"
  for a in "$work"/crash-* "$work"/leak-* "$work"/timeout-* "$work"/oom-*; do
    [ -f "$a" ] && { echo "reproducer ($a):"; od -An -tx1 "$a" | head -n 20; }
  done
  echo "$target: FAILED after ${execs:-?} executions (exit $rc)"
  exit 1
fi
# libFuzzer's last status line: cov = coverage points (edges) reached, ft = features; corp = corpus entries.
cov="$(grep -o 'cov: [0-9]*' "$work/log" | tail -n 1 | grep -o '[0-9]*$')"
ft="$(grep -o 'ft: [0-9]*' "$work/log" | tail -n 1 | grep -o '[0-9]*$')"
echo "$target: ${execs:-?} executions in ${seconds} s, coverage ${cov:-?} edges (${ft:-?} features), no finding"

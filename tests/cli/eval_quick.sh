#!/usr/bin/env bash
# `legcal-lab eval --quick` through the real CLI: it finishes, writes the report, the raw results and the figures.
set -euo pipefail
bin="$1"
dir="$(mktemp -d)"
trap 'rm -rf "$dir"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

# One configuration per type and the realistic condition's quick subset: this checks the CLI and the report, not the
# statistics (Eval.*, EvalRealistic.* and tools/run eval do).
"$bin" eval --quick --configurations 1 --out "$dir/out" >"$dir/stdout.txt" 2>"$dir/stderr.txt" || fail "eval exited $?: $(cat "$dir/stderr.txt")"
for f in report.md results.json; do
  [ -s "$dir/out/$f" ] || fail "no $f"
done
for section in '## Realistic condition' '### All motions' '## Targets' '## Table 1' '## Fig. 5, paper' '## Fig. 5, mems_drift' '## Fig. 4' '## Fig. 6'; do
  grep -qF "$section" "$dir/out/report.md" || fail "report lacks '$section'"
done
grep -q '^targets:' "$dir/stdout.txt" || fail "no target summary on stdout"
grep -q '100%' "$dir/stderr.txt" || fail "no progress reached 100%"
if command -v gnuplot >/dev/null; then
  for png in fig4 fig5_paper fig5_mems fig5_mems_drift fig5_mems_fused fig6; do
    [ -s "$dir/out/$png.png" ] || fail "no $png.png"
    head -c 4 "$dir/out/$png.png" | grep -q 'PNG' || fail "$png.png is not a PNG"
  done
fi

# A directory that cannot be created is an error with a message, not a crash.
rc=0
"$bin" eval --quick --no-plots --out /proc/legcal-cannot-exist 2>"$dir/err.txt" || rc=$?
[ "$rc" -eq 2 ] || fail "unwritable --out exited $rc, expected 2"
grep -q 'cannot create' "$dir/err.txt" || fail "no message for the unwritable directory"
echo "eval --quick: ok"

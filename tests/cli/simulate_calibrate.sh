#!/usr/bin/env bash
# End to end through the real CLI: simulate, calibrate, check the result file and the exit codes.
set -euo pipefail
bin="$1"
dir="$(mktemp -d)"
trap 'rm -rf "$dir"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

"$bin" simulate --type 0 --seed 3 --duration 20 --rate 100 --out "$dir/rec.csv" --truth "$dir/truth.json" >/dev/null
"$bin" calibrate --input "$dir/rec.csv" --json "$dir/result.json" >"$dir/summary.txt" || fail "calibrate exited $?"
grep -q '"status": "ok"' "$dir/result.json" || fail "status not ok"
for key in method l_mA l_mB l_nB l_nC std hip_axis_B knee_axis_B knee_axis_C excitation iterations final_cost; do
  grep -q "\"$key\"" "$dir/result.json" || fail "result lacks $key"
done
grep -q 'l_mA' "$dir/summary.txt" || fail "no human summary"
"$bin" compare "$dir/result.json" "$dir/truth.json" | grep -q 'RMSE' || fail "compare printed no RMSE"

# Bad input: a clear message with the line number, exit 1, and no result file.
{ head -n 5 "$dir/rec.csv"; echo "0.5,nan"; } >"$dir/bad.csv"
rc=0
"$bin" calibrate --input "$dir/bad.csv" --json "$dir/bad.json" 2>"$dir/err.txt" || rc=$?
[ "$rc" -eq 1 ] || fail "bad input exited $rc, expected 1"
grep -q 'bad.csv:6:' "$dir/err.txt" || fail "error does not name line 6: $(cat "$dir/err.txt")"
[ ! -e "$dir/bad.json" ] || fail "a result file was written for bad input"

# A method that needs orientations on a recording without them (and without mag, so they cannot be fused).
"$bin" simulate --type 0 --seed 3 --duration 20 --no-orientation --no-mag --out "$dir/noq.csv" --truth "$dir/t2.json" >/dev/null
rc=0
"$bin" calibrate --input "$dir/noq.csv" --method relative 2>"$dir/err2.txt" || rc=$?
[ "$rc" -eq 1 ] || fail "relative without orientation exited $rc"
grep -q 'needs orientations' "$dir/err2.txt" || fail "no orientation message"
"$bin" calibrate --input "$dir/noq.csv" --method seel-corrected --json "$dir/seel.json" >/dev/null || fail "seel without orientation failed"
echo "cli: all checks passed"

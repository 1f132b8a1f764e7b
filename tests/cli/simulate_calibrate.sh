#!/usr/bin/env bash
# End to end through the real CLI: simulate, calibrate, check the result file and the exit codes.
set -euo pipefail
bin="$1"  # legcal
lab="$2"  # legcal-lab (simulate, bench)
dir="$(mktemp -d)"
trap 'rm -rf "$dir"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
# The default pipeline on this exact-kinematics recording (type 0, seed 3, 20 s): RMSE 0.56 mm against the truth
# (release and debug builds alike); the bound is a fifth above it.
RMSE_BOUND_MM=0.7

"$lab" simulate --type 0 --seed 3 --duration 20 --rate 100 --out "$dir/rec.csv" --truth "$dir/truth.json" >/dev/null
"$bin" calibrate --input "$dir/rec.csv" --json "$dir/result.json" >"$dir/summary.txt" || fail "calibrate exited $?"
grep -q '"status": "ok"' "$dir/result.json" || fail "status not ok"
for key in method l_mA l_mB l_nB l_nC std hip_axis_B knee_axis_B knee_axis_C excitation iterations final_cost; do
  grep -q "\"$key\"" "$dir/result.json" || fail "result lacks $key"
done
grep -q 'l_mA' "$dir/summary.txt" || fail "no human summary"
# The values: four lever arms of three finite numbers, shorter than the physical bound (0.6 m), and against the
# simulator's truth an RMSE that the default pipeline reaches on this exact-kinematics recording.
python3 - "$dir/result.json" <<'PY' || fail "result values: $(cat "$dir/result.json")"
import json, math, sys
r = json.load(open(sys.argv[1]))
for k in ("l_mA", "l_mB", "l_nB", "l_nC"):
    v = r[k]
    assert len(v) == 3 and all(math.isfinite(x) for x in v), k
    assert 0.0 < math.sqrt(sum(x * x for x in v)) < 0.6, k
PY
"$bin" compare "$dir/result.json" "$dir/truth.json" >"$dir/compare.txt" || fail "compare exited $?"
rmse=$(sed -n 's/^RMSE over the 4 vectors: \([0-9.]*\) mm.*/\1/p' "$dir/compare.txt")
python3 -c "import sys; sys.exit(0 if 0 < float('${rmse:-nan}') < ${RMSE_BOUND_MM} else 1)" ||
  fail "RMSE against the truth ${rmse:-missing} mm (bound ${RMSE_BOUND_MM} mm): $(cat "$dir/compare.txt")"

# Bad input: a clear message with the line number, exit 1, and no result file.
{ head -n 5 "$dir/rec.csv"; echo "0.5,nan"; } >"$dir/bad.csv"
rc=0
"$bin" calibrate --input "$dir/bad.csv" --json "$dir/bad.json" 2>"$dir/err.txt" || rc=$?
[ "$rc" -eq 1 ] || fail "bad input exited $rc, expected 1"
grep -q 'bad.csv:6:' "$dir/err.txt" || fail "error does not name line 6: $(cat "$dir/err.txt")"
[ ! -e "$dir/bad.json" ] || fail "a result file was written for bad input"

# A method that needs orientations on a recording without them (and without mag, so they cannot be fused).
"$lab" simulate --type 0 --seed 3 --duration 20 --no-orientation --no-mag --out "$dir/noq.csv" --truth "$dir/t2.json" >/dev/null
rc=0
"$bin" calibrate --input "$dir/noq.csv" --method relative 2>"$dir/err2.txt" || rc=$?
[ "$rc" -eq 1 ] || fail "relative without orientation exited $rc"
grep -q 'needs orientations' "$dir/err2.txt" || fail "no orientation message"
"$bin" calibrate --input "$dir/noq.csv" --method seel-corrected --json "$dir/seel.json" >/dev/null || fail "seel without orientation failed"
echo "cli: all checks passed"

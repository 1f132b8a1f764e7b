#!/usr/bin/env bash
# Bad input at the CLI's boundary: each spoiled recording gives exit 1, a message that says what is wrong (and,
# for the CSV reader's cases, the line), and no result file. One good recording is spoiled in each way in turn.
set -euo pipefail
bin="$1"  # legcal
lab="$2"  # legcal-lab (simulate, bench)
dir="$(mktemp -d)"
trap 'rm -rf "$dir"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

"$lab" simulate --type 0 --seed 5 --duration 20 --rate 100 --out "$dir/good.csv" --truth "$dir/truth.json" >/dev/null
"$bin" calibrate --input "$dir/good.csv" --json "$dir/good.json" --quiet || fail "the unspoiled recording failed"

# spoil NAME PYTHON: writes $dir/NAME.csv from good.csv; PYTHON edits `rows` (lists of strings, header first).
spoil() {
  python3 - "$dir/good.csv" "$dir/$1.csv" "$2" <<'PY'
import sys
src, dst, code = sys.argv[1:4]
lines = open(src).read().splitlines()
comments = [l for l in lines if l.startswith("#")]
rows = [l.split(",") for l in lines if not l.startswith("#")]
col = {name: i for i, name in enumerate(rows[0])}
exec(code)
with open(dst, "w") as f:
    f.write("\n".join(comments + [",".join(r) for r in rows]) + "\n")
PY
}

spoil nan 'rows[300][col["B_gyr_y"]] = "nan"'
spoil inf 'rows[40][col["C_acc_z"]] = "-inf"'
spoil backwards 'rows[500][0], rows[501][0] = rows[501][0], rows[500][0]'
spoil empty 'rows = rows[:1]'
spoil no_shank 'keep = [i for i, n in enumerate(rows[0]) if not n.startswith("C_")]
rows = [[r[i] for i in keep] for r in rows]'
spoil acc_in_g 'for r in rows[1:]:
    for a in "xyz":
        r[col["A_acc_" + a]] = repr(float(r[col["A_acc_" + a]]) / 9.80665)'
spoil gyr_in_dps 'for r in rows[1:]:
    for a in "xyz":
        r[col["B_gyr_" + a]] = repr(float(r[col["B_gyr_" + a]]) * 57.29577951308232)'
# 2000 dps on B's x axis for five samples: a sensor at its range, the movement clipped.
spoil saturated 'for r in rows[700:705]:
    r[col["B_gyr_x"]] = "34.906585"'
# 1901 samples a second apart: a forgotten half-hour recording (at rest, so every other check passes).
spoil huge 'first = rows[1]
rows = rows[:1] + [[str(float(k))] + first[1:] for k in range(1901)]'

# Readable, but not enough for the preprocessing: exit 3, the cause in the JSON's status (checked below).
spoil too_short 'rows = rows[:301]'
spoil rate_too_low 'rows = rows[:1] + rows[1::5]'

# name, exit code, text the error must contain
cases=(
  "nan|1|nan.csv:"
  "inf|1|non-finite"
  "backwards|1|time does not increase"
  "empty|1|no data rows"
  "no_shank|1|no IMU C"
  "acc_in_g|1|looks like it is in g"
  "gyr_in_dps|1|looks like it is in deg/s"
  "saturated|1|B gyr_x: saturated, 5 samples"
  "huge|1|longer than the 1800 s"
)
for c in "${cases[@]}"; do
  IFS='|' read -r name want text <<<"$c"
  rc=0
  "$bin" calibrate --input "$dir/$name.csv" --json "$dir/$name.json" >"$dir/$name.out" 2>"$dir/$name.err" || rc=$?
  [ "$rc" -eq "$want" ] || fail "$name: exit $rc, expected $want ($(cat "$dir/$name.err"))"
  grep -qF -- "$text" "$dir/$name.err" || fail "$name: error does not say '$text': $(cat "$dir/$name.err")"
  [ ! -e "$dir/$name.json" ] || fail "$name: a result file was written"
  echo "$name: exit $rc: $(head -n 1 "$dir/$name.err")"
done
echo "bad input: ${#cases[@]} spoiled recordings rejected, no result file written"

# name, status the JSON must carry, text the message must contain
short_cases=(
  "too_short|too_short|the preprocessing needs at least"
  "rate_too_low|rate_too_low|sampled at 20 Hz"
)
for c in "${short_cases[@]}"; do
  IFS='|' read -r name status text <<<"$c"
  rc=0
  "$bin" calibrate --input "$dir/$name.csv" --json "$dir/$name.json" >"$dir/$name.out" 2>"$dir/$name.err" || rc=$?
  [ "$rc" -eq 3 ] || fail "$name: exit $rc, expected 3 ($(cat "$dir/$name.err"))"
  grep -qF -- "$text" "$dir/$name.err" || fail "$name: message does not say '$text': $(cat "$dir/$name.err")"
  [ -e "$dir/$name.json" ] || fail "$name: no result file written"
  grep -qF -- "\"status\": \"$status\"" "$dir/$name.json" || fail "$name: status is not $status"
  echo "$name: exit $rc: $(head -n 1 "$dir/$name.err")"
done
# Orientations that contradict the gyros (B's quaternions conjugated: the other rotation convention) cannot be
# repaired: the recording is solved without them, exit 3, the JSON written with a status that names the cause.
spoil conjugated_quat 'for r in rows[1:]:
    for a in "xyz":
        r[col["B_quat_" + a]] = repr(-float(r[col["B_quat_" + a]]))'
rc=0
"$bin" calibrate --input "$dir/conjugated_quat.csv" --json "$dir/conjugated_quat.json" >"$dir/conjugated_quat.out" \
  2>&1 || rc=$?
[ "$rc" -eq 3 ] || fail "conjugated_quat: exit $rc, expected 3 ($(cat "$dir/conjugated_quat.out"))"
[ -e "$dir/conjugated_quat.json" ] || fail "conjugated_quat: no result file"
grep -qF '"status": "orientation_contradicts_gyro"' "$dir/conjugated_quat.json" ||
  fail "conjugated_quat: status does not name the cause: $(grep '"status"' "$dir/conjugated_quat.json")"
grep -qF '"fallback": "seel-corrected"' "$dir/conjugated_quat.json" || fail "conjugated_quat: no fallback reported"
echo "conjugated_quat: exit 3, status orientation_contradicts_gyro, JSON written"

#!/usr/bin/env bash
# End to end through the real CLI: a recording without orientations is fused (legcal fuse), then calibrated with
# an orientation-based method; calibrate also fuses by itself; single-IMU files, 6D without mag, clear errors.
set -euo pipefail
bin="$1"  # legcal
lab="$2"  # legcal-lab (simulate, bench)
dir="$(mktemp -d)"
trap 'rm -rf "$dir"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
header_of() { awk '!/^#/ {print; exit}' "$1"; }

"$lab" simulate --type 0 --seed 3 --duration 20 --rate 100 --no-orientation --out "$dir/noq.csv" \
  --truth "$dir/truth.json" >/dev/null
header_of "$dir/noq.csv" | grep -q 'A_mag_x' || fail "simulate wrote no magnetometer"
! header_of "$dir/noq.csv" | grep -q 'A_quat_w' || fail "simulate wrote orientations"

"$bin" fuse --input "$dir/noq.csv" --output "$dir/fused.csv" --mode 9d >"$dir/fuse.txt" || fail "fuse exited $?"
header="$(header_of "$dir/fused.csv")"
for col in A_quat_w B_quat_x C_quat_z A_mag_x C_gyr_z; do
  echo "$header" | grep -q "$col" || fail "fused file lacks $col"
done
[ "$(grep -vc '^#' "$dir/fused.csv")" -eq "$(grep -vc '^#' "$dir/noq.csv")" ] || fail "fuse changed the row count"
grep -q '^B: 9d' "$dir/fuse.txt" || fail "no per-IMU summary: $(cat "$dir/fuse.txt")"

# The fused orientations feed the relative-orientation method (exit 0 ok, 3 solved but not trusted).
rc=0
"$bin" calibrate --input "$dir/fused.csv" --method relative --json "$dir/r1.json" >/dev/null || rc=$?
[ "$rc" -eq 0 ] || [ "$rc" -eq 3 ] || fail "calibrate on the fused file exited $rc"
grep -q '"orientation_source": "recording"' "$dir/r1.json" || fail "r1 orientation source"
# Against the truth: the relative method on the hub filter's 9D orientations of this window gives 90.5 mm RMSE
# (the fusion during motion is the weak link, docs/evaluation.md); the bound is a fifth above it.
"$bin" compare "$dir/r1.json" "$dir/truth.json" >"$dir/compare.txt" || fail "compare exited $?"
rmse=$(sed -n 's/^RMSE over the 4 vectors: \([0-9.]*\) mm.*/\1/p' "$dir/compare.txt")
python3 -c "import sys; sys.exit(0 if 0 < float('${rmse:-nan}') < 110 else 1)" ||
  fail "RMSE against the truth ${rmse:-missing} mm (bound 110 mm): $(cat "$dir/compare.txt")"

# calibrate fuses by itself when the recording has no orientations but has mag.
rc=0
"$bin" calibrate --input "$dir/noq.csv" --method relative --json "$dir/r2.json" >"$dir/sum2.txt" || rc=$?
[ "$rc" -eq 0 ] || [ "$rc" -eq 3 ] || fail "calibrate without orientations exited $rc"
grep -q '"orientation_source": "fusion_9d"' "$dir/r2.json" || fail "r2 orientation source"
grep -q 'computed by the 9D fusion' "$dir/sum2.txt" || fail "summary does not say orientations were fused"

# A single-IMU file (only A's columns) is valid input; 6D needs no magnetometer.
awk -F, 'BEGIN{OFS=","} /^#/ {print; next} !h {for (i=1;i<=NF;i++) if ($i=="t" || $i ~ /^A_(acc|gyr)_/) keep[++n]=i; h=1}
         {line=$keep[1]; for (j=2;j<=n;j++) line=line "," $keep[j]; print line}' "$dir/noq.csv" >"$dir/a.csv"
"$bin" fuse --input "$dir/a.csv" --output "$dir/a_fused.csv" --mode 6d -q || fail "6d fuse of a single IMU failed"
header="$(header_of "$dir/a_fused.csv")"
echo "$header" | grep -q 'A_quat_w' || fail "single-IMU fuse lacks A_quat_w"
! echo "$header" | grep -q 'B_' || fail "single-IMU fuse invented B columns"

# 9D without magnetometer columns: exit 1, a message, no output.
rc=0
"$bin" fuse --input "$dir/a.csv" --output "$dir/a9.csv" --mode 9d 2>"$dir/err.txt" || rc=$?
[ "$rc" -eq 1 ] || fail "9d without mag exited $rc"
grep -q 'magnetometer' "$dir/err.txt" || fail "no magnetometer message: $(cat "$dir/err.txt")"
[ ! -e "$dir/a9.csv" ] || fail "output written despite the error"

# The BROAD benchmark names a missing data folder clearly.
rc=0
"$lab" bench fusion --broad "$dir/no-such-folder" 2>"$dir/err2.txt" || rc=$?
[ "$rc" -eq 1 ] || fail "bench on a missing folder exited $rc"
grep -q 'does not exist' "$dir/err2.txt" || fail "unclear bench error: $(cat "$dir/err2.txt")"
echo "cli fuse: all checks passed"

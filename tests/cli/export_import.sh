#!/usr/bin/env bash
# End to end through the real CLI: a simulated CSV recording through `legcal import` into a recording file and
# back out with `legcal export`; the exported CSV still calibrates; a crash-truncated recording still exports.
set -euo pipefail
bin="$1"  # legcal
lab="$2"  # legcal-lab (simulate, bench)
dir="$(mktemp -d)"
trap 'rm -rf "$dir"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

"$lab" simulate --type 0 --seed 3 --duration 20 --rate 100 --out "$dir/in.csv" --truth "$dir/truth.json" >/dev/null
"$bin" import "$dir/in.csv" --out "$dir/rec.bin" >"$dir/import.txt" || fail "import exited $?"
grep -q 'imported 2000 samples' "$dir/import.txt" || fail "import summary: $(cat "$dir/import.txt")"
rc=0
"$bin" import "$dir/in.csv" --out "$dir/rec.bin" 2>"$dir/err.txt" || rc=$?
[ "$rc" -eq 1 ] || fail "import over an existing recording exited $rc, expected 1"

"$bin" export "$dir/rec.bin" --csv "$dir/out.csv" >"$dir/export.txt" || fail "export exited $?"
grep -q 'exported 2000 samples' "$dir/export.txt" || fail "export summary: $(cat "$dir/export.txt")"
[ "$(grep -v "^#" "$dir/in.csv" | head -n 1)" = "$(grep -v "^#" "$dir/out.csv" | head -n 1)" ] ||
  fail "exported header differs from the imported one"
grep -q '^# *legcal simulate' "$dir/out.csv" || fail "the CSV's comments did not survive the round trip"
"$bin" calibrate --input "$dir/out.csv" --json "$dir/result.json" >/dev/null || fail "calibrate on the export exited $?"
grep -q '"status": "ok"' "$dir/result.json" || fail "calibration of the exported CSV not ok"

# Cut the file inside its last record, as a crash while writing would.
size=$(stat -c %s "$dir/rec.bin")
truncate -s $((size - 37)) "$dir/rec.bin"
"$bin" export "$dir/rec.bin" --csv "$dir/cut.csv" >"$dir/export2.txt" 2>"$dir/warn.txt" || fail "export of cut file exited $?"
grep -q 'exported 1999 samples' "$dir/export2.txt" || fail "cut export summary: $(cat "$dir/export2.txt")"
grep -q 'truncated record' "$dir/warn.txt" || fail "no truncation warning: $(cat "$dir/warn.txt")"

# Not a recording: exit 1 with a message.
rc=0
"$bin" export "$dir/in.csv" --csv "$dir/x.csv" 2>"$dir/err3.txt" || rc=$?
[ "$rc" -eq 1 ] || fail "export of a CSV exited $rc"
grep -q 'bad_magic' "$dir/err3.txt" || fail "no bad_magic message: $(cat "$dir/err3.txt")"
[ ! -e "$dir/x.csv" ] || fail "an output was written for bad input"
echo "cli export/import: all checks passed"

#!/usr/bin/env bash
# The real-recording commands through the real CLI, without the shared data: `legcal-lab eval --real` on an absent
# folder and on a folder whose recordings are incomplete reports and skips them (exit 0, the report says why);
# `legcal-lab import-qmt` names a file that is not a MAT file and exits 1 writing nothing.
set -euo pipefail
bin="$1"
data="$2"  # tests/data
dir="$(mktemp -d)"
trap 'rm -rf "$dir"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

"$bin" eval --real "$dir/absent" --out "$dir/out" >"$dir/stdout.txt" 2>"$dir/stderr.txt" ||
  fail "eval --real on an absent folder exited $?: $(cat "$dir/stderr.txt")"
grep -q "qmt-full-body: skipped (data folder $dir/absent not found)" "$dir/stdout.txt" || fail "no skip message: $(cat "$dir/stdout.txt")"
grep -q "xio-lower-body: skipped" "$dir/stdout.txt" || fail "no skip message for x-io"
[ -s "$dir/out/real_recordings.md" ] || fail "no real_recordings.md"
[ -s "$dir/out/real_results.json" ] || fail "no real_results.json"
grep -q "Skipped: data folder" "$dir/out/real_recordings.md" || fail "the report does not say what was skipped"

# The committed x-io excerpt has Inertial.csv only: the orientation-based checks cannot run, and it says so.
mkdir -p "$dir/data"
cp -r "$data/xio-lower-body" "$dir/data/"
"$bin" eval --real "$dir/data" --out "$dir/out2" >"$dir/stdout2.txt" 2>/dev/null || fail "eval --real exited $?"
grep -q "xio-lower-body: skipped (.*no folder named 'left upper leg" "$dir/stdout2.txt" ||
  fail "no reason for the incomplete x-io export: $(cat "$dir/stdout2.txt")"
grep -q "qmt-full-body: skipped (.*full_body_example_data.mat not found)" "$dir/stdout2.txt" || fail "no qmt skip"

# import-qmt: not a MAT file.
echo "not a MAT file" >"$dir/bad.mat"
rc=0
"$bin" import-qmt "$dir/bad.mat" --leg left --out "$dir/rec.csv" 2>"$dir/err.txt" || rc=$?
[ "$rc" -eq 1 ] || fail "import-qmt on a text file exited $rc, expected 1"
grep -q "cannot open '$dir/bad.mat' as a MAT file" "$dir/err.txt" || fail "no message: $(cat "$dir/err.txt")"
[ ! -e "$dir/rec.csv" ] || fail "import-qmt wrote a recording from a bad file"
echo "ok"

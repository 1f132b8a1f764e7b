#!/usr/bin/env bash
# ctest: the hub firmware image (firmware/boards/cortex-m4f) under QEMU mps2-an386 with the instruction-count
# plugin. Passes when the image's own checks pass, its on-hub recalibration equals the host pipeline's golden result
# on the same window (tests/data/hub_window_golden.txt) within 0.1 mm per component, and one second of streaming at
# 400 Hz costs under 30 % of a 64 MHz core in instructions (QEMU counts instructions, not cycles: a Cortex-M4
# needs at least one cycle per instruction, so this is a floor on the load, not the load).
#   run_hub_image.sh PLUGIN.so        image from LEGCAL_TARGET_BUILD (else build/cortex-m4f of this tree)
set -u
plugin=$1
root="$(cd "$(dirname "$0")/../.." && pwd)"
build="${LEGCAL_TARGET_BUILD:-$root/build/cortex-m4f}"
elf=$build/firmware/boards/cortex-m4f/legcal_hub_m4f.elf
golden=$root/tests/data/hub_window_golden.txt
qemu=${QEMU_SYSTEM_ARM:-qemu-system-arm}
if ! command -v "$qemu" >/dev/null || [[ ! -f $elf ]] || ! command -v arm-none-eabi-nm >/dev/null; then
  echo "skip: needs $qemu, arm-none-eabi-nm and $elf (cmake --preset cortex-m4f && cmake --build build/cortex-m4f)"
  exit 77
fi
tmp=$(mktemp -d "${TMPDIR:-/tmp}/legcal-hub-image.XXXXXX")
trap 'rm -rf "$tmp"' EXIT
mark=$(arm-none-eabi-nm "$elf" | awk '$3 == "legcal_mark" { print "0x" $1 }')
[[ -n $mark ]] || { echo "FAIL: legcal_mark not in $elf"; exit 1; }

timeout -k 5 300 "$qemu" -M mps2-an386 -cpu cortex-m4 -display none -serial null -monitor none -nodefaults \
  -nic none -chardev stdio,id=semi -semihosting-config enable=on,target=native,chardev=semi \
  -plugin "$plugin,out=$tmp/counts.txt,mark=$mark" -kernel "$elf" >"$tmp/console.txt" 2>&1
rc=$?
cat "$tmp/console.txt"
summary=$(grep -E '^legcal-target: [0-9]+ passed, [0-9]+ failed$' "$tmp/console.txt" | tail -n 1)
if [[ $rc -ne 0 || -z $summary || $summary != *" 0 failed" ]]; then
  echo "FAIL: image status $rc, summary '${summary:-none}'"
  exit 1
fi

# On-hub lever arms against the host's golden on the same samples.
hub=$(awk '$1 == "legcal-hub:" && $2 == "lever_m" { $1 = ""; $2 = ""; print }' "$tmp/console.txt")
ref=$(awk '$1 == "lever_m" { $1 = ""; print }' "$golden")
[[ -n $hub && -n $ref ]] || { echo "FAIL: no lever_m line from the image or in $golden"; exit 1; }
worst_um=$(awk -v a="$hub" -v b="$ref" 'BEGIN {
  n = split(a, x, " "); m = split(b, y, " "); if (n != 12 || m != 12) { print "bad"; exit }
  w = 0; for (i = 1; i <= 12; ++i) { d = x[i] - y[i]; if (d < 0) d = -d; if (d > w) w = d }
  printf "%.1f", w * 1e6 }')
echo "on-hub recalibration vs host pipeline (golden): worst component ${worst_um} um (limit 100 um)"
[[ $worst_um != bad ]] && awk -v w="$worst_um" 'BEGIN { exit !(w <= 100.0) }' || { echo "FAIL: hub and host differ"; exit 1; }

# Instruction counts between the image's marks: 1-2 the solve, 3-4 one second at 400 Hz, 5-6 1000 fusion updates.
count() { awk -v k="$1" '$1 == "mark" && $2 == k { print $3 }' "$tmp/counts.txt"; }
m1=$(count 1); m2=$(count 2); m3=$(count 3); m4=$(count 4); m5=$(count 5); m6=$(count 6)
total=$(awk '$1 == "total" { print $2 }' "$tmp/counts.txt")
[[ -n $m1 && -n $m2 && -n $m3 && -n $m4 && -n $m5 && -n $m6 ]] || { echo "FAIL: missing marks"; cat "$tmp/counts.txt"; exit 1; }
solve=$((m2 - m1)); second=$((m4 - m3)); fusion=$(((m6 - m5) / 1000))
pct=$(awk -v s="$second" 'BEGIN { printf "%.2f", 100.0 * s / 64e6 }')
echo "instructions: recalibration solve ${solve}; one second of streaming at 400 Hz ${second} (${pct} % of 64 M);" \
     "one 9D fusion update ${fusion}; whole run ${total}"
awk -v s="$second" 'BEGIN { exit !(s < 0.30 * 64e6) }' || { echo "FAIL: 400 Hz streaming over 30 % of a 64 MHz core"; exit 1; }
echo "PASS"

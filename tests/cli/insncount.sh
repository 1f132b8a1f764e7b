#!/usr/bin/env bash
# ctest: the instruction-count plugin on the Cortex-M4F test image. Two runs must give the same total; a mark on
# main must fire once, between 0 and the total; a mark on the reset handler (the first instruction) must read 0.
#   insncount.sh PLUGIN.so           image from LEGCAL_TARGET_BUILD (else build/cortex-m4f of this tree)
set -u
plugin=$1
root="$(cd "$(dirname "$0")/../.." && pwd)"
build="${LEGCAL_TARGET_BUILD:-$root/build/cortex-m4f}"
elf=$build/tests/target/legcal_target.elf
qemu=${QEMU_SYSTEM_ARM:-qemu-system-arm}
if ! command -v "$qemu" >/dev/null || [[ ! -f $elf ]] || ! command -v arm-none-eabi-nm >/dev/null; then
  echo "skip: needs $qemu, arm-none-eabi-nm and $elf (cmake --preset cortex-m4f && cmake --build build/cortex-m4f)"
  exit 77
fi
tmp=$(mktemp -d "${TMPDIR:-/tmp}/legcal-insncount.XXXXXX")
trap 'rm -rf "$tmp"' EXIT

sym() { arm-none-eabi-nm "$elf" | awk -v s="$1" '$3 == s { print "0x" $1 }'; }
main_addr=$(sym main)
reset_addr=$(sym Reset_Handler)
[[ -n $main_addr && -n $reset_addr ]] || { echo "FAIL: main or Reset_Handler not in $elf"; exit 1; }

run() {  # out mark
  timeout -k 5 120 "$qemu" -M mps2-an386 -cpu cortex-m4 -display none -serial null -monitor none -nodefaults \
    -nic none -chardev stdio,id=semi -semihosting-config enable=on,target=native,chardev=semi \
    -plugin "$plugin,out=$1,mark=$2" -kernel "$elf" >"$tmp/console.txt" 2>&1
}
run "$tmp/a.txt" "$main_addr" || { echo "FAIL: image failed under the plugin"; cat "$tmp/console.txt"; exit 1; }
run "$tmp/b.txt" "$reset_addr" || { echo "FAIL: second run failed"; exit 1; }

total_a=$(awk '$1 == "total" { print $2 }' "$tmp/a.txt")
total_b=$(awk '$1 == "total" { print $2 }' "$tmp/b.txt")
echo "total instructions: $total_a (run 1), $total_b (run 2)"
cat "$tmp/a.txt" "$tmp/b.txt"
[[ -n $total_a && $total_a == "$total_b" ]] || { echo "FAIL: counts differ or missing"; exit 1; }
# The image runs fusion and a recalibration on a 20 s window: far more than startup, far less than a minute of QEMU.
(( total_a > 10000000 && total_a < 100000000000 )) || { echo "FAIL: implausible total $total_a"; exit 1; }
main_marks=$(awk '$1 == "mark"' "$tmp/a.txt" | wc -l)
main_count=$(awk '$1 == "mark" && $2 == 1 { print $3 }' "$tmp/a.txt")
(( main_marks == 1 && main_count > 0 && main_count < total_a )) || { echo "FAIL: mark on main"; exit 1; }
reset_count=$(awk '$1 == "mark" && $2 == 1 { print $3 }' "$tmp/b.txt")
[[ $reset_count == 0 ]] || { echo "FAIL: mark on the reset handler reads $reset_count, not 0"; exit 1; }
echo "PASS"

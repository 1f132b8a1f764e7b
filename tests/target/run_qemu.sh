#!/usr/bin/env bash
# Runs the Cortex-M4F test image under QEMU (mps2-an386) and exits with the image's status.
#   tests/target/run_qemu.sh BUILD_DIR        e.g. build/cortex-m4f (after cmake --build build/cortex-m4f)
# The image writes to the semihosting console and exits with SYS_EXIT_EXTENDED (0 pass, 1 fail). As a guard
# against an exit path that loses the status, a run only passes when the last summary line also says 0 failed.
set -u
if [[ $# -ne 1 ]]; then
  echo "usage: $0 BUILD_DIR" >&2
  exit 2
fi
build_dir=$1
elf=$build_dir/tests/target/legcal_target.elf
if [[ ! -f $elf ]]; then
  echo "run_qemu.sh: no image at $elf (build it: cmake --preset cortex-m4f && cmake --build $build_dir)" >&2
  exit 2
fi
qemu=${QEMU_SYSTEM_ARM:-qemu-system-arm}
timeout_s=${LEGCAL_TARGET_TIMEOUT_S:-120}
log=$(mktemp "${TMPDIR:-/tmp}/legcal-target.XXXXXX")
trap 'rm -f "$log"' EXIT

timeout --foreground -k 5 "$timeout_s" "$qemu" -M mps2-an386 -cpu cortex-m4 \
  -display none -serial null -monitor none -nodefaults -nic none \
  -chardev stdio,id=semi -semihosting-config enable=on,target=native,chardev=semi \
  -kernel "$elf" 2> >(grep -v 'nic lan9118.0 has no peer' >&2) | tee "$log"
rc=${PIPESTATUS[0]}
if [[ $rc -eq 124 || $rc -eq 137 ]]; then
  echo "run_qemu.sh: timed out after ${timeout_s} s" >&2
  exit 1
fi
summary=$(grep -E '^legcal-target: [0-9]+ passed, [0-9]+ failed$' "$log" | tail -n 1)
if [[ -z $summary ]]; then
  echo "run_qemu.sh: no summary line from the image (qemu exit status $rc)" >&2
  exit 1
fi
if [[ $rc -eq 0 && $summary != *" 0 failed" ]]; then
  echo "run_qemu.sh: exit status 0 but the image reports failures" >&2
  exit 1
fi
exit "$rc"

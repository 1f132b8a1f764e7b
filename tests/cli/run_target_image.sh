#!/usr/bin/env bash
# ctest wrapper: runs the Cortex-M4F image if tools/run built it (LEGCAL_TARGET_BUILD), else reports a skip (77).
set -u
build="${LEGCAL_TARGET_BUILD:-}"
root="$(cd "$(dirname "$0")/../.." && pwd)"
if [ -z "$build" ] || [ ! -d "$build" ]; then
  echo "LEGCAL_TARGET_BUILD not set or missing: build the cortex-m4f preset first (tools/run test does)"
  exit 77
fi
exec "$root/tests/target/run_qemu.sh" "$build"

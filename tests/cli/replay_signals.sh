#!/usr/bin/env bash
# `legcal replay` forwards SIGTERM and SIGINT to the hub it runs and never leaves it behind, whenever the signal
# comes: while the recording is read, around the fork, or once the hub runs. The hub is a stand-in that records
# its pid and sleeps, so each run is only the CLI's process handling; no temporary window file may be left either.
set -euo pipefail
bin="$1"  # legcal
lab="$2"  # legcal-lab (simulate, bench)
dir="$(mktemp -d)"
trap 'rm -rf "$dir"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

"$lab" simulate --type 0 --seed 5 --duration 2 --rate 100 --out "$dir/rec.csv" --truth "$dir/truth.json" >/dev/null
cat >"$dir/hub" <<'HUB'
#!/bin/sh
echo $$ >>"$LEGCAL_TEST_PIDS"
exec sleep 30
HUB
chmod +x "$dir/hub"
export LEGCAL_TEST_PIDS="$dir/pids"
export TMPDIR="$dir"
: >"$LEGCAL_TEST_PIDS"

# Alive and not a zombie (an orphan's zombie lingers until some reaper collects it).
alive() { [ -r "/proc/$1/stat" ] && ! grep -q '^[0-9]* ([^)]*) Z' "/proc/$1/stat"; }

shell_exe="$(readlink /proc/$$/exe)"
runs=40
for i in $(seq 1 "$runs"); do
  sig=TERM
  [ $((i % 2)) -eq 0 ] || sig=INT
  # A script's background jobs start with SIGINT ignored; env gives the replay the default disposition a shell's
  # foreground command (Ctrl-C) has.
  env --default-signal=INT "$bin" replay "$dir/rec.csv" --hub "$dir/hub" >/dev/null 2>&1 &
  pid=$!
  # Not before the job has exec'd: until then it is a fork of this shell, EXIT trap included, and a signal would
  # test bash rather than legcal.
  while [ "$(readlink "/proc/$pid/exe" 2>/dev/null)" = "$shell_exe" ]; do :; done
  # Delays in 5 ms steps from none (the recording is still being read) to well after the hub started.
  sleep "$(printf '0.%03d' $((5 * (i - 1))))"
  kill -s "$sig" "$pid" 2>/dev/null || true
  rc=0
  wait "$pid" || rc=$?
  # Killed itself (signal before the hub existed), or the hub's death by the forwarded signal reported as 128+N.
  case "$rc" in
    130 | 143) ;;
    *) fail "run $i: legcal replay exited $rc after SIG$sig" ;;
  esac
done
sleep 0.5
started=$(wc -l <"$LEGCAL_TEST_PIDS")
while read -r hub_pid; do
  if alive "$hub_pid"; then
    kill -KILL "$hub_pid" 2>/dev/null || true
    fail "a hub (pid $hub_pid) outlived its legcal replay"
  fi
done <"$LEGCAL_TEST_PIDS"
[ "$started" -gt 0 ] || fail "no run got as far as starting the hub"
# The temporary window is written with the signals held, so no run leaves one behind either.
left=$(find "$dir" -name 'legcal-replay-*' | wc -l)
[ "$left" -eq 0 ] || fail "$left temporary window files left in TMPDIR"
echo "replay signals: $runs runs, $started hubs started, none left running, no temporary window left"

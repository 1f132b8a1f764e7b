#!/usr/bin/env bash
# End to end: legcald + the hub firmware as a process (legcal-hub-sim: the real application, driver and link code on
# emulated ICM-20948s worn by the simulated wearer) on the local transport + the legcal CLI. One case per run:
#   plugin      plug-in calibration: window, solve, SetLeverArms, Ack, read-back; show, status, push, record;
#               accuracy against the simulator's truth; the history file on disk
#   unplug      the hub process goes away mid-window (at 8 s of hub time) and starts again on the same NV file (a reboot):
#               the daemon restarts the window and the calibration still completes
#   two_suits   a HID suit and a CAN suit (node 9) at once, each calibrated and verified on its own
#   nack        a hub whose NV flash is write-protected (--refuse-lever-arms: the firmware Nacks SetLeverArms with
#               kStorageFailure): outcome nack after the retries, exit 4, nothing on the hub; and a hub whose
#               read-back differs: outcome readback_mismatch
#   drift       after a verified calibration, a strap slip of the thigh IMU during walking is reported (drift watch)
#   config      legcald refuses a bad config naming the line and key; --check-config; --help
# Hub clocks run in virtual time (--time virtual: as fast as legcald reads, lossless, and standing still until the
# host's first command, so a loaded CI machine gives the same samples at the same hub times). The test
# fake hub (tools/fakehub) is left only where the firmware cannot behave that way: a read-back that differs from
# what was stored (--corrupt-readback; the firmware returns its NV record byte for byte).
# usage: daemon.sh LEGCALD LEGCAL HUB_SIM FAKE_HUB CASE
set -euo pipefail
legcald="$1"
legcal="$2"
hub_sim="$3"
fake_hub="$4"
case="$5"
dir="$(mktemp -d /tmp/legcal_it_XXXXXX)"
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  for p in "${pids[@]}"; do wait "$p" 2>/dev/null || true; done
  rm -rf "$dir"
}
trap cleanup EXIT
fail() {
  echo "FAIL ($case): $*" >&2
  echo "--- legcald log ---" >&2
  tail -n 40 "$dir/legcald.log" >&2 || true
  for f in "$dir"/*.hub.log; do
    [ -f "$f" ] || continue
    echo "--- $(basename "$f") ---" >&2
    tail -n 10 "$f" >&2 || true
  done
  exit 1
}
mkdir -p "$dir/sim" "$dir/state"
sock="$dir/legcald.sock"
export LEGCAL_SOCKET="$sock"

# Hub clocks run 5x real time, so a 20 s window fills in about 4 s of the test's time.
start_daemon() {
  cat >"$dir/legcald.conf" <<EOF
# integration test
control_socket = $sock
state_dir = $dir/state
sim_dir = $dir/sim
usb = false
window_s = 20
max_window_s = 60
scan_interval_ms = 100
log_level = debug
# The hub's own fusion leaves a misfit (0.2 m/s^2 on exact sensors) whose coherent share puts the honest 2 sigma at
# 6-7 cm although these windows are 4-6 mm off: the push path is tested with a gate that asks for 20 cm.
gate_max_2sigma_m = 0.2
$1
EOF
  "$legcald" --config "$dir/legcald.conf" >"$dir/legcald.log" 2>&1 &
  legcald_pid=$!
  pids+=($legcald_pid)
  for _ in $(seq 100); do [ -S "$sock" ] && return 0; sleep 0.1; done
  fail "legcald did not create its socket"
}
# The firmware's sim board, NV on a file per serial; its pid is left in $hub_pid.
start_hub() {  # socket-name serial [legcal-hub-sim options...]
  local name="$1" serial="$2" flavour=--hid-socket
  shift 2
  case "$name" in *.can.sock) flavour=--can-socket ;; esac
  # shellcheck disable=SC2086 # HUB_TIME is two words on purpose
  "$hub_sim" "$flavour" "$dir/sim/$name" --serial "0x$serial" ${HUB_TIME:---time virtual} --nv "$dir/$serial.nv" \
    --truth "$dir/$serial.truth.json" "$@" >>"$dir/$serial.hub.log" 2>&1 &
  hub_pid=$!
  pids+=($hub_pid)
}
# The test fake hub, for what the firmware cannot do (see the header).
start_fake_hub() {  # socket-name serial [fake hub options...]
  local name="$1" serial="$2"
  shift 2
  "$fake_hub" --socket "$dir/sim/$name" --serial "$serial" --speed 5 --truth "$dir/$serial.truth.json" "$@" \
    >"$dir/$serial.hub.log" 2>&1 &
  pids+=($!)
}
json_get() {  # file python-expression-on-j
  python3 -c "import json,sys; j=json.load(open(sys.argv[1])); print($2)" "$1"
}

case "$case" in
plugin)
  start_daemon ""
  start_hub suit1.hid.sock cafe0001 --seed 3 --noise none
  "$legcal" devices --wait-for 1 --timeout 20 >/dev/null || fail "device did not appear"
  rc=0
  "$legcal" calibrate --attach --device cafe0001 --json >"$dir/cal.json" || rc=$?
  [ "$rc" -eq 0 ] || fail "calibrate exited $rc: $(cat "$dir/cal.json")"
  [ "$(json_get "$dir/cal.json" 'j["outcome"]["outcome"]')" = verified ] || fail "not verified: $(cat "$dir/cal.json")"
  [ "$(json_get "$dir/cal.json" 'j["outcome"]["acked"]')" = True ] || fail "no Ack recorded"
  # The pushed lever arms against the simulator's truth (20 s window). Exact sensors (--noise none): what is left
  # is the hub's own fusion and the pipeline, 1-3 mm per vector here. The knee's along-axis component of this hinge
  # knee is not determined by the data (it is weighted towards the closest point by its information, and the
  # truth is the anatomical centre), so the bound is on the observable part: the perpendicular errors. With
  # consumer-MEMS noise the result depends on where in the motion the window falls: not a bound to assert.
  json_get "$dir/cal.json" 'json.dumps(j["outcome"]["result"])' >"$dir/result.json"
  "$legcal" compare "$dir/result.json" "$dir/cafe0001.truth.json" >"$dir/compare.txt" || fail "compare failed"
  perp=$(awk '/^l_(mA|mB|nB|nC) /{s += $NF * $NF; n++} END {if (n == 4) printf "%.4f", sqrt(s / 4)}' "$dir/compare.txt")
  [ -n "$perp" ] || fail "compare printed no error table: $(cat "$dir/compare.txt")"
  python3 -c "import sys; sys.exit(0 if float('$perp') < 6.0 else 1)" ||
    fail "perpendicular RMSE $perp mm against the truth: $(cat "$dir/compare.txt")"
  # What the hub holds, as the daemon read it back, and the history.
  "$legcal" show --device cafe0001 --json >"$dir/show.json" || fail "show exited $?"
  [ "$(json_get "$dir/show.json" 'j["show"]["current"]["source"]')" = host ] || fail "current record not from host"
  [ "$(json_get "$dir/show.json" 'j["show"]["current"]["generation"]')" = 1 ] || fail "generation not 1"
  [ "$(json_get "$dir/show.json" 'j["show"]["current"]["record_hex"] == j["show"]["history"][-1]["record"]["record_hex"]')" = True ] ||
    fail "current record differs from the pushed one"
  state_file="$dir/state/00000000cafe0001.json"
  [ -f "$state_file" ] || fail "no state file"
  [ "$(json_get "$state_file" 'j["history"][-1]["outcome"]')" = verified ] || fail "state file history"
  [ ! -e "$state_file.tmp" ] || fail "temporary state file left behind"
  "$legcal" status --device cafe0001 --json >"$dir/status.json" || fail "status exited $?"
  [ "$(json_get "$dir/status.json" 'j["status"][0]["time_sync"]["valid"]')" = True ] || fail "no time sync"
  [ "$(json_get "$dir/status.json" 'j["status"][0]["ingest"]["time_jumps"]')" = 0 ] || fail "time jumps"
  "$legcal" status >/dev/null || fail "text status exited $?"
  # Push again: generation 2, verified.
  "$legcal" push --device cafe0001 --json >"$dir/push.json" || fail "push exited $?"
  [ "$(json_get "$dir/push.json" 'j["outcome"]["outcome"]')" = verified ] || fail "re-push not verified"
  [ "$(json_get "$dir/push.json" 'j["outcome"]["record"]["generation"]')" = 2 ] || fail "re-push generation"
  # Record a second of frames and read the file back.
  "$legcal" record --device cafe0001 --duration 1 --out "$dir/rec.lcr" >/dev/null || fail "record exited $?"
  "$legcal" export "$dir/rec.lcr" --csv "$dir/rec.csv" >"$dir/export.txt" || fail "export of the recording failed"
  n=$(sed -n 's/^exported \([0-9]*\) samples.*/\1/p' "$dir/export.txt")
  [ "${n:-0}" -gt 100 ] || fail "recording has ${n:-0} samples"
  # A bad request is answered, and the daemon lives on.
  rc=0
  "$legcal" show --device ffff --json >/dev/null 2>"$dir/err.txt" || rc=$?
  [ "$rc" -eq 1 ] && grep -q unknown_device "$dir/err.txt" || fail "unknown device: rc $rc $(cat "$dir/err.txt")"
  "$legcal" devices >/dev/null || fail "daemon gone after a bad request"
  # Unplugged, the daemon goes idle: its device scan sleeps scan_interval_ms (100) per pass, so it makes at most
  # 10 passes a second, fewer on a slow machine. A busy loop (an unread wake-up pipe once spun a core after the
  # first detach) makes thousands. Each reading is the count and the monotonic time of its answer.
  kill -TERM "$hub_pid"
  wait "$hub_pid" 2>/dev/null || true
  for _ in $(seq 50); do grep -q "detached" "$dir/legcald.log" && break; sleep 0.1; done
  sleep 0.5
  passes() {
    python3 - "$sock" <<'PY'
import json, socket, sys, time
s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
s.connect(sys.argv[1])
s.sendall(b'{"cmd": "version"}\n')
buf = b""
while not buf.endswith(b"\n"):
    chunk = s.recv(4096)
    if not chunk:
        break
    buf += chunk
print(json.loads(buf.splitlines()[-1])["scan_passes"], time.monotonic())
PY
  }
  read -r n0 t0 <<<"$(passes)" || fail "version request failed"
  sleep 3
  read -r n1 t1 <<<"$(passes)" || fail "version request failed"
  python3 -c "import sys; n, dt = $n1 - $n0, $t1 - $t0; sys.exit(0 if n <= 10 * dt * 1.2 + 3 else 1)" ||
    fail "idle legcald's device scan made $((n1 - n0)) passes in $(python3 -c "print(round($t1 - $t0, 1))") s (10 a second at most)"
  ;;
unplug)
  start_daemon ""
  # The hub unplugs itself 8 s of hub time into its life (--duration: it stops and its socket goes), mid-window
  # whatever the machine's load, and is then started again on the same NV file (a reboot).
  # Exact sensors (as in plugin): with consumer-MEMS noise the hub's fusion makes this seed's two half-windows
  # disagree beyond their sigma, and the gate rightly refuses the push this case is about.
  start_hub suit1.hid.sock cafe0002 --seed 4 --duration 8 --noise none
  wait "$hub_pid" 2>/dev/null || true
  grep -q "stopped at hub time 8" "$dir/cafe0002.hub.log" || fail "the hub did not stop at 8 s: $(cat "$dir/cafe0002.hub.log")"
  for _ in $(seq 100); do grep -q "detached" "$dir/legcald.log" && break; sleep 0.1; done
  grep -q "cafe0002 attached" "$dir/legcald.log" && grep -q "detached" "$dir/legcald.log" ||
    fail "legcald did not see the hub come and go"
  start_hub suit1.hid.sock cafe0002 --seed 4 --noise none
  # The calibration that started when the hub first appeared goes on after the replug; --attach follows it.
  "$legcal" calibrate --attach --device cafe0002 --json >"$dir/cal.json" &
  cal=$!
  pids+=($cal)
  rc=0
  wait "$cal" || rc=$?
  [ "$rc" -eq 0 ] || fail "calibrate exited $rc: $(cat "$dir/cal.json")"
  [ "$(json_get "$dir/cal.json" 'j["outcome"]["outcome"]')" = verified ] || fail "not verified"
  [ "$(json_get "$dir/cal.json" 'j["outcome"]["window_restarts"]')" -ge 1 ] || fail "window was not restarted"
  "$legcal" status --device cafe0002 --json >"$dir/status.json"
  [ "$(json_get "$dir/status.json" 'j["status"][0]["connections"]')" = 2 ] || fail "not reconnected once"
  grep -q "unplug" "$dir/legcald.log" || grep -q "detached" "$dir/legcald.log" || fail "no detach in the log"
  [ "$(grep -c "serial 00000000cafe0002" "$dir/cafe0002.hub.log")" = 2 ] || fail "the hub did not boot twice"
  ;;
two_suits)
  start_daemon ""
  start_hub left.hid.sock cafe0003 --seed 5
  start_hub right.can.sock cafe0004 --seed 6 --node-id 9
  "$legcal" devices --wait-for 2 --timeout 20 >/dev/null || fail "two devices did not appear"
  "$legcal" calibrate --attach --device cafe0003 --json >"$dir/a.json" &
  a=$!
  "$legcal" calibrate --attach --device cafe0004 --json >"$dir/b.json" &
  b=$!
  rc_a=0; rc_b=0
  wait "$a" || rc_a=$?
  wait "$b" || rc_b=$?
  [ "$rc_a" -eq 0 ] && [ "$rc_b" -eq 0 ] || fail "exit $rc_a / $rc_b"
  [ "$(json_get "$dir/a.json" 'j["outcome"]["outcome"]')" = verified ] || fail "HID suit not verified"
  [ "$(json_get "$dir/b.json" 'j["outcome"]["outcome"]')" = verified ] || fail "CAN suit not verified"
  "$legcal" status --device cafe0004 --json >"$dir/sb.json"
  json_get "$dir/sb.json" 'j["status"][0]["link"]' | grep -q "sim-can" || fail "second suit not on CAN"
  json_get "$dir/sb.json" 'j["status"][0]["link"]' | grep -q "node 9" || fail "CAN node not learnt"
  # Different suits, different lever arms.
  [ "$(python3 -c "import json; a=json.load(open('$dir/a.json')); b=json.load(open('$dir/b.json')); print(a['outcome']['record']['l_mA'] != b['outcome']['record']['l_mA'])")" = True ] ||
    fail "both suits got the same lever arms"
  ;;
nack)
  start_daemon ""
  start_hub refuses.hid.sock cafe0005 --seed 7 --refuse-lever-arms
  start_fake_hub corrupt.can.sock cafe0006 --seed 8 --corrupt-readback
  "$legcal" devices --wait-for 2 --timeout 20 >/dev/null || fail "devices did not appear"
  rc=0
  "$legcal" calibrate --attach --device cafe0005 --json >"$dir/n.json" || rc=$?
  [ "$rc" -eq 4 ] || fail "nacked calibrate exited $rc, expected 4"
  [ "$(json_get "$dir/n.json" 'j["outcome"]["outcome"]')" = nack ] || fail "outcome not nack"
  json_get "$dir/n.json" 'j["outcome"]["message"]' | grep -q storage_failure || fail "nack reason missing"
  json_get "$dir/n.json" 'j["outcome"]["message"]' | grep -q "after 4 attempts" || fail "storage failure not retried"
  "$legcal" show --device cafe0005 --json >"$dir/show.json"
  [ "$(json_get "$dir/show.json" 'j["show"]["current"]["source"]')" = default ] || fail "nacked record taken as current"
  rc=0
  "$legcal" calibrate --attach --device cafe0006 --json >"$dir/m.json" || rc=$?
  [ "$rc" -eq 4 ] || fail "corrupt read-back exited $rc, expected 4"
  [ "$(json_get "$dir/m.json" 'j["outcome"]["outcome"]')" = readback_mismatch ] || fail "outcome not readback_mismatch"
  ;;
drift)
  # The drift watch: realistic walking; once legcald's watch is armed (the 20 s window verified) and past its
  # warm-up, the thigh's strap slips 2 cm (SIGUSR1 to the hub: the slip starts at that hub time, however fast this
  # machine runs the hub). legcald must report IMU B (policy notify) in status, its text and the state file; a bad
  # policy is refused by name.
  start_daemon "drift_watch = notify"
  start_hub suit1.hid.sock cafe0005 --seed 45 --motion walk --preset realistic --slip-on-signal B:0.5:20
  "$legcal" devices --wait-for 1 --timeout 20 >/dev/null || fail "device did not appear"
  "$legcal" calibrate --attach --device cafe0005 --json >"$dir/cal.json" || true
  [ "$(json_get "$dir/cal.json" 'j["outcome"]["outcome"]')" = verified ] || fail "not verified: $(cat "$dir/cal.json")"
  drift_state() {
    "$legcal" status --device cafe0005 --json >"$dir/status.json" || fail "status exited $?"
    json_get "$dir/status.json" 'j["status"][0]["drift"]["state"]'
  }
  state=""
  for _ in $(seq 300); do
    state=$(drift_state)
    [ "$state" = watching ] && break
    [ "$state" = slipped ] && fail "a slip reported before there was one: $(cat "$dir/status.json")"
    sleep 0.1
  done
  [ "$state" = watching ] || fail "the watch never armed: $(json_get "$dir/status.json" 'j["status"][0]["drift"]')"
  kill -USR1 "$hub_pid"
  for _ in $(seq 300); do
    state=$(drift_state)
    [ "$state" = slipped ] && break
    sleep 0.1
  done
  grep -q "strap slip (SIGUSR1)" "$dir/cafe0005.hub.log" || fail "the hub did not slip"
  [ "$state" = slipped ] || fail "no slip reported: $(json_get "$dir/status.json" 'j["status"][0]["drift"]')"
  [ "$(json_get "$dir/status.json" 'j["status"][0]["drift"]["report"]["imu"]')" = B ] ||
    fail "wrong IMU: $(json_get "$dir/status.json" 'j["status"][0]["drift"]')"
  [ "$(json_get "$dir/status.json" 'j["status"][0]["drift"]["policy"]')" = notify ] || fail "policy"
  "$legcal" status --device cafe0005 | grep -q "drift watch (notify): slipped.*IMU B moved" || fail "text status"
  [ "$(json_get "$dir/state/00000000cafe0005.json" 'j["drift_reports"][-1]["imu"]')" = B ] || fail "state file"
  printf 'drift_watch = sometimes\n' >"$dir/bad.conf"
  rc=0
  "$legcald" --config "$dir/bad.conf" 2>"$dir/err.txt" || rc=$?
  [ "$rc" -eq 1 ] && grep -q "key 'drift_watch'" "$dir/err.txt" || fail "bad policy: $(cat "$dir/err.txt")"
  ;;
config)
  printf 'window_s = 20\nwindow = 3\n' >"$dir/bad.conf"
  rc=0
  "$legcald" --config "$dir/bad.conf" 2>"$dir/err.txt" || rc=$?
  [ "$rc" -eq 1 ] || fail "bad config exited $rc"
  grep -q "bad.conf:2: key 'window'" "$dir/err.txt" || fail "error does not name line and key: $(cat "$dir/err.txt")"
  printf 'excitation_target = 2\n' >"$dir/bad2.conf"
  rc=0
  "$legcald" --config "$dir/bad2.conf" 2>"$dir/err2.txt" || rc=$?
  [ "$rc" -eq 1 ] && grep -q "bad2.conf:1: key 'excitation_target'" "$dir/err2.txt" || fail "range error: $(cat "$dir/err2.txt")"
  printf 'window_s = 25\nsim_dir = off\n' >"$dir/good.conf"
  "$legcald" --config "$dir/good.conf" --check-config >"$dir/eff.txt" || fail "--check-config exited $?"
  grep -q "^window_s = 25$" "$dir/eff.txt" && grep -q "^sim_dir = off$" "$dir/eff.txt" || fail "effective config"
  "$legcald" --config "$(dirname "$0")/../../host/daemon/dist/legcald.conf" --check-config >/dev/null ||
    fail "the shipped dist/legcald.conf does not validate"
  "$legcald" --help | grep -q -- "--check-config" || fail "--help"
  "$legcal" --help | grep -q "devices" || fail "legcal --help lacks devices"
  # Without a daemon the CLI says so and exits 1.
  rc=0
  LEGCAL_SOCKET="$dir/none.sock" "$legcal" devices 2>"$dir/err3.txt" || rc=$?
  [ "$rc" -eq 1 ] && grep -q "is legcald running" "$dir/err3.txt" || fail "no-daemon message: $(cat "$dir/err3.txt")"
  ;;
*)
  fail "unknown case"
  ;;
esac
echo "daemon $case: all checks passed"

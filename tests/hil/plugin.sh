#!/usr/bin/env bash
# A full plug-in calibration through one link: the replay fake (`legcal replay`: the firmware's linux board playing
# a recording) as the device, legcald finding it on that link, `legcal calibrate --attach` to the end, lever arms
# pushed, acked and read back. Then the same again with faults injected on the device's link (drop, corrupt,
# duplicate, reorder, stall, disconnect, a slow host, and bus-off on CAN): legcald must survive, and a result it
# calls verified must be what the device holds, which a fresh boot of the device on the same NV file shows.
#
#   plugin.sh LEGCAL LEGCALD LEGCAL_HUB_LINUX KIND [RECORDING.csv | X-IO-EXPORT-DIR]
#   KIND: can_fd (vcan0, CAN FD) | can_classic (the hub on can0, legcald on can1: two SJA1000s on one bus) |
#         hidraw | libusb (a USB gadget on dummy_udc, hidapi's hidraw or libusb backend) | uhid | local (the sim
#         transport, for a run on any machine)
# Without a recording the hub replays tests/data/hub_window_34s_100hz.bin, a simulated suit; a directory is an x-io
# lower-body export, imported with `legcal import-xio`. Prints one line per run:
#   LEGCAL-PLUGIN kind=K run=clean|faults outcome=O frames_per_s=F lost=N bad_crc=N ...
# followed by the hub's own counters (legcal-hub-linux: hub: ... / link: ...), so each lost sample can be placed:
# lost = lost_overrun (hub main loop late) + lost_link (link sequence gaps) + lost_unsent (hub link full).
set -euo pipefail
legcal="$1"
legcald="$2"
hub="$3"
kind="$4"
recording="${5:-}"
dir="$(mktemp -d "${TMPDIR:-/tmp}/legcal_plugin_XXXXXX")"
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  for p in "${pids[@]}"; do wait "$p" 2>/dev/null || true; done
  rm -rf "$dir"
}
trap cleanup EXIT
[ -n "${LEGCAL_PLUGIN_KEEP:-}" ] && trap - EXIT
fail() {
  echo "FAIL (plugin $kind): $*" >&2
  # A daemon that is gone says how (an exit status above 128 is a signal) and the kernel may say why.
  if [ "${daemon_pid:-0}" -gt 0 ] && ! kill -0 "$daemon_pid" 2>/dev/null; then
    local drc=0
    wait "$daemon_pid" 2>/dev/null || drc=$?
    echo "legcald (pid $daemon_pid) is gone: exit status $drc" >&2
    dmesg 2>/dev/null | tail -n 5 >&2 || true
  fi
  for f in "$dir"/legcald.log "$dir"/hub*.log; do
    [ -f "$f" ] && { echo "--- $(basename "$f") ---" >&2; tail -n 25 "$f" >&2; }
  done
  exit 1
}
json_get() {  # file python-expression-on-j
  python3 -c "import json,sys; j=json.load(open(sys.argv[1])); print($2)" "$1"
}
serial=00000000ca11ab1e
export LEGCAL_SOCKET="$dir/legcald.sock"

# Link, daemon keys and hub options per kind. Hub time runs at 2x real time where the link has room for it.
hub_link=()
speed=2
can=0
daemon_link="usb = false"
case "$kind" in
  can_fd) hub_link=(--can vcan0 --can-fd); daemon_link=$'usb = false\ncan_interfaces = vcan0\ncan_fd = true'; can=1 ;;
  # 1 Mbit/s classic CAN carries one 100 Hz suit (about 2,600 frames/s), not two: real time.
  can_classic) hub_link=(--can can0); daemon_link=$'usb = false\ncan_interfaces = can1\ncan_fd = false'; can=1; speed=1 ;;
  # The guest's one emulated CPU runs the hub, legcald and the kernel's USB or uhid stack: real time.
  hidraw | libusb) hub_link=(--usb-gadget auto); daemon_link=$'usb = true\nhid_backend = '"$kind"; speed=1 ;;
  uhid) hub_link=(--uhid); daemon_link=$'usb = true\nhid_backend = hidraw'; speed=1 ;;
  local) hub_link=(--hid-socket "$dir/sim/suit.hid.sock"); daemon_link="usb = false" ;;
  *) fail "unknown kind" ;;
esac
# A sanitized build (tests/hil/run.sh without LEGCAL_HIL_TOOLS runs the debug one) is several times slower in the
# emulated CPU: at 2x the CAN FD hub overran a third of its instants, and on USB at 1x a quarter (the 18.6 s x-io
# recording ended before a window was whole), so there the hub clock runs at half those speeds (classic CAN stays
# at 1x). The guest's one CPU also runs legcald's solve right before the push, so the hub overruns in bursts there
# and SetLeverArms went unanswered within 4 x 500 ms. legcald is configured as for a slow host (keys of
# host/daemon/README.md): Acks may take 2 s (the interpolation of gaps up to 0.2 s is set for every guest run below).
# Losses are still counted and printed.
slow_guest=""
if grep -q __asan_init "$hub" 2>/dev/null; then
  case "$kind" in
    can_fd) speed=1 ;;
    hidraw | libusb | uhid) speed=0.5 ;;
  esac
  slow_guest=$'command_timeout_ms = 2000'
fi
sim_dir=off
[ "$kind" = local ] && sim_dir="$dir/sim"
mkdir -p "$dir/sim" "$dir/state" "$dir/state2"
cat >"$dir/legcald.conf" <<EOF
control_socket = $LEGCAL_SOCKET
state_dir = $dir/state
sim_dir = $sim_dir
$daemon_link
can_probe_interval_ms = 500
scan_interval_ms = 200
window_s = 8
max_window_s = 60
# The live excitation meter reads the closed form's sigma without the relative heading the pipeline estimates, and
# on the hub's fused stream of the simulated suit it stays far below the gate's accuracy (a knee 2 sigma of tens of
# centimetres against millimetres solved): the window ends at window_s and the gate alone decides the push.
excitation_target = 0
# These runs test the device path, not the gate (tests/unit and tests/cli/daemon.sh do): the honest 2 sigma of an
# 8 s window of the real x-io recording through the hub is 13-21 cm (the pelvis barely turns), so the push path is
# tested with a gate that asks for 50 cm.
gate_max_2sigma_m = 0.5
# The guest's one emulated CPU runs the hub, legcald and the kernel's stack: the hub overruns in bursts (a faults
# run on uhid lost 109 samples in bursts, and no 8 s stretch without a gap over 5 samples was left before the
# recording ended). Gaps of up to 0.2 s are interpolated instead of restarting the window; losses are still counted.
max_interpolated_gap = 20
log_level = debug
$slow_guest
EOF

truth=()
if [ -d "$recording" ]; then
  "$legcal" import-xio "$recording" --out "$dir/xio1.csv" >"$dir/import.txt" || fail "import-xio exited $?"
  # The export has 18.6 s common to the three sensors; in the sanitized guest a plug-in window sometimes needed
  # more than that (CI: the libusb clean run once never completed before the recording, and the device, ended).
  # Played twice in a row: a seam the window restarts at, and room for a whole window after it.
  python3 - "$dir/xio1.csv" "$dir/xio.csv" <<'PY' || fail "cannot double the x-io recording"
import sys
src, dst = sys.argv[1:3]
lines = open(src).read().splitlines()
head = [l for l in lines if l.startswith("#")]
rows = [l for l in lines if not l.startswith("#")]
header, data = rows[0], rows[1:]
t = [float(r.split(",", 1)[0]) for r in data]
shift = t[-1] - t[0] + (t[1] - t[0])
again = ["%.6f,%s" % (float(r.split(",", 1)[0]) + shift, r.split(",", 1)[1]) for r in data]
open(dst, "w").write("\n".join(head + [header] + data + again) + "\n")
PY
  recording="$dir/xio.csv"
elif [ -z "$recording" ]; then
  # The simulated suit of tests/data (34 s of type-1 motion with consumer-MEMS errors, as the chips' register
  # counts; the simulator's true lever arms in its header): the guest runs product binaries only, no simulator.
  # Played from 13 s on, past the motion's axis-isolation phase (one joint axis at a time, little excitation), so
  # the plug-in window starts in the whole-leg motion: 21 s of it, as the suit once simulated here had 20 s.
  recording="$(cd "$(dirname "${BASH_SOURCE[0]}")/../data" && pwd)/hub_window_34s_100hz.bin"
  python3 - "$recording" "$dir/hub.window" <<'PY' || fail "cannot cut the hub window"
import struct, sys
src, dst = sys.argv[1:3]
b = open(src, "rb").read()
header, count = struct.unpack_from("<II", b, 4)  # header size, sample count (tests/target/make_hub_window.py)
skip = 1300  # 13 s at 100 Hz
h = bytearray(b[:header])
struct.pack_into("<I", h, 8, count - skip)
open(dst, "wb").write(bytes(h) + b[header + 54 * skip:])
PY
fi

daemon_pid=0
start_daemon() {
  rm -f "$LEGCAL_SOCKET"
  "$legcald" --config "$dir/legcald.conf" >>"$dir/legcald.log" 2>&1 &
  daemon_pid=$!
  pids+=($daemon_pid)
  for _ in $(seq 100); do [ -S "$LEGCAL_SOCKET" ] && break; sleep 0.1; done
  [ -S "$LEGCAL_SOCKET" ] || fail "legcald did not create its socket"
}
start_daemon

hub_pid=0
start_hub() {  # log-name [more hub options]
  local log="$1"
  shift
  # The recording becomes a hub window once (CSV parsing and conversion are seconds in the sanitized guest);
  # later boots replay that window.
  local src=("$recording" "${truth[@]}" --window-out "$dir/hub.window")
  [ -s "$dir/hub.window" ] && src=("$dir/hub.window")
  "$legcal" replay "${src[@]}" --hub "$hub" "${hub_link[@]}" \
    --serial "0x$serial" --nv "$dir/hub.nv" --time real --speed "$speed" --stats "$@" >"$dir/$log.log" 2>&1 &
  hub_pid=$!
  pids+=($hub_pid)
}
stop_hub() {
  kill -TERM "$hub_pid" 2>/dev/null || true
  wait "$hub_pid" 2>/dev/null || true
}

run() {  # name attach|new [fault options]
  local name="$1" how="$2"
  shift 2
  start_hub "hub-$name" "$@"
  "$legcal" devices --wait-for 1 --timeout 60 >/dev/null || fail "$name: the device did not appear"
  local rc=0 t0 t1 attach=()
  # The first run is the plug-in calibration legcald starts by itself; later ones ask for a new window (on CAN the
  # daemon may not have noticed that the previous device went, so following "the last operation" could be stale).
  [ "$how" = attach ] && attach=(--attach)
  # What legcald had ingested from this device before (a device it found streams at once), so that samples/s is
  # this calibration's.
  "$legcal" status --device "$serial" --json >"$dir/$name.before.json" 2>/dev/null || true
  t0=$(date +%s.%N)
  # The recording ends (and the device with it) long before this: a hang here is a daemon that never gave up.
  timeout 150 "$legcal" calibrate "${attach[@]}" --device "$serial" --json --quiet >"$dir/$name.json" || rc=$?
  t1=$(date +%s.%N)
  [ -s "$dir/$name.json" ] || fail "$name: calibrate printed nothing (exit $rc)"
  "$legcal" status --device "$serial" --json >"$dir/$name.status.json" || fail "$name: status exited $?"
  stop_hub
  # One python3 for everything the run's two answers say (each start is a second or so in the emulated CPU):
  # the LEGCAL-PLUGIN line, then outcome, acked, message, and the pushed record and result as files.
  local summary line outcome acked message
  summary="$(python3 - "$dir/$name.json" "$dir/$name.status.json" "$dir/$name" "$kind" "$name" "$rc" "$t0" "$t1" \
    "$dir/$name.before.json" <<'PY'
import json, sys
res, stat, base, kind, name, rc, t0, t1, before = sys.argv[1:10]
j = json.load(open(res))
s = json.load(open(stat))["status"][0]
try:
    s0 = json.load(open(before))["status"][0]["ingest"]["samples"]
except (OSError, ValueError, LookupError, TypeError):
    s0 = 0
o = j["outcome"]
wall = float(t1) - float(t0)
link = " ".join("%s=%s" % (k, s["link_stats"][k]) for k in ("packets_rx", "bad_crc", "lost_packets", "duplicates", "late", "kernel_drops") if k in s["link_stats"])
ing = " samples=%s lost=%s lost_overrun=%s lost_link=%s lost_unsent=%s interpolated=%s" % tuple(
    s["ingest"].get(k, "?") for k in ("samples", "lost", "lost_overrun", "lost_link", "lost_unsent", "interpolated"))
print("LEGCAL-PLUGIN kind=%s run=%s outcome=%s rc=%s wall_s=%.1f samples_per_s=%.0f %s%s restarts=%s" % (
    kind, name, o["outcome"], rc, wall, (s["ingest"]["samples"] - s0) / wall, link, ing, o.get("window_restarts", 0)))
print(o["outcome"])
print(o.get("acked"))
print(" ".join(str(o.get("message", "")).split()))
if o["outcome"] == "verified":
    open(base + ".pushed", "w").write(o["record"]["record_hex"] + "\n")
    open(base + ".result.json", "w").write(json.dumps(o.get("result")))
elif o.get("acked") and "record" in o:
    # The hub acked the record but the read-back did not confirm it: the hub may hold it.
    open(base + ".acked", "w").write(o["record"]["record_hex"] + "\n")
PY
)" || fail "$name: cannot read the answers"
  { read -r line; read -r outcome; read -r acked; read -r message || true; } <<<"$summary"  # $() ate an empty message
  echo "$line"
  # The device's side of the same run (printed by the hub on exit): its overruns (instants its main loop came too
  # late for, which the host counts as lost_overrun), the SampleFrames its link could not take (frames_not_sent,
  # the host's lost_unsent) and its link's drops, next to the host's lost_link (sequence gaps on the wire, in the
  # kernel or in a host queue).
  grep -E '^legcal-hub-linux: (hub|link|faults):' "$dir/hub-$name.log" || true
  if [ "$outcome" = verified ]; then
    [ "$rc" -eq 0 ] || fail "$name: verified but exit $rc"
    [ "$acked" = True ] || fail "$name: verified without an Ack"
    if [ ${#truth[@]} -gt 0 ]; then
      "$legcal" compare "$dir/$name.result.json" "$dir/truth.json" | grep 'RMSE' || true
    fi
  else
    [ "$rc" -ne 0 ] || fail "$name: outcome $outcome but exit 0"
    [ -n "$message" ] || fail "$name: outcome $outcome says nothing"
    echo "  $name: $message"
  fi
  LAST_OUTCOME="$outcome"
}

# 1. Clean: must verify.
run clean attach
[ "$LAST_OUTCOME" = verified ] || fail "clean run: outcome $LAST_OUTCOME: $(cat "$dir/clean.json")"

# 2. Faults on the device's link. The daemon must live through them and tell the truth about the push.
# Early in the recording, so that a full window fits after them even in the 18.6 s x-io one.
# A slow host takes a quarter more than the 100 Hz stream needs (a SampleFrame is 2 HID reports or 2 CAN FD frames,
# 16 classic frames): the stream fits, the bursts after a stall or with the replies do not.
slow_host=250
[ "$kind" = can_classic ] && slow_host=2000
faults="drop=0.003,corrupt=0.003,dup=0.005,reorder=0.005,stall=1.5:0.3,disconnect=3:0.5,slow-host=$slow_host"
[ "$can" -eq 1 ] && faults+=",bus-off=4.5:0.3"
faults="${LEGCAL_PLUGIN_FAULTS:-$faults}"
run faults new --fault "$faults" --fault-seed 7
"$legcal" devices >/dev/null || fail "legcald is gone after the faults"

# 3. A fresh boot of the device on the same NV, read by a fresh legcald with an empty state directory (nothing
# cached): what the device holds is what the daemon last called verified, or, when the faults run's record was
# acked but not confirmed by its read-back (the outcome said so), possibly that one. Never anything else.
also=""
if [ "$LAST_OUTCOME" = verified ]; then
  expect="$(cat "$dir/faults.pushed")"
else
  expect="$(cat "$dir/clean.pushed")"
  [ -f "$dir/faults.acked" ] && also="$(cat "$dir/faults.acked")"
fi
kill -TERM "$daemon_pid"
wait "$daemon_pid" 2>/dev/null || true
sed -i "s|^state_dir = .*|state_dir = $dir/state2|" "$dir/legcald.conf"
start_daemon
start_hub hub-readback
"$legcal" devices --wait-for 1 --timeout 60 >/dev/null || fail "read-back: the device did not appear"
held=""
for _ in $(seq 100); do
  "$legcal" show --device "$serial" --json >"$dir/show.json" 2>/dev/null || true
  held="$(json_get "$dir/show.json" 'j["show"]["current"]["record_hex"]' 2>/dev/null || true)"
  [ -n "$held" ] && [ "$held" != None ] && break
  sleep 0.1
done
if [ "$held" = "$expect" ]; then
  echo "LEGCAL-PLUGIN kind=$kind readback=ok"
elif [ -n "$also" ] && [ "$held" = "$also" ]; then
  echo "LEGCAL-PLUGIN kind=$kind readback=ok (the record acked but unconfirmed in the faults run)"
else
  fail "the rebooted device holds a different record than the one reported verified"
fi
stop_hub

#!/usr/bin/env bash
# legcald's /metrics (--http): off by default; with `http = 0` it listens on 127.0.0.1 (a free port, from its log)
# and serves the Prometheus text format. One simulated suit (legcal-hub-sim, virtual hub time) is plugged in and
# calibrated: the scrapes show it connected with samples received and increasing, none lost, the calibration
# counted under its outcome and, when verified, its push latency in the histogram; other paths and methods get a 4xx and legcald keeps serving.
# usage: metrics.sh LEGCALD LEGCAL HUB_SIM
set -euo pipefail
legcald="$1" legcal="$2" hub_sim="$3"
dir="$(mktemp -d /tmp/legcal_metrics_XXXXXX)"
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  for p in "${pids[@]}"; do wait "$p" 2>/dev/null || true; done
  rm -rf "$dir"
}
trap cleanup EXIT
fail() {
  echo "FAIL: $*" >&2
  tail -n 30 "$dir/legcald.log" >&2 || true
  exit 1
}
mkdir -p "$dir/sim" "$dir/state"
export LEGCAL_SOCKET="$dir/legcald.sock"
conf() {
  printf 'control_socket = %s\nstate_dir = %s\nsim_dir = %s\nusb = false\nscan_interval_ms = 100\nwindow_s = 20\n%s\n' \
    "$LEGCAL_SOCKET" "$dir/state" "$dir/sim" "$1" >"$dir/legcald.conf"
}

conf ""
"$legcald" --config "$dir/legcald.conf" --check-config | grep -qx 'http = off' || fail "http is not off by default"

for bad in 1.2.3:80 127.0.0.1:70000 "[::1]"; do
  conf "http = $bad"
  out="$("$legcald" --config "$dir/legcald.conf" --check-config 2>&1)" && fail "http = $bad accepted"
  grep -q ":7: key 'http'" <<<"$out" || fail "http = $bad: the error names no line and key: $out"
done
conf "http = 9100"
"$legcald" --config "$dir/legcald.conf" --check-config | grep -qx 'http = 127.0.0.1:9100' || fail "PORT alone is not 127.0.0.1"

conf "http = 0"
"$legcald" --config "$dir/legcald.conf" >"$dir/legcald.log" 2>&1 &
pids+=($!)
port=""
for _ in $(seq 100); do
  port="$(sed -n 's/.*http listening on 127\.0\.0\.1:\([0-9]*\) .*/\1/p' "$dir/legcald.log")"
  [ -n "$port" ] && [ -S "$LEGCAL_SOCKET" ] && break
  sleep 0.1
done
[ -n "$port" ] || fail "legcald did not report its HTTP port on 127.0.0.1"

# scrape PATH [METHOD]: the body on stdout when the status is 200 and the type Prometheus' text format; else the
# status on stdout and exit 3. curl sends the path as given (--path-as-is), "../" included.
scrape() {
  local out
  out="$(curl -sS --path-as-is --max-time 5 -X "${2:-GET}" ${2:+--data x} -o "$dir/body" \
    -w '%{http_code} %{content_type}' "http://127.0.0.1:$port$1")" || return 1
  case "$out" in
    "200 text/plain; version=0.0.4"*) cat "$dir/body" ;;
    *) echo "${out%% *}"; return 3 ;;
  esac
}
# value FILE SAMPLE: the value of one sample line (name with labels), or nothing.
value() { awk -v s="$2" '$1 == s { print $2 }' "$1"; }

scrape /metrics >"$dir/m0.txt" || fail "first scrape failed"
[ "$(value "$dir/m0.txt" legcal_devices_connected)" = 0 ] || fail "devices connected before any suit: $(cat "$dir/m0.txt")"
grep -qx 'legcal_build_info{version="[0-9.]*"} 1' "$dir/m0.txt" || fail "no legcal_build_info"
# Every sample's family has HELP and TYPE, and every name is prefixed legcal_.
python3 - "$dir/m0.txt" <<'PY' || fail "exposition format"
import re, sys
typed = set()
for line in open(sys.argv[1]):
    line = line.rstrip("\n")
    m = re.match(r"# TYPE (\S+) (counter|gauge|histogram)$", line)
    if m:
        typed.add(m.group(1))
        continue
    if line.startswith("# HELP legcal_"):
        continue
    m = re.match(r"([a-z_]+)(\{[^}]*\})? (\S+)$", line)
    if not m or not m.group(1).startswith("legcal_"):
        sys.exit(f"bad line {line!r}")
    base = re.sub(r"_(bucket|sum|count)$", "", m.group(1))
    if m.group(1) not in typed and base not in typed:
        sys.exit(f"no TYPE before {line!r}")
    float(m.group(3))
PY

serial=5eed0042
"$hub_sim" --hid-socket "$dir/sim/$serial.hid.sock" --serial "0x$serial" --seed 3 --noise none \
  --time virtual --nv "$dir/hub.nv" >"$dir/hub.log" 2>&1 &
pids+=($!)
"$legcal" devices --wait-for 1 --timeout 20 >/dev/null || fail "the suit did not appear"
# The calibration's outcome, whatever it is (exit 3: solved but not trustworthy), is what the counter must show.
"$legcal" calibrate --attach --device "$serial" --json --quiet >"$dir/cal.json" || [ $? -eq 3 ] ||
  fail "calibrate: $(cat "$dir/cal.json")"
outcome="$(sed -n 's/^    "outcome": "\([a-z_]*\)",$/\1/p' "$dir/cal.json" | head -n 1)"
[ -n "$outcome" ] || fail "no outcome in $(cat "$dir/cal.json")"
scrape /metrics >"$dir/m1.txt" || fail "scrape after the calibration failed"
sleep 0.3
scrape /metrics >"$dir/m2.txt" || fail "second scrape failed"
dev="{device=\"00000000$serial\"}"
[ "$(value "$dir/m2.txt" legcal_devices_connected)" = 1 ] || fail "not 1 device connected: $(cat "$dir/m2.txt")"
[ "$(value "$dir/m2.txt" "legcal_device_connected$dev")" = 1 ] || fail "no per-device line for $serial"
r1="$(value "$dir/m1.txt" "legcal_samples_received_total$dev")"
r2="$(value "$dir/m2.txt" "legcal_samples_received_total$dev")"
[ -n "$r1" ] && [ "$r1" -ge 2000 ] || fail "samples received after a 20 s window at 100 Hz: '$r1'"
[ "$r2" -gt "$r1" ] || fail "samples received did not increase ($r1 -> $r2)"
[ "$(value "$dir/m2.txt" "legcal_samples_lost_total$dev")" = 0 ] || fail "samples lost on a lossless link"
[ "$(value "$dir/m2.txt" "legcal_calibrations_total{outcome=\"$outcome\"}")" = 1 ] ||
  fail "the $outcome calibration not counted: $(grep calibrations_total "$dir/m2.txt")"
[ "$(grep -c '^legcal_calibrations_total{' "$dir/m2.txt")" = 1 ] || fail "more than one outcome counted"
verified=0
[ "$outcome" = verified ] && verified=1
[ "$(value "$dir/m2.txt" legcal_push_latency_seconds_count)" = "$verified" ] || fail "push latency count"
[ "$(value "$dir/m2.txt" 'legcal_push_latency_seconds_bucket{le="+Inf"}')" = "$verified" ] || fail "+Inf bucket"

for bad in "/metrics/../etc/passwd GET" "/nothing GET" "/metrics POST"; do
  # shellcheck disable=SC2086 # path and method
  code="$(scrape $bad)" && fail "$bad was served"
  [[ "$code" == 4?? ]] || fail "$bad: status '$code', want 4xx"
done
scrape /metrics >/dev/null || fail "legcald stopped serving after bad requests"
echo "ok: /metrics on 127.0.0.1:$port"

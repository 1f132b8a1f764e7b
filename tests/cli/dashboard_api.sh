#!/usr/bin/env bash
# legcald's dashboard API without a browser (tests/browser/dashboard.py has the page): the token file (0600, 64 hex
# digits, new at each start), the page and its files, /api/status and /api/events carrying the control socket's
# status answer (the same JSON as `legcal status --json`), and what the write actions refuse: no or a wrong token
# (401), another Origin (403), another Host on loopback (421), bodies that are not one strict JSON object or carry a
# key the action does not take (400), an unknown device (404), an oversized body (413), other methods and paths
# (4xx), an oversized header or an unknown method (4xx); legcald keeps serving after all of it. One simulated suit, virtual hub time, no plug-in calibration.
# usage: dashboard_api.sh LEGCALD LEGCAL HUB_SIM
set -euo pipefail
legcald="$1" legcal="$2" hub_sim="$3"
dir="$(mktemp -d /tmp/legcal_dashapi_XXXXXX)"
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
printf 'control_socket = %s\nstate_dir = %s\nsim_dir = %s\nusb = false\nscan_interval_ms = 100\nwindow_s = 6\nhttp = 0\ncalibrate_on_connect = false\n' \
  "$LEGCAL_SOCKET" "$dir/state" "$dir/sim" >"$dir/legcald.conf"
start_daemon() {
  : >"$dir/legcald.log"
  "$legcald" --config "$dir/legcald.conf" >"$dir/legcald.log" 2>&1 &
  pids+=($!)
  port=""
  for _ in $(seq 100); do
    port="$(sed -n 's/.*http listening on 127\.0\.0\.1:\([0-9]*\) .*/\1/p' "$dir/legcald.log")"
    [ -n "$port" ] && [ -S "$LEGCAL_SOCKET" ] && break
    sleep 0.1
  done
  [ -n "$port" ] || fail "legcald did not report its HTTP port on 127.0.0.1"
  base="http://127.0.0.1:$port"
}
start_daemon
token_file="$dir/state/http.token"
[ "$(stat -c %a "$token_file")" = 600 ] || fail "token file mode $(stat -c %a "$token_file"), want 600"
token="$(cat "$token_file")"
[[ "$token" =~ ^[0-9a-f]{64}$ ]] || fail "token '$token' is not 64 hex digits"

# req METHOD PATH [curl options...]: prints the status code; the body is left in $dir/body.
req() {
  local method="$1" path="$2"
  shift 2
  curl -sS --path-as-is --max-time 5 -X "$method" -o "$dir/body" -w '%{http_code}' "$@" "$base$path"
}
expect() {  # CODE METHOD PATH [curl options...]
  local want="$1" got
  shift
  got="$(req "$@")" || fail "$*: curl failed"
  [ "$got" = "$want" ] || fail "$*: status $got, want $want: $(head -c 300 "$dir/body")"
}

# The page and its files, from legcald itself.
expect 200 GET /
grep -q '<script src="/app.js"' "$dir/body" || fail "the page does not load /app.js"
for f in /app.js /style.css; do expect 200 GET "$f"; done
[ "$(curl -sS -o /dev/null -w '%{content_type}' "$base/app.js")" = "text/javascript; charset=utf-8" ] ||
  fail "app.js content type"

serial=da5b00a1
"$hub_sim" --hid-socket "$dir/sim/$serial.hid.sock" --serial "0x$serial" --seed 3 --noise none --time virtual \
  --nv "$dir/hub.nv" >"$dir/hub.log" 2>&1 &
pids+=($!)
"$legcal" devices --wait-for 1 --timeout 20 >/dev/null || fail "the suit did not appear"

# /api/status is the control socket's status answer: the same keys, per device, as `legcal status --json`.
expect 200 GET /api/status
"$legcal" status --json >"$dir/cli.json" || fail "legcal status"
python3 - "$dir/body" "$dir/cli.json" <<'PY' || fail "/api/status differs from legcal status --json"
import json, sys
http, cli = (json.load(open(p)) for p in sys.argv[1:3])
def shape(j):
    return [list(j)] + [[s["serial"], list(s), list(s["operation"]), list(s["ingest"])] for s in j["status"]]
assert http["ok"] is True and len(http["status"]) == 1, http
assert shape(http) == shape(cli), (shape(http), shape(cli))
PY
# /api/events: server-sent events, each one status answer.
curl -sN --max-time 2 "$base/api/events" >"$dir/events" || true
python3 - "$dir/events" <<'PY' || fail "/api/events: $(head -c 300 "$dir/events")"
import json, sys
events = [l[6:] for l in open(sys.argv[1]).read().split("\n") if l.startswith("data: ")]
assert len(events) >= 2, f"{len(events)} events in 2 s"
for e in events:
    j = json.loads(e)
    assert j["ok"] is True and j["status"][0]["serial"] == "00000000da5b00a1", j
PY
expect 200 GET "/api/devices/$serial/history"
expect 404 GET /api/devices/0123/history

auth=(-H "Authorization: Bearer $token")
cal="/api/devices/$serial/calibrate"
expect 401 POST "$cal" -d ''
grep -q '"unauthorized"' "$dir/body" || fail "401 without its error code"
expect 401 POST "$cal" -d '' -H "Authorization: Bearer ${token%?}0"
expect 401 POST "$cal" -d '' -H "Authorization: $token"
expect 401 POST "$cal" -d '' -H "Cookie: token=$token"
expect 403 POST "$cal" -d '' "${auth[@]}" -H "Origin: http://attacker.example"
expect 403 POST "$cal" -d '' "${auth[@]}" -H "Origin: null"
expect 421 GET /api/status -H "Host: attacker.example:$port"
expect 421 POST "$cal" -d '' "${auth[@]}" -H "Host: attacker.example:$port"
for body in '[]' '{' '{"window_s": 10} x' '{"window_s": 10, "window_s": 12}' '{"follow": true}' '{"device": "x"}' \
  '{"window_s": "10"}' '{"window_s": 1}' '{"push": 1}' '"calibrate"'; do
  expect 400 POST "$cal" "${auth[@]}" --data-raw "$body"
done
expect 400 POST "/api/devices/$serial/cancel" "${auth[@]}" --data-raw '{"window_s": 10}'
expect 404 POST /api/devices/0123/calibrate -d '' "${auth[@]}"
head -c 5000 /dev/zero | tr '\0' ' ' >"$dir/big"
expect 413 POST "$cal" "${auth[@]}" --data-binary "@$dir/big"
for m in "DELETE /api/status" "PUT $cal" "GET $cal" "POST /api/status" "GET /../state/http.token" \
  "GET /api/devices/../../etc/passwd" "GET /http.token" "GET /app_js" "GET /index.html/" "POST /api/devices/$serial/solve"; do
  # shellcheck disable=SC2086 # method and path
  code="$(req $m -d '' "${auth[@]}")" || fail "$m: curl failed"
  [[ "$code" == 4?? ]] || fail "$m: status $code, want 4xx"
done
# Malformed HTTP: a header over cpp-httplib's limit, an unknown method.
big="$(head -c 20000 /dev/zero | tr '\0' a)"
for opts in "-H X-Big:$big" "-X FOO"; do
  # shellcheck disable=SC2086 # curl options
  code="$(curl -sS --max-time 5 -o /dev/null -w '%{http_code}' $opts "$base/api/status")" || fail "curl failed"
  [[ "$code" == 4?? ]] || fail "${opts:0:12}...: status $code, want 4xx"
done
expect 200 GET /api/status

# Accepted: the socket's own commands (a new window without push, 60 s of hub time; cancelled at once).
expect 200 POST "$cal" "${auth[@]}" --data-raw '{"window_s": 60, "push": false}'
grep -q '"op":' "$dir/body" || fail "calibrate answered without an op: $(cat "$dir/body")"
expect 200 POST "/api/devices/$serial/cancel" -d '' "${auth[@]}" -H "Origin: $base"
expect 200 GET /api/status
python3 - "$dir/body" <<'PY' || fail "the cancel did not reach the session"
import json, sys
op = json.load(open(sys.argv[1]))["status"][0]["operation"]
assert op["state"] == "idle" and op["outcome"]["outcome"] == "cancelled", op
PY

# A new token at each start.
kill "${pids[0]}"
wait "${pids[0]}" 2>/dev/null || true
start_daemon
[ "$(cat "$token_file")" != "$token" ] || fail "the token did not change on restart"
expect 401 POST "$cal" -d '' "${auth[@]}"
echo "ok: dashboard API on 127.0.0.1:$port"

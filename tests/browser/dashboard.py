#!/usr/bin/env python3
"""legcald's dashboard in a real browser: Debian's chromium, headless, driven over the DevTools protocol on a pipe
(--remote-debugging-pipe: NUL-terminated JSON on fds 3 and 4; only the standard library here). legcald serves the
page (http = 127.0.0.1:0; no calibration on connect) and one simulated suit (legcal-hub-sim, real time) is
plugged in while the page is open. Checked on the page: the suit's card appears, a write without the token is
refused (401; with the token but another Origin 403; the page's button sends nothing), and after the token is pasted
into the page a calibration started with its button shows its excitation meter moving during the window and ends
verified, with the gate's verdict shown per joint. No script
error may be thrown on the page. A screenshot is written to SCREENSHOT.

usage: dashboard.py LEGCALD HUB_SIM SCREENSHOT
Exit 77 (skipped) when no chromium is installed, unless LEGCAL_REQUIRE_BROWSER=1: `tools/run test` sets it and
installs chromium, so there a missing browser is a failure.
"""
import base64
import json
import os
import queue
import re
import shutil
import subprocess
import sys
import tempfile
import threading
import time
import urllib.error
import urllib.request

SERIAL = "00000000da5b0001"


class Failure(Exception):
    pass


class Browser:
    """One headless chromium; commands go to one page target (flat session)."""

    def __init__(self, exe, profile):
        to_child_r, self._to_child = os.pipe()
        self._from_child, from_child_w = os.pipe()

        def fds():
            os.dup2(to_child_r, 3)
            os.dup2(from_child_w, 4)

        args = [exe, "--headless", "--remote-debugging-pipe", "--user-data-dir=" + profile, "--no-first-run",
                "--no-default-browser-check", "--disable-gpu", "--disable-extensions", "--disable-sync",
                "--disable-dev-shm-usage",  # containers give /dev/shm 64 MB
                "--window-size=1400,1000", "about:blank"]
        if os.geteuid() == 0:
            args.insert(1, "--no-sandbox")  # chromium refuses to run as root with its sandbox
        self.proc = subprocess.Popen(args, preexec_fn=fds, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                     close_fds=False)
        os.close(to_child_r)
        os.close(from_child_w)
        self._next = 0
        self._answers = {}
        self._cv = threading.Condition()
        self.events = queue.Queue()
        self.exceptions = []
        threading.Thread(target=self._read, daemon=True).start()
        self.session = None
        targets = self.call("Target.getTargets")["targetInfos"]
        page = next(t for t in targets if t["type"] == "page")
        self.session = self.call("Target.attachToTarget", targetId=page["targetId"], flatten=True)["sessionId"]
        self.call("Runtime.enable")
        self.call("Page.enable")

    def _read(self):
        buf = b""
        while True:
            chunk = os.read(self._from_child, 65536)
            if not chunk:
                break
            buf += chunk
            while b"\0" in buf:
                raw, buf = buf.split(b"\0", 1)
                msg = json.loads(raw)
                if "id" in msg:
                    with self._cv:
                        self._answers[msg["id"]] = msg
                        self._cv.notify_all()
                elif msg.get("method") == "Runtime.exceptionThrown":
                    self.exceptions.append(msg["params"]["exceptionDetails"])
                else:
                    self.events.put(msg)

    def call(self, method, timeout=10.0, **params):
        self._next += 1
        i = self._next
        msg = {"id": i, "method": method, "params": params}
        if self.session:
            msg["sessionId"] = self.session
        os.write(self._to_child, json.dumps(msg).encode() + b"\0")
        with self._cv:
            if not self._cv.wait_for(lambda: i in self._answers, timeout):
                raise Failure(f"chromium did not answer {method}")
            answer = self._answers.pop(i)
        if "error" in answer:
            raise Failure(f"{method}: {answer['error']}")
        return answer["result"]

    def js(self, expression):
        """The value of a JS expression on the page (promises awaited)."""
        r = self.call("Runtime.evaluate", expression=expression, returnByValue=True, awaitPromise=True)
        if "exceptionDetails" in r:
            raise Failure(f"page script {expression!r}: {r['exceptionDetails']}")
        return r["result"].get("value")

    def close(self):
        try:
            self.call("Browser.close", timeout=3)
        except Failure:
            pass
        try:
            self.proc.wait(5)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()


def wait_for(what, predicate, timeout_s):
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        v = predicate()
        if v:
            return v
        time.sleep(0.1)
    raise Failure(f"timed out waiting for {what}")


def post(url, headers):
    req = urllib.request.Request(url, data=b"", method="POST", headers=headers)
    try:
        with urllib.request.urlopen(req, timeout=5) as r:
            return r.status
    except urllib.error.HTTPError as e:
        return e.code


def main():
    legcald, hub_sim, screenshot = sys.argv[1:4]
    chromium = shutil.which("chromium")
    if chromium is None:
        if os.environ.get("LEGCAL_REQUIRE_BROWSER") == "1":
            print("FAIL: no chromium on PATH, and LEGCAL_REQUIRE_BROWSER=1 (tools/run test installs it)",
                  file=sys.stderr)
            return 1
        print("SKIP: no chromium (the Debian package chromium; tools/run test installs it)")
        return 77
    work = tempfile.mkdtemp(prefix="legcal_dash_")
    procs = []
    browser = None
    log_path = os.path.join(work, "legcald.log")
    try:
        os.makedirs(os.path.join(work, "sim"))
        sock = os.path.join(work, "legcald.sock")
        # The push path is tested with a gate at 20 cm: the hub's own fusion on the simulated wearer leaves a
        # misfit whose honest 2 sigma is several centimetres (as in the daemon tests). A hub in real time on a
        # loaded machine overruns now and then (tens of samples): those gaps are interpolated instead of
        # restarting the window, so the window ends in its 6 s whatever else the machine runs.
        with open(os.path.join(work, "legcald.conf"), "w") as f:
            f.write(f"control_socket = {sock}\nstate_dir = {work}/state\nsim_dir = {work}/sim\nusb = false\n"
                    "window_s = 6\nscan_interval_ms = 100\nhttp = 127.0.0.1:0\ngate_max_2sigma_m = 0.2\n"
                    "calibrate_on_connect = false\nmax_interpolated_gap = 100\n")
        log = open(log_path, "w")
        procs.append(subprocess.Popen([legcald, "--config", os.path.join(work, "legcald.conf")], stdout=log,
                                      stderr=subprocess.STDOUT))

        def port():
            m = re.search(r"http listening on 127\.0\.0\.1:(\d+) ", open(log_path).read())
            return m and m.group(1)

        base = "http://127.0.0.1:" + wait_for("legcald's HTTP port in its log", port, 10)
        token = open(os.path.join(work, "state", "http.token")).read().strip()

        browser = Browser(chromium, os.path.join(work, "profile"))
        browser.call("Page.navigate", url=base + "/")
        wait_for("the page to say it is live",
                 lambda: browser.js("document.querySelector('#live') && "
                                    "document.querySelector('#live').textContent") == "live", 10)

        # Plug in a suit in real time (a 6 s window: a dozen updates on the page while it fills).
        procs.append(subprocess.Popen([hub_sim, "--hid-socket", os.path.join(work, "sim", "dash.hid.sock"), "--serial",
                                       "0x" + SERIAL, "--seed", "3", "--noise", "none", "--time", "real", "--speed",
                                       "1", "--nv", os.path.join(work, "hub.nv")], stdout=subprocess.DEVNULL,
                                      stderr=subprocess.STDOUT))
        card = f"document.querySelector('.suit[data-serial=\"{SERIAL}\"]')"
        wait_for("the suit's card", lambda: browser.js(f"!!{card} && {card}.dataset.connected === 'true'"), 15)

        # Writes without the token are refused: from the page itself (same origin), and with the token from
        # another origin. The page's button before the token is given sends nothing.
        status = browser.js(f"fetch('/api/devices/{SERIAL}/calibrate', {{method: 'POST'}}).then(r => r.status)")
        if status != 401:
            raise Failure(f"a calibrate without the token got {status}, want 401")
        status = post(f"{base}/api/devices/{SERIAL}/calibrate",
                      {"Authorization": "Bearer " + token, "Origin": "http://attacker.example"})
        if status != 403:
            raise Failure(f"a calibrate from another origin got {status}, want 403")
        browser.js(f"{card}.querySelector('button.calibrate').click()")
        time.sleep(0.6)
        if browser.js(f"{card}.dataset.op") != "0":
            raise Failure("the page started a calibration without a token")

        # The token pasted into the page, then the page's Calibrate button.
        browser.js("document.querySelector('#token-button').click()")
        browser.js(f"document.querySelector('#token-input').value = {json.dumps(token)}")
        browser.js("document.querySelector('#token-save').click()")
        if browser.js("document.querySelector('#token-state').textContent") != "token set":
            raise Failure("the page did not keep the token")
        browser.js(f"{card}.querySelector('button.calibrate').click()")
        wait_for("the page's calibrate request to be accepted",
                 lambda: browser.js(f"{card}.querySelector('.action-result').dataset.status") == "200", 5)

        # The meter during the window: its scores as the page shows them, sampled while collecting.
        meter = (f"(() => {{ const c = {card}; return [c.dataset.state, c.dataset.op, "
                 "c.querySelector('.meter[data-joint=\"hip\"]').dataset.score, "
                 "c.querySelector('.meter[data-joint=\"knee\"]').dataset.score]; })()")
        seen = set()
        end = time.monotonic() + 45
        while time.monotonic() < end:
            state, op, hip, knee = browser.js(meter)
            if op == "1" and state == "collecting" and hip != "":
                seen.add((hip, knee))
            if op == "1" and state not in ("", "idle", "collecting"):
                break
            time.sleep(0.1)
        if len(seen) < 2:
            raise Failure(f"the excitation meter did not move during the window: {sorted(seen)}")
        wait_for("the calibration to finish",
                 lambda: browser.js(f"{card}.dataset.state") in ("done", "failed", "idle"), 60)
        outcome = wait_for("the outcome on the page", lambda: browser.js(
            f"{card}.querySelector('.outcome').textContent.startsWith('op 1:') && "
            f"{card}.querySelector('.outcome').dataset.outcome"), 5)
        if outcome != "verified":
            raise Failure(f"the calibration from the page ended {outcome}, not verified")
        verdicts = browser.js(f"[...{card}.querySelectorAll('.gate .verdict')].map(v => v.textContent)")
        if len(verdicts) != 2 or not all(": ok (" in v for v in verdicts):
            raise Failure(f"the gate's verdicts on the page: {verdicts}")
        rows = browser.js(f"{card}.querySelectorAll('.result tbody tr').length")
        if rows != 4:
            raise Failure(f"{rows} lever-arm rows in the result table, want 4")

        browser.js(f"{card}.querySelector('.history-box').open = true")
        wait_for("the history", lambda: browser.js(f"{card}.querySelectorAll('.history tbody tr').length") >= 1, 5)
        shot = browser.call("Page.captureScreenshot", format="png", captureBeyondViewport=True)
        with open(screenshot, "wb") as f:
            f.write(base64.b64decode(shot["data"]))
        if browser.exceptions:
            raise Failure(f"script errors on the page: {browser.exceptions}")
        print(f"ok: the dashboard on {base}: suit {SERIAL}, meter {len(seen)} values in the window, a "
              f"calibration from the page verified; screenshot {screenshot}")
        return 0
    except Failure as e:
        print(f"FAIL: {e}", file=sys.stderr)
        try:
            print("--- legcald log ---\n" + "".join(open(log_path).readlines()[-30:]), file=sys.stderr)
        except OSError:
            pass
        return 1
    finally:
        if browser:
            browser.close()
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            try:
                p.wait(5)
            except subprocess.TimeoutExpired:
                p.kill()
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())

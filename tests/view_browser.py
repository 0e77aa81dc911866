#!/usr/bin/env python3
"""Loads a `maploc view` page in headless Chromium and reads the page's own counter.

Speaks the DevTools protocol over --remote-debugging-pipe (fd 3: commands in, fd 4: replies out,
NUL-terminated JSON), so no WebSocket library is needed. The page's event stream never ends,
which keeps --dump-dom with a virtual-time budget from finishing; the protocol reads the DOM of
the running page instead.

usage: view_browser.py URL --min-poses N [--min-health M] [--timeout S] [--screenshot PNG]
Prints `pose updates: N, frames: F, time: ...` and exits 0 when the page counted at least N pose
updates within the timeout, 1 otherwise, 77 when no Chromium is installed.
"""
import argparse
import base64
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time


class DevTools:
    def __init__(self, chromium, user_dir):
        cmd_r, self.cmd_w = os.pipe()  # we write commands, Chromium reads fd 3
        self.out_r, out_w = os.pipe()  # Chromium writes replies to fd 4
        args = [chromium, "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
                "--disable-background-networking", "--disable-extensions", "--mute-audio",
                "--remote-debugging-pipe", "--user-data-dir=" + user_dir, "about:blank"]

        def fds():
            os.dup2(cmd_r, 3)
            os.dup2(out_w, 4)

        self.proc = subprocess.Popen(args, preexec_fn=fds, pass_fds=(3, 4), stdout=subprocess.DEVNULL,
                                     stderr=subprocess.DEVNULL)
        os.close(cmd_r)
        os.close(out_w)
        self.next_id = 0
        self.buf = b""

    def call(self, method, params=None, session=None, timeout=30):
        self.next_id += 1
        msg = {"id": self.next_id, "method": method, "params": params or {}}
        if session:
            msg["sessionId"] = session
        os.write(self.cmd_w, json.dumps(msg).encode() + b"\0")
        deadline = time.time() + timeout
        while time.time() < deadline:
            while b"\0" in self.buf:
                raw, self.buf = self.buf.split(b"\0", 1)
                reply = json.loads(raw)
                if reply.get("id") == self.next_id:
                    if "error" in reply:
                        raise RuntimeError(f"{method}: {reply['error']}")
                    return reply.get("result", {})
            chunk = os.read(self.out_r, 1 << 20)
            if not chunk:
                raise RuntimeError("Chromium closed the DevTools pipe")
            self.buf += chunk
        raise RuntimeError(f"{method}: no reply within {timeout} s")

    def close(self):
        try:
            self.call("Browser.close", timeout=5)
        except Exception:
            pass
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("url")
    ap.add_argument("--min-poses", type=int, default=1)
    ap.add_argument("--timeout", type=float, default=30.0)
    ap.add_argument("--min-health", type=int, default=0, help="modules the health panel must list")
    ap.add_argument("--screenshot", default="")
    ap.add_argument("--width", type=int, default=1280)
    ap.add_argument("--height", type=int, default=800)
    a = ap.parse_args()
    chromium = shutil.which("chromium") or shutil.which("chromium-browser") or shutil.which("google-chrome")
    if not chromium:
        print("SKIP: no chromium on PATH (Debian: apt-get install chromium; scripts/setup installs it)")
        return 77
    with tempfile.TemporaryDirectory(prefix="maploc-view-chromium-") as user_dir:
        dt = DevTools(chromium, user_dir)
        try:
            target = dt.call("Target.createTarget", {"url": "about:blank"})["targetId"]
            session = dt.call("Target.attachToTarget", {"targetId": target, "flatten": True})["sessionId"]
            dt.call("Emulation.setDeviceMetricsOverride",
                    {"width": a.width, "height": a.height, "deviceScaleFactor": 1, "mobile": False}, session)
            dt.call("Page.navigate", {"url": a.url}, session)
            expr = ("JSON.stringify({poses: Number(document.getElementById('pose-updates').textContent), "
                    "frames: Number(document.getElementById('frames').textContent), "
                    "time: document.getElementById('time').textContent, "
                    "conn: document.getElementById('conn').textContent, "
                    "health: document.querySelectorAll('#health tr.module').length})")
            state = {}
            deadline = time.time() + a.timeout
            while time.time() < deadline:
                r = dt.call("Runtime.evaluate", {"expression": expr, "returnByValue": True}, session)
                value = r.get("result", {}).get("value")
                if value:
                    state = json.loads(value)
                    if state["poses"] >= a.min_poses and state["health"] >= a.min_health:
                        break
                time.sleep(0.5)
            print(f"pose updates: {state.get('poses')}, frames: {state.get('frames')}, "
                  f"modules in the health panel: {state.get('health')}, time: {state.get('time')}, "
                  f"stream: {state.get('conn')}")
            ok = state.get("poses", 0) >= a.min_poses and state.get("health", 0) >= a.min_health
            if a.screenshot:
                time.sleep(0.5)  # one more frame drawn
                png = dt.call("Page.captureScreenshot", {"format": "png"}, session)["data"]
                with open(a.screenshot, "wb") as f:
                    f.write(base64.b64decode(png))
                print(f"screenshot: {a.screenshot}")
        finally:
            dt.close()
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())

"""What a person sees when they open a recording: screenshots of rerun's web viewer in a
real browser.

    python scripts/screenshot_rrd.py runs/s2.rrd OUT.png                       # as it opens
    python scripts/screenshot_rrd.py runs/s2.rrd OUT.png --at open,start,half,end
    python scripts/screenshot_rrd.py a.rrd OUT.png --also b.rrd                # side by side

The file is served with ``rerun FILE --serve-web`` (the web viewer and a gRPC proxy, on
127.0.0.1 and free ports) and opened in headless Chromium (Debian's ``chromium``;
WebGL through SwiftShader, so no GPU or display is needed), driven over the DevTools
protocol (``websocket-client``). A shot is taken once the viewer has loaded the data and
two frames a second apart are the same. ``--at``: ``open`` is the page as it opens (the
end of the drive on ``sim_time``); ``start``, ``half`` and ``end`` put the time cursor at
0, half and all of the drive, paused. Several shots are written as ``OUT-<at>.png``.
It prints how many strongly coloured pixels each panel of the layout holds (`PANELS`),
which is what the test checks. With ``--also``, each further recording is served and
shot the same way and the shots set side by side: one application, one layout, so the
panels line up (one viewer page holding both shows one at a time).

The time cursor: the served viewer takes no time from its URL (a ``#when=`` fragment is
for files and servers, not the SDK's proxy), and the proxy does not implement
`rerun.experimental.ViewerClient.set_time`. The page's own viewer does: its ``WebHandle``
answers ``viewer_control`` with the Viewer Control API's encoded requests, the same
``set_time_cursor`` the Python client sends. A script added before the page's own
(`HOOK`) keeps the handle when the viewer starts, and `set_time_request` encodes the
request (field numbers of rerun 0.41's ``viewer_control.proto``). Exit 2 if Chromium,
``websocket-client`` or the file is missing.
"""

from __future__ import annotations

import argparse
import base64
import io
import json
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
import urllib.parse
import urllib.request
from pathlib import Path

WIDTH, HEIGHT = 1600, 1000
#: run before the page's scripts: keep the viewer's WebHandle when it starts
HOOK = """
(() => { const iv = setInterval(() => { try {
  if (typeof wasm_bindgen !== 'undefined' && wasm_bindgen.WebHandle) {
    const p = wasm_bindgen.WebHandle.prototype, start = p.start;
    p.start = function (...args) { window.__gaplan_handle = this; return start.apply(this, args); };
    clearInterval(iv);
  } } catch (e) {} }, 1); })();
"""


def _varint(n: int) -> bytes:
    out = bytearray()
    while True:
        b, n = n & 0x7F, n >> 7
        out.append(b | 0x80 if n else b)
        if not n:
            return bytes(out)


def _field(number: int, payload: bytes | int) -> bytes:
    if isinstance(payload, int):  # varint
        return _varint(number << 3) + _varint(payload & ((1 << 64) - 1))
    return _varint((number << 3) | 2) + _varint(len(payload)) + payload


def set_time_request(timeline: str, t_ns: int) -> bytes:
    """An encoded ``ViewerControlRequest{set_time_cursor (6): {timeline (2): {name (1)},
    time (3): {time (1)}, play_state (5): PAUSED (1)}}``."""
    req = _field(2, _field(1, timeline.encode())) + _field(3, _field(1, int(t_ns))) + _field(5, 1)
    return _field(6, req)
CHROMIUM = ("chromium", "chromium-browser", "google-chrome")


def find_chromium() -> str | None:
    for name in CHROMIUM:
        path = shutil.which(name)
        if path:
            return path
    return None


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def stop(proc: subprocess.Popen) -> None:
    """End a process and all it started (``rerun`` is a launcher of the viewer binary,
    Chromium a tree of processes): its whole session."""
    import signal

    try:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(timeout=10)
    except (ProcessLookupError, subprocess.TimeoutExpired):
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass


def wait_http(url: str, timeout_s: float) -> None:
    end = time.monotonic() + timeout_s
    while True:
        try:
            with urllib.request.urlopen(url, timeout=2):
                return
        except OSError:
            if time.monotonic() > end:
                raise RuntimeError(f"{url} did not answer within {timeout_s:.0f} s") from None
            time.sleep(0.2)


class Browser:
    """Headless Chromium over the DevTools protocol; each `open` is a new tab, started at
    its URL (a tab navigated across origins is swapped for another target)."""

    def __init__(self, exe: str, width: int, height: int):
        self.profile = tempfile.mkdtemp(prefix="gaplan-chromium-")
        self.port = free_port()
        self.size = (width, height)
        self.proc = subprocess.Popen(
            [exe, "--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
             "--ignore-gpu-blocklist", "--no-first-run", "--hide-scrollbars", f"--window-size={width},{height}",
             f"--remote-debugging-port={self.port}", "--remote-debugging-address=127.0.0.1", f"--user-data-dir={self.profile}", "about:blank"],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
        wait_http(f"http://127.0.0.1:{self.port}/json/version", 30)
        self.ws = None
        self.tab = None
        self.n = 0

    def open(self, url: str) -> None:
        import websocket

        self.close_tab()
        req = urllib.request.Request(f"http://127.0.0.1:{self.port}/json/new?{urllib.parse.quote(url, safe='')}", method="PUT")
        with urllib.request.urlopen(req, timeout=10) as r:
            self.tab = json.load(r)
        self.ws = websocket.create_connection(self.tab["webSocketDebuggerUrl"], timeout=60, suppress_origin=True)
        self.call("Emulation.setDeviceMetricsOverride", width=self.size[0], height=self.size[1], deviceScaleFactor=1, mobile=False)
        # the hook must run before the page's own scripts: add it, then load the page again
        self.call("Page.enable")
        self.call("Page.bringToFront")  # a background tab may not be given frames
        self.call("Page.addScriptToEvaluateOnNewDocument", source=HOOK)
        self.call("Page.reload")

    def set_time(self, timeline: str, t_s: float) -> None:
        """Put the viewer's time cursor at ``t_s`` on ``timeline``, paused."""
        req = json.dumps(list(set_time_request(timeline, int(round(t_s * 1e9)))))
        res = self.call("Runtime.evaluate", awaitPromise=True,
                        expression=f"window.__gaplan_handle.viewer_control(new Uint8Array({req})).then(r => 'ok', e => 'error: ' + e)")
        value = res.get("result", {}).get("value")
        if value != "ok":
            raise RuntimeError(f"set_time_cursor on {timeline} at {t_s} s: {value or res}")

    def call(self, method: str, **params):
        self.n += 1
        self.ws.send(json.dumps({"id": self.n, "method": method, "params": params}))
        while True:
            msg = json.loads(self.ws.recv())
            if msg.get("id") == self.n:
                if "error" in msg:
                    raise RuntimeError(f"{method}: {msg['error']}")
                return msg.get("result", {})

    def shot(self, tries: int = 4):
        """The page as a PNG image. SwiftShader on a busy machine can take longer than
        the socket's minute to give a frame while the viewer streams its data: ask again
        (a late answer to the earlier request is told apart by its id and skipped).
        Chromium also answers "Not attached to an active page" while the tab is between
        documents (the reload that installs the hook, on a loaded machine: a fresh-clone
        CI run with a mission running beside it): wait a second and ask again."""
        import websocket
        from PIL import Image

        for k in range(tries):
            try:
                data = self.call("Page.captureScreenshot", format="png")["data"]
                return Image.open(io.BytesIO(base64.b64decode(data))).convert("RGB")
            except websocket.WebSocketTimeoutException:
                if k == tries - 1:
                    raise
            except RuntimeError as e:
                if "Not attached to an active page" not in str(e) or k == tries - 1:
                    raise
                time.sleep(1.0)

    def close_tab(self) -> None:
        if self.ws is not None:
            self.ws.close()
            self.ws = None
        if self.tab is not None:
            urllib.request.urlopen(f"http://127.0.0.1:{self.port}/json/close/{self.tab['id']}", timeout=10).close()
            self.tab = None

    def close(self) -> None:
        try:
            self.close_tab()
        finally:
            stop(self.proc)
            shutil.rmtree(self.profile, ignore_errors=True)


def settled(browser: Browser, timeout_s: float, min_s: float = 4.0):
    """The page once the viewer shows data and two frames 1 s apart are the same."""
    import numpy as np

    t0 = time.monotonic()
    prev = None
    while True:
        img = browser.shot()
        a = np.asarray(img)
        busy = len(np.unique(a.reshape(-1, 3)[::97], axis=0)) > 60  # the loading screen is two colours and a line of text
        if prev is not None and busy and time.monotonic() - t0 > min_s and np.abs(a.astype(int) - prev).mean() < 0.05:
            return img
        if time.monotonic() - t0 > timeout_s:
            return img
        prev = a.astype(int)
        time.sleep(1.0)


#: the panels of the layout (`gaplan_mj.output.recording_layout`) as fractions of a
#: 1600 x 1000 page of rerun 0.41's web viewer with its side panels collapsed: the
#: viewport runs from 0.04 to 0.855 of the height (top bar, time panel), split 3 : 2
#: across; the right column is 3 : 1 plots over documents, the plots GA | Drive, three each
PANELS = {
    "top view": (0.0, 0.045, 0.60, 0.52), "3-D scene": (0.0, 0.54, 0.30, 0.85), "3-D following": (0.30, 0.54, 0.60, 0.85),
    "GA fitness": (0.60, 0.045, 0.80, 0.24), "GA evaluations": (0.60, 0.245, 0.80, 0.44), "GA diversity": (0.60, 0.45, 0.80, 0.645),
    "drive tracking": (0.80, 0.045, 1.0, 0.24), "drive wheels": (0.80, 0.245, 1.0, 0.44), "drive sonar": (0.80, 0.45, 1.0, 0.645),
}


def coloured_pixels(img, box: tuple[float, float, float, float]) -> int:
    """How many strongly coloured pixels (curves, paths, the robot: not the white or
    grey of an empty plot, its grid and its text) lie in ``box``'s inner part, right of
    where the plot legends sit."""
    import numpy as np

    a = np.asarray(img.convert("RGB"), int)
    h, w, _ = a.shape
    x0, y0, x1, y1 = box
    bw, bh = (x1 - x0) * w, (y1 - y0) * h
    sub = a[int(y0 * h + 0.15 * bh):int(y1 * h - 0.1 * bh), int(x0 * w + 0.4 * bw):int(x1 * w - 0.03 * bw)]
    return int(((sub.max(axis=2) - sub.min(axis=2)) > 40).sum())


def drive_s(rrd: Path) -> float | None:
    """How long the drive was [s], from the summary beside the recording (None: none)."""
    js = rrd.with_suffix(".json")
    if not js.is_file():
        return None
    return (json.loads(js.read_text()).get("sim") or {}).get("sim_time_s")


def shoot(browser: Browser, rrd: Path, timeout_s: float, ats: list[str]) -> dict:
    """``rrd`` as its web viewer shows it, served by a ``rerun --serve-web`` of its own:
    ``{at: image}``, the page on open and with the cursor at each other ``at``."""
    web, grpc = free_port(), free_port()
    server = subprocess.Popen([sys.executable, "-m", "rerun", str(rrd), "--serve-web", "--bind", "127.0.0.1",
                               "--web-viewer-port", str(web), "--port", str(grpc)],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env={**os.environ, "RERUN_ANALYTICS": "0"},
                              start_new_session=True)
    shots = {}
    try:
        wait_http(f"http://127.0.0.1:{web}/", 30)
        browser.open(f"http://127.0.0.1:{web}/?url={urllib.parse.quote(f'rerun+http://127.0.0.1:{grpc}/proxy', safe='')}")
        opened = settled(browser, timeout_s)
        end = drive_s(rrd)
        for at in ats:
            if at == "open":
                shots[at] = opened
                continue
            if end is None:
                raise RuntimeError(f"{rrd}: no summary beside it with the drive's length ({rrd.with_suffix('.json')}); --at {at} needs one")
            browser.set_time("sim_time", {"start": 0.0, "half": 0.5 * end, "end": end}[at])
            shots[at] = settled(browser, timeout_s, min_s=1.5)
        return shots
    finally:
        browser.close_tab()
        stop(server)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("rrd", type=Path)
    ap.add_argument("out", type=Path)
    ap.add_argument("--also", type=Path, action="append", default=[],
                    help="another recording, shot the same way and set beside the first (e.g. pid against rpp)")
    ap.add_argument("--at", default="open", help="comma-separated: open, start, half, end (default open)")
    ap.add_argument("--size", default=f"{WIDTH}x{HEIGHT}", help="window size in pixels (default 1600x1000)")
    ap.add_argument("--timeout", type=float, default=120.0, help="seconds to wait for the viewer per shot")
    args = ap.parse_args(argv)
    exe = find_chromium()
    if exe is None:
        print("screenshot_rrd: no Chromium found (apt-get install chromium)", file=sys.stderr)
        return 2
    try:
        import websocket  # noqa: F401
    except ImportError:
        print("screenshot_rrd: websocket-client is not installed (pip install -e '.[dev]')", file=sys.stderr)
        return 2
    for f in [args.rrd, *args.also]:
        if not f.is_file():
            print(f"screenshot_rrd: {f}: no such recording", file=sys.stderr)
            return 2
    ats = [a.strip() for a in args.at.split(",") if a.strip()]
    bad = [a for a in ats if a not in ("open", "start", "half", "end")]
    if bad or not ats:
        print(f"screenshot_rrd: --at {args.at!r}: give open, start, half or end, comma-separated", file=sys.stderr)
        return 2
    w, h = (int(x) for x in args.size.lower().split("x"))
    per_file = []
    browser = Browser(exe, w, h)
    try:
        for rrd in [args.rrd, *args.also]:
            per_file.append(shoot(browser, rrd, args.timeout, ats))
            for at, img in per_file[-1].items():
                counts = {name: coloured_pixels(img, box) for name, box in PANELS.items()}
                print(f"{rrd} [{at}]: coloured pixels per panel: " + ", ".join(f"{k} {v}" for k, v in counts.items()))
    finally:
        browser.close()
    written = []
    for at in ats:
        img = per_file[0][at]
        if len(per_file) > 1:  # side by side, one viewer page each: the same layout lines up
            from PIL import Image

            img = Image.new("RGB", (w * len(per_file), h), "white")
            for k, shots in enumerate(per_file):
                img.paste(shots[at], (k * w, 0))
        out = args.out if len(ats) == 1 else args.out.with_name(f"{args.out.stem}-{at}{args.out.suffix}")
        out.parent.mkdir(parents=True, exist_ok=True)
        img.save(out)
        written.append(str(out))
    print("wrote " + ", ".join(written))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Screenshots of recordings as a user sees them: Rerun's web viewer in headless Chromium.

    python docs/screenshots.py [--scenarios hover50 pontani2023 canuto2013 pontani2023@300] [--tabs flight ...]
                               [--out docs/screenshots] [--size 1600x900] [--min-s 8] [--max-s 60]

For each scenario: fly it with a `RerunRecorder` into a temporary .rrd, write one blueprint file
(.rbl) per plot tab (`RerunRecorder.tab_names`; `RerunRecorder.blueprint(active_tab)`: the
layout the recording opens with,
that tab in front; the .rrd itself is written without one, since the viewer keeps a recording's
own blueprint over a file loaded beside it), serve Rerun's web viewer (``rerun --serve-web``) and
the files on 127.0.0.1, open each pair in headless Chromium (Debian's ``chromium`` and
``chromedriver``, WebGL on SwiftShader), and save ``OUT/NAME_TAB.png`` once the page stops
changing (``TAB`` the tab's name, spaces as ``_``), after the time cursor has come by itself
to touchdown, where the recording's layout holds it (at the end of a run without one;
`wait_for_cursor`, read off the time panel's bar to a pixel: 0.35 s on
pontani2023): the lander on its pads, the trajectory drawn up to there;
``NAME@SECONDS`` cuts a run there to show the lander in flight
(``OUT/NAME_SECONDSs_flight.png``). Prints the figures the screenshots should show (the report's
peaks, the touchdown time, the engine cut-off).

A development tool, not a test: it needs ``apt-get install chromium chromium-driver`` and 3-5
minutes a screenshot on two busy cores. Chromium is driven through chromedriver's WebDriver
protocol (plain HTTP, the standard library); nothing leaves the loopback.
"""

from __future__ import annotations

import argparse
import base64
import dataclasses
import functools
import http.server
import io
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
import urllib.error
import urllib.parse
import urllib.request
from contextlib import contextmanager
from pathlib import Path

import rerun as rr

from mjlander import scenario
import rerun_hazard
from mjlander.viz.recording import APPLICATION_ID, RerunRecorder
from mjlander.sim.simulation import Simulation

CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync",
                  "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--hide-scrollbars"]


FOCUS_X_PX = 1150  # an empty stretch of the viewer's top bar (right of its search box at 1600 px)
CURSOR_PX = 3.0  # the cursor's marker this close to its place on the time bar [px]: there


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for(url: str, timeout_s: float = 30.0) -> None:
    t0 = time.perf_counter()
    while True:
        try:
            urllib.request.urlopen(url, timeout=2.0).close()
            return
        except OSError:
            if time.perf_counter() - t0 > timeout_s:
                raise RuntimeError(f"{url} did not answer in {timeout_s:g} s") from None
            time.sleep(0.3)


class _Files(http.server.SimpleHTTPRequestHandler):
    """Static files for the viewer page (another port: CORS allowed), quietly."""

    def end_headers(self) -> None:
        self.send_header("Access-Control-Allow-Origin", "*")
        super().end_headers()

    def log_message(self, *args) -> None:
        pass


@contextmanager
def served(folder: Path):
    """The web viewer (rerun --serve-web) and ``folder`` over HTTP, both on 127.0.0.1."""
    rerun_exe = Path(sys.executable).with_name("rerun")
    viewer_port, grpc_port = free_port(), free_port()
    # its own process group: the venv's `rerun` starts the viewer binary as a child
    viewer = subprocess.Popen([str(rerun_exe), "--serve-web", "--bind", "127.0.0.1", "--web-viewer-port",
                               str(viewer_port), "--port", str(grpc_port)],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    files = http.server.ThreadingHTTPServer(("127.0.0.1", 0), functools.partial(_Files, directory=str(folder)))
    threading.Thread(target=files.serve_forever, daemon=True).start()
    try:
        wait_for(f"http://127.0.0.1:{viewer_port}/")
        yield f"http://127.0.0.1:{viewer_port}/", f"http://127.0.0.1:{files.server_port}/"
    finally:
        files.shutdown()
        os.killpg(viewer.pid, signal.SIGTERM)
        viewer.wait(timeout=10)


class WebDriverError(RuntimeError):
    """chromedriver answered an error (a browser that crashed or hung: HTTP 500)."""


class Browser:
    """Headless Chromium through chromedriver (W3C WebDriver over HTTP)."""

    def __init__(self, width: int, height: int):
        self.port = free_port()
        self.driver = subprocess.Popen(["chromedriver", f"--port={self.port}"], stdout=subprocess.DEVNULL,
                                       stderr=subprocess.DEVNULL, start_new_session=True)
        self.profile = tempfile.mkdtemp(prefix="mjlander-chromium-")
        self.base = f"http://127.0.0.1:{self.port}"
        wait_for(self.base + "/status")
        args = CHROMIUM_FLAGS + [f"--user-data-dir={self.profile}", f"--window-size={width},{height}"]
        caps = {"capabilities": {"alwaysMatch": {"goog:chromeOptions": {
            "binary": shutil.which("chromium") or "/usr/bin/chromium", "args": args}}}}
        self.session = self._call("POST", "/session", caps)["sessionId"]
        # the page's viewport, not the window, gets the size asked for
        inner = self._call("POST", f"/session/{self.session}/execute/sync",
                           {"script": "return [window.innerWidth, window.innerHeight]", "args": []})
        self._call("POST", f"/session/{self.session}/window/rect",
                   {"width": 2 * width - inner[0], "height": 2 * height - inner[1]})

    def _call(self, method: str, path: str, body: dict | None = None):
        data = None if body is None else json.dumps(body).encode()
        req = urllib.request.Request(self.base + path, data=data, method=method,
                                     headers={"Content-Type": "application/json"})
        try:
            with urllib.request.urlopen(req, timeout=300) as f:
                return json.loads(f.read())["value"]
        except urllib.error.HTTPError as e:  # WebDriver's own error, in its body
            raise WebDriverError(f"{method} {path}: HTTP {e.code}: {e.read()[:500].decode(errors='replace')}") from None

    def open(self, url: str) -> None:
        self._call("POST", f"/session/{self.session}/url", {"url": url})

    def pause(self) -> None:
        """Focus the page (a click on an empty stretch of the viewer's top bar) and press space:
        the viewer pauses, its cursor where it is, and stops drawing a frame after frame."""
        mouse = [{"type": "pointerMove", "duration": 0, "x": FOCUS_X_PX, "y": 16},
                 {"type": "pointerDown", "button": 0}, {"type": "pause", "duration": 60},
                 {"type": "pointerUp", "button": 0}, {"type": "pause", "duration": 300},
                 {"type": "pause", "duration": 0}, {"type": "pause", "duration": 0}]
        keys = [{"type": "pause", "duration": 0}] * 5 + [{"type": "keyDown", "value": " "},
                                                         {"type": "keyUp", "value": " "}]
        self._call("POST", f"/session/{self.session}/actions", {"actions": [
            {"type": "pointer", "id": "mouse", "parameters": {"pointerType": "mouse"}, "actions": mouse},
            {"type": "key", "id": "keyboard", "actions": keys}]})

    def png(self) -> bytes:
        return base64.b64decode(self._call("GET", f"/session/{self.session}/screenshot"))

    def close(self) -> None:
        try:
            self._call("DELETE", f"/session/{self.session}")
        except (WebDriverError, OSError):
            pass  # a browser that failed: its chromedriver goes anyway
        finally:
            os.killpg(self.driver.pid, signal.SIGTERM)  # chromedriver and any browser it left
            self.driver.wait(timeout=10)
            shutil.rmtree(self.profile, ignore_errors=True)


def flight(spec: str) -> tuple[str, scenario.Scenario]:
    """``NAME`` (the whole run) or ``NAME@SECONDS`` (the run cut there: the lander in flight)
    -> (the screenshots' name, the scenario)."""
    name, _, cut = spec.partition("@")
    sc = scenario.load(name)
    if not cut:
        return name, sc
    return f"{name}_{float(cut):g}s", sc.with_overrides(sim=dataclasses.replace(sc.sim, duration_s=float(cut)))


def slug(tab: str) -> str:
    """A tab's name in a file name: ``telemetry 365-375 s`` -> ``telemetry_365-375_s``."""
    return "_".join(tab.replace("(", "").replace(")", "").split())


def record(spec: str, folder: Path) -> tuple[str, dict]:
    """Fly ``spec`` (see `flight`) into NAME.rrd, without a blueprint: NAME_TAB.rbl holds one per
    tab (the viewer keeps a recording's own blueprint over one loaded beside it)."""
    name, sc = flight(spec)
    stream = rr.RecordingStream(APPLICATION_ID)
    stream.set_log_time_enabled(False)
    stream.save(folder / f"{name}.rrd")
    rec = RerunRecorder(stream=stream)  # a stream it does not own: no blueprint sent
    report = Simulation(sc, listeners=[rec]).run().report
    stream.flush()
    stream.disconnect()
    report["tabs"] = rec.tab_names()
    for tab in report["tabs"]:
        rec.blueprint(active_tab=tab).save(APPLICATION_ID, folder / f"{name}_{slug(tab)}.rbl")
    return name, report


def record_hazard(spec: str, folder: Path) -> tuple[str, dict]:
    """Fly ``PATH.toml[:SEED]`` (a scenario with ``[controller.params.hazard]``) and write its
    hazard chain (`rerun_hazard.py`) into NAME_hazard.rrd, one blueprint per view."""
    path, _, seed = spec.partition(":")
    sc = scenario.load(path)
    sim = Simulation(sc, seed=int(seed or 0))
    report = sim.run().report
    name = f"{sc.name}_hazard"
    stream = rr.RecordingStream(APPLICATION_ID)
    stream.set_log_time_enabled(False)
    stream.save(folder / f"{name}.rrd")
    rerun_hazard.log_chain(stream, sim.controller.divert)
    stream.flush()
    stream.disconnect()
    for view in rerun_hazard.VIEWS:
        rerun_hazard.blueprint(view).save(APPLICATION_ID, folder / f"{name}_{view}.rbl")
    report["tabs"] = list(rerun_hazard.VIEWS)
    return name, report


def viewer_url(viewer: str, files: str, name: str, tab: str) -> str:
    """The page that opens recording NAME with tab's blueprint."""
    data = [f"{files}{name}.rrd", f"{files}{name}_{slug(tab)}.rbl"]
    return viewer + "?" + urllib.parse.urlencode([("url", u) for u in data])


def timeline_bar(png: bytes, y_px: int) -> tuple[int, int] | None:
    """The x extent [px] of the collapsed time panel's bar (the longest run of dark pixels on the
    rows around y_px: a thick bar where the data are dense, a grey line elsewhere), None while
    it is not drawn."""
    from PIL import Image  # matplotlib's dependency ([plots])

    image = Image.open(io.BytesIO(png)).convert("L")
    best = (0, -1)
    for y in range(y_px - 3, y_px + 4):
        start = None
        for x in range(image.width + 1):
            dark = x < image.width and image.getpixel((x, y)) < 200
            if dark and start is None:
                start = x
            elif not dark and start is not None:
                best = max(best, (start, x - 1), key=lambda r: r[1] - r[0])
                start = None
    return best if best[1] - best[0] > image.width // 3 else None


def playhead_x(png: bytes, y_px: int, bar: tuple[int, int]) -> float | None:
    """The x [px] of the time cursor's marker, the triangle above the bar (row y_px), or None."""
    from PIL import Image

    image = Image.open(io.BytesIO(png)).convert("L")
    dark = [x for x in range(bar[0], bar[1] + 1) if image.getpixel((x, y_px)) < 120]
    return sum(dark) / len(dark) if dark and dark[-1] - dark[0] < 20 else None


def wait_for_cursor(browser: Browser, t_s: float, t_end_s: float, height: int, timeout_s: float = 400.0
                    ) -> tuple[float, float]:
    """Wait, touching nothing, until the time cursor's marker stands at ``t_s`` on the time
    panel's bar (within `CURSOR_PX`) in two screenshots in a row: the recording's blueprint
    holds it at touchdown, or at the end of a run without one (`rerun_layout.time_panel`). Returns (the seconds it took, the cursor's resolution [s per px])."""
    y = height - 15  # the collapsed time panel's row
    t0 = time.perf_counter()
    at = 0
    while True:
        png = browser.png()
        bar = timeline_bar(png, y)
        if bar is not None:
            x = bar[0] + (bar[1] - bar[0]) * t_s / t_end_s
            mark = playhead_x(png, y - 9, bar)
            at = at + 1 if mark is not None and abs(mark - x) <= CURSOR_PX else 0
            if at == 2:
                return time.perf_counter() - t0, t_end_s / (bar[1] - bar[0])
        if time.perf_counter() - t0 > timeout_s:
            Path(tempfile.gettempdir(), "mjlander-no-cursor.png").write_bytes(png)
            raise RuntimeError(f"the time cursor did not come to t = {t_s:.3f} s in {timeout_s:g} s (the "
                               "page: mjlander-no-cursor.png in the temporary folder)")
        time.sleep(3.0)


def settled_screenshot(browser: Browser, path: Path, min_s: float, max_s: float) -> float:
    """Screenshots every 2 s from ``min_s`` on until two in a row are the same (the viewer has
    loaded and drawn everything) or ``max_s`` has passed; returns the seconds it took."""
    t0 = time.perf_counter()
    time.sleep(min_s)
    previous = None
    while True:
        png = browser.png()
        if png == previous or time.perf_counter() - t0 > max_s:
            path.write_bytes(png)
            return time.perf_counter() - t0
        previous = png
        time.sleep(2.0)


def main() -> None:
    ap = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    ap.add_argument("--scenarios", nargs="*", metavar="NAME[@SECONDS]",
                    default=["hover50", "pontani2023", "canuto2013", "pontani2023@300"],
                    help="scenarios; NAME@SECONDS cuts the run there (its flight tab only)")
    ap.add_argument("--tabs", nargs="+", metavar="TAB", help="these tabs only (default: every tab; "
                    "a name that is no tab's picks each tab it begins: 'telemetry ' the span tabs)")
    ap.add_argument("--hazard", nargs="+", default=[], metavar="PATH.toml[:SEED]",
                    help="also these runs' hazard chains (`rerun_hazard.py`, static: no cursor)")
    ap.add_argument("--out", type=Path, default=Path(__file__).parent / "screenshots")
    ap.add_argument("--size", default="1600x900", help="viewport WIDTHxHEIGHT [px]")
    ap.add_argument("--min-s", type=float, default=8.0, help="wait at least this long for a page [s]")
    ap.add_argument("--max-s", type=float, default=60.0, help="and at most this long [s]")
    args = ap.parse_args()
    width, height = (int(x) for x in args.size.split("x"))
    args.out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        tabs, cursor = {}, {}
        for spec in args.scenarios:
            name, report = record(spec, folder)
            tabs[name] = [tab for tab in report["tabs"] if ("@" not in spec or tab == "flight") and (
                not args.tabs or any(tab == t or (t not in report["tabs"] and tab.startswith(t))
                                     for t in args.tabs))]
            td = report["touchdown"] or {}
            cursor[name] = (td.get("t_s", report["sim_time_s"]), report["sim_time_s"])
            peaks = ", ".join(f"{p['name']} {p['peak_normal_force_N']:.0f} N" for p in td.get("pads", []))
            cut = report.get("engine_cutoff") or {}
            print(f"{name}: {report['outcome']}, touchdown t = {td.get('t_s')}, end t = "
                  f"{report['sim_time_s']:.3f} s; peaks {peaks}; engine cut-off t = {cut.get('t_s')}, "
                  f"pad clearance {cut.get('pad_clearance_m')} m; tabs {report['tabs']}", flush=True)
        for spec in args.hazard:
            name, report = record_hazard(spec, folder)
            tabs[name] = [v for v in report["tabs"] if not args.tabs or v in args.tabs]
            cursor[name] = None
            print(f"{name}: {report['outcome']}, hazard telemetry {report['gnc']['telemetry_final']}",
                  flush=True)
        with served(folder) as (viewer, files):
            # a fresh browser (and profile) per page, and another when one fails: one session for
            # every page failed after some minutes (chromedriver: HTTP 500), and a page opened
            # after another in the same profile showed the event log's time column cut
            for name, shown in tabs.items():
                for tab in shown:
                    out = args.out / f"{name}_{slug(tab)}.png"
                    for attempt in (1, 2, 3):
                        browser = Browser(width, height)
                        try:
                            browser.open(viewer_url(viewer, files, name, tab))
                            waited, px = 0.0, 0.0  # a static recording (a hazard chain): no cursor
                            if cursor[name]:
                                waited, px = wait_for_cursor(browser, *cursor[name], height)
                                browser.pause()  # held there, playing: a frame a frame, which starved
                                # the screenshots (the renderer did not answer in 10 s at a load of 10)
                            took = waited + settled_screenshot(browser, out, args.min_s, args.max_s)
                            if cursor[name]:
                                wait_for_cursor(browser, *cursor[name], height, timeout_s=30.0)  # still there
                            break
                        except (WebDriverError, OSError) as e:
                            if attempt == 3:
                                raise
                            print(f"{name} {tab}: {e}; again in a new browser", flush=True)
                        finally:
                            browser.close()
                    where = (f"; the cursor came by itself to t = {cursor[name][0]:.3f} s +- "
                             f"{CURSOR_PX * px:.3f} s in {waited:.0f} s" if cursor[name] else "")
                    print(f"wrote {out} ({took:.0f} s{where})", flush=True)

if __name__ == "__main__":
    main()

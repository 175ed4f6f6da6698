"""``python -m pipeline screenshot RUN_DIR``: run.rrd in Rerun's web viewer, in a real browser.

Serves the recording with ``rerun --serve-web`` on loopback, opens the viewer in headless
Chromium (WebGL through SwiftShader: ``--use-angle=swiftshader``; WebGPU has no adapter headless),
waits over the DevTools protocol until the viewer has loaded (its canvas is up and the loading
screen gone) and then until two screenshots in a row are the same (the recording has streamed
in and been drawn), and saves the last one as a PNG (default
``RUN_DIR/figures/rerun_web.png``; a new file, never one that exists). With ``tabs``, it then
clicks each tab of the viewer's top tab bar in turn (found in the picture: the dark label
clusters of the bar's row), waits until that tab is drawn, and saves one PNG per tab,
``<out stem>_<k>.png``. The page is 1600 × 1000 CSS pixels. Both processes are stopped by their
own process ids.
"""

from __future__ import annotations

import asyncio
import base64
import contextlib
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.parse
import urllib.request
from dataclasses import dataclass
from pathlib import Path

from ..errors import PipelineError
from .out_paths import writable_new_file

LOAD_TIMEOUT = 240.0  #: s for the viewer to load and draw in software WebGL (1–4 min seen on 2 cores)
SETTLE = 15.0  #: s at least after loading, for the recording to stream in and draw
STEP = 10.0  #: s between screenshots: the last is kept once two in a row are the same
TOP_BAR = 40  #: px of the viewer's top bar
TAB_ROW = (40, 58)  #: px, the rows of the blueprint's top tab bar (just under the viewer's top bar)
TAB_GAP = 14  #: px of background between two tabs' labels (a label's own gaps are narrower)
WIDTH, HEIGHT = 1600, 1000  #: CSS pixels of the page
CHROMIUM_FLAGS = (
    "--headless=new",
    "--no-sandbox",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--window-size=1600,1000",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
)
#: true once the viewer's canvas is up and no loading screen is left
READY = (
    "(() => { const c = document.querySelector('canvas'); const t = document.body ? document.body.innerText : '';"
    " return !!c && c.width > 0 && !t.includes('Loading'); })()"
)


@dataclass(frozen=True)
class Screenshot:
    """What :func:`screenshot` returns."""

    path: Path
    loaded: bool  #: the viewer's canvas came up and the loading screen went away
    seconds: float  #: from the browser's start to the capture
    tabs: tuple[Path, ...] = ()  #: one picture per tab, in the tab bar's order (with ``tabs``)


def tab_centres(png: bytes) -> list[float]:
    """The x [px] of each tab label's centre in the tab bar of a viewer screenshot."""
    import io

    from matplotlib import image

    pixels = image.imread(io.BytesIO(png), format="png")[TAB_ROW[0] : TAB_ROW[1], :, :3]
    dark = (pixels.mean(axis=2) < 0.55).any(axis=0)
    columns = [x for x in range(len(dark)) if dark[x]]
    clusters: list[list[int]] = []
    for x in columns:
        if clusters and x - clusters[-1][-1] <= TAB_GAP:
            clusters[-1].append(x)
        else:
            clusters.append([x])
    return [(c[0] + c[-1]) / 2 for c in clusters if c[-1] - c[0] >= 20]


def find_chromium() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        found = shutil.which(name)
        if found:
            return found
    return None


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _wait_port(port: int, timeout: float, what: str) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        try:
            socket.create_connection(("127.0.0.1", port), timeout=1).close()
            return
        except OSError:
            time.sleep(0.2)
    raise PipelineError(f"{what} did not start listening on 127.0.0.1:{port} within {timeout:g} s")


def _stop(proc: subprocess.Popen) -> None:
    """Stop a process started with its own session, and every process it started (``rerun`` runs
    its viewer binary as a child; Chromium has helpers): the group whose id is the process's own."""
    with contextlib.suppress(ProcessLookupError):
        os.killpg(proc.pid, signal.SIGTERM)
    with contextlib.suppress(subprocess.TimeoutExpired):
        proc.wait(10)
    with contextlib.suppress(ProcessLookupError):
        os.killpg(proc.pid, signal.SIGKILL)  # what outlived the leader, or a leader that did not stop
    proc.wait()


async def _capture(debug_port: int, timeout: float, settle: float, tabs: bool) -> tuple[bytes, bool, list[bytes]]:
    from tornado.websocket import websocket_connect

    with urllib.request.urlopen(f"http://127.0.0.1:{debug_port}/json/list", timeout=10) as r:
        pages = [t for t in json.loads(r.read()) if t.get("type") == "page"]
    ws = await websocket_connect(pages[0]["webSocketDebuggerUrl"], max_message_size=256 * 1024 * 1024)
    ids = iter(range(1, 1_000_000))

    async def call(method: str, **params: object) -> dict:
        key = next(ids)
        await ws.write_message(json.dumps({"id": key, "method": method, "params": params}))
        while True:
            message = await ws.read_message()
            if message is None:
                raise PipelineError("the browser closed the DevTools connection")
            reply = json.loads(message)
            if reply.get("id") == key:
                return reply.get("result", {})

    await call("Emulation.setDeviceMetricsOverride", width=WIDTH, height=HEIGHT, deviceScaleFactor=1, mobile=False)
    loaded = False
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        result = await call("Runtime.evaluate", expression=READY, returnByValue=True)
        if result.get("result", {}).get("value") is True:
            loaded = True
            break
        await asyncio.sleep(1.0)
    # then until the picture stops changing (the recording has streamed in and been drawn)
    # (the top bar is left out of the comparison: its latency counter ticks every second)
    below_bar = {"x": 0, "y": TOP_BAR, "width": WIDTH, "height": HEIGHT - TOP_BAR, "scale": 1}

    async def settled(settle: float, limit: float) -> bytes:
        """The page once two pictures in a row are the same (``settle`` s at least, ``limit`` s at most)."""
        previous, start = b"", time.monotonic()
        while True:
            view = base64.b64decode((await call("Page.captureScreenshot", format="png", clip=below_bar))["data"])
            now = time.monotonic()
            if (view == previous and now >= start + settle) or now >= start + limit:
                break
            previous = view
            await asyncio.sleep(STEP)
        return base64.b64decode((await call("Page.captureScreenshot", format="png"))["data"])

    png = await settled(settle, max(end - time.monotonic(), 0.0) + settle) if loaded else b""
    if not loaded:
        png = base64.b64decode((await call("Page.captureScreenshot", format="png"))["data"])
    pictures = []
    if tabs and loaded:
        y = (TAB_ROW[0] + TAB_ROW[1]) / 2
        for x in tab_centres(png):
            for kind in ("mousePressed", "mouseReleased"):
                await call("Input.dispatchMouseEvent", type=kind, x=x, y=y, button="left", clickCount=1)
            pictures.append(await settled(STEP, 120.0))
    ws.close()
    return png, loaded, pictures


def screenshot(
    rrd: Path,
    out: Path,
    chromium: str | None = None,
    *,
    timeout: float = LOAD_TIMEOUT,
    settle: float = SETTLE,
    tabs: bool = False,
) -> Screenshot:
    """Serve ``rrd`` with Rerun's web viewer and save Chromium's screenshot of it to ``out`` (and, with
    ``tabs``, one of each tab to ``<out stem>_<k>.png``)."""
    rrd, out = Path(rrd), Path(out)
    if not rrd.is_file():
        raise PipelineError(f"{rrd}: no such recording to show")
    if chromium is not None and shutil.which(chromium) is None:
        raise PipelineError(
            f"--chromium {chromium}: no such browser executable (pass Chromium's path, or leave it out)"
        )
    browser = chromium or find_chromium()
    if browser is None:
        raise PipelineError("no Chromium found (install Debian's `chromium`, or pass --chromium PATH)")
    writable_new_file(out, "--out")
    grpc, web, debug = _free_port(), _free_port(), _free_port()
    server = _serve(rrd, grpc, web)
    browser_proc = None
    try:
        _wait_port(web, 60, "rerun --serve-web")
        _wait_port(grpc, 60, "rerun --serve-web's gRPC server")
        source = urllib.parse.quote(f"rerun+http://127.0.0.1:{grpc}/proxy", safe="")
        with tempfile.TemporaryDirectory() as profile:
            start = time.monotonic()
            browser_proc = _browse(browser, f"http://127.0.0.1:{web}/?url={source}", debug, profile)
            _wait_port(debug, 60, "Chromium's DevTools endpoint")
            png, loaded, pictures = asyncio.run(_capture(debug, timeout, settle, tabs))
            seconds = time.monotonic() - start
            _stop(browser_proc)
        written = _save(out, png, pictures)
    finally:
        if browser_proc is not None:
            _stop(browser_proc)
        _stop(server)
    return Screenshot(out, loaded, seconds, tuple(written))


def _serve(rrd: Path, grpc: int, web: int) -> subprocess.Popen:
    """``rerun --serve-web`` of ``rrd`` on loopback (gRPC port ``grpc``, the viewer on ``web``), in a session
    of its own."""
    rerun = Path(sys.executable).parent / "rerun"
    command = [str(rerun), "--serve-web", "--bind", "127.0.0.1", "--port", str(grpc), "--web-viewer-port", str(web)]
    env = dict(os.environ, RERUN_ANALYTICS="false")
    quiet = subprocess.DEVNULL
    return subprocess.Popen([*command, str(rrd)], env=env, stdout=quiet, stderr=quiet, start_new_session=True)


def _browse(browser: str, url: str, debug: int, profile: str) -> subprocess.Popen:
    """Headless Chromium at ``url``, its DevTools on port ``debug``, its profile in ``profile``."""
    flags = [*CHROMIUM_FLAGS, f"--remote-debugging-port={debug}", f"--user-data-dir={profile}"]
    quiet = subprocess.DEVNULL
    return subprocess.Popen([browser, *flags, url], stdout=quiet, stderr=quiet, start_new_session=True)


def _save(out: Path, png: bytes, pictures: list[bytes]) -> list[Path]:
    """The screenshot to ``out`` and each tab's to ``<out stem>_<k>.png``; the tabs' files."""
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_bytes(png)
    written = []
    for k, picture in enumerate(pictures, 1):
        path = out.with_name(f"{out.stem}_{k}{out.suffix}")
        writable_new_file(path, "--out")
        path.write_bytes(picture)
        written.append(path)
    return written

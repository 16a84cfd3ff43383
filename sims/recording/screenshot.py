"""Screenshot a recording in Rerun's real web viewer, headless, and check that its 3D view shows the arm.

Serves the file with the ``rerun`` CLI (from rerun-sdk) on loopback ports, opens the viewer in
headless Chromium with the WebGL renderer (the WebGPU path fails under software rendering), drives
the browser over the DevTools protocol (tornado's websocket client) until the viewer has drawn the
arm, saves a PNG and stops everything it started.

Example::

    python -m sims.recording.screenshot runs/episode.rrd viewer.png     # needs chromium on PATH

Run before a release: it is the check that the recording opens, in a browser, on the arm.
"""

from __future__ import annotations

import argparse
import asyncio
import base64
import contextlib
import io
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.parse
import urllib.request
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

import numpy as np

__all__ = ["ARM_REGION", "ViewerShot", "arm_fraction", "browser", "main", "screenshot"]

#: The 3D view's part of the window (fractions of width and height: x0, y0, x1, y1) in the episode
#: blueprint: the top of the left column (two fifths of the width), below the viewer's top bar.
ARM_REGION: Final = (0.01, 0.07, 0.38, 0.5)
#: A pixel of the arm or exoskeleton: darker than the viewer's light 3D background in some channel.
_DARK: Final = 190


@dataclass(frozen=True)
class ViewerShot:
    """A screenshot of the viewer and how much of its 3D view the arm fills.

    Attributes
    ----------
    png : bytes
        The PNG.
    arm_fraction : float
        Share of the 3D view's pixels that are not background (:func:`arm_fraction`).
    seconds : float
        Time from opening the page to this shot.
    """

    png: bytes
    arm_fraction: float
    seconds: float


def browser() -> str | None:
    """The Chromium executable on PATH (``chromium`` or ``chromium-browser``), else None."""
    return shutil.which("chromium") or shutil.which("chromium-browser")


def arm_fraction(png: bytes, region: tuple[float, float, float, float] = ARM_REGION) -> float:
    """Share of the pixels in ``region`` of the screenshot that belong to something drawn in the 3D view.

    Parameters
    ----------
    png : bytes
        A screenshot.
    region : (float, float, float, float)
        ``x0, y0, x1, y1`` as fractions of the image's width and height.
    """
    from PIL import Image

    img = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=np.int32)  # (H, W, 3)
    h, w, _ = img.shape
    x0, y0, x1, y1 = region
    crop = img[int(y0 * h) : int(y1 * h), int(x0 * w) : int(x1 * w)]
    return float((crop.min(axis=2) < _DARK).mean()) if crop.size else 0.0


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _listening(*ports: int) -> bool:
    """Whether something accepts connections on every one of ``ports`` of this host."""
    for port in ports:
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) != 0:
                return False
    return True


async def _capture(ws_url: str, url: str, *, timeout: float, every: float, want: float, settle: float) -> ViewerShot:
    from tornado.websocket import websocket_connect

    ws = await websocket_connect(ws_url, max_message_size=256 * 2**20)
    counter = 0

    async def call(method: str, **params: Any) -> dict[str, Any]:
        nonlocal counter
        counter += 1
        await ws.write_message(json.dumps({"id": counter, "method": method, "params": params}))
        while True:
            raw = await ws.read_message()
            if raw is None:
                raise RuntimeError("screenshot: the browser closed its DevTools connection")
            msg = json.loads(raw)
            if msg.get("id") == counter:
                return dict(msg)

    async def shoot() -> ViewerShot:
        png = base64.b64decode((await call("Page.captureScreenshot", format="png"))["result"]["data"])
        return ViewerShot(png, arm_fraction(png), time.monotonic() - start)

    await call("Page.enable")
    await call("Page.navigate", url=url)
    start = time.monotonic()
    shot = ViewerShot(b"", 0.0, 0.0)
    while time.monotonic() - start < timeout:
        await asyncio.sleep(every)
        shot = await shoot()
        if shot.arm_fraction >= want:
            if settle > 0:  # the viewer goes on loading the rest of the recording into the plots
                await asyncio.sleep(settle)
                shot = await shoot()
            break
    ws.close()
    return shot


def _stop(proc: subprocess.Popen[bytes] | None) -> None:
    if proc is None:
        return
    try:  # each was started in its own session: end its whole group
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(10)
    except ProcessLookupError:
        pass
    except subprocess.TimeoutExpired:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()


def screenshot(
    recording: str | os.PathLike[str],
    *,
    size: tuple[int, int] = (1600, 1000),
    timeout: float = 150.0,
    every: float = 5.0,
    want: float = 0.05,
    settle: float = 0.0,
) -> ViewerShot:
    """Open ``recording`` in the web viewer and screenshot it once the 3D view shows the arm.

    Parameters
    ----------
    recording : path-like
        An ``.rrd`` file.
    size : (int, int)
        Window width and height in pixels.
    timeout : float
        Give up after this many seconds and return the last shot (the caller judges it).
    every : float
        Seconds between shots.
    want : float
        Stop as soon as :func:`arm_fraction` reaches this share.
    settle : float
        Then wait this many seconds more (the plots fill as the viewer loads the rest) and shoot again.

    Raises
    ------
    RuntimeError
        If ``rerun`` or ``chromium`` is missing or does not start (the message says which).
    """
    chrome_exe, rerun_exe = browser(), shutil.which("rerun")
    if chrome_exe is None or rerun_exe is None:
        raise RuntimeError("screenshot: needs 'chromium' and 'rerun' on PATH")
    web, grpc, dbg = _free_port(), _free_port(), _free_port()
    server = subprocess.Popen(
        [rerun_exe, str(recording), "--serve-web", "--bind", "127.0.0.1", "--web-viewer-port", str(web),
         "--port", str(grpc)],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True,
    )  # fmt: skip
    chrome = None
    try:
        deadline = time.monotonic() + 30.0
        while server.poll() is None and not _listening(web, grpc) and time.monotonic() < deadline:
            time.sleep(0.1)
        if server.poll() is not None or not _listening(web, grpc):
            raise RuntimeError(f"screenshot: rerun could not serve {recording}")
        chrome = subprocess.Popen(
            [chrome_exe, "--headless=new", "--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
             f"--window-size={size[0]},{size[1]}", f"--remote-debugging-port={dbg}",
             "--remote-debugging-address=127.0.0.1", "about:blank"],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True,
        )  # fmt: skip
        for _ in range(150):
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{dbg}/json", timeout=2) as resp:
                    tabs = json.load(resp)
                break
            except OSError:
                time.sleep(0.2)
        else:
            raise RuntimeError("screenshot: chromium did not start")
        ws_url = next(t["webSocketDebuggerUrl"] for t in tabs if t["type"] == "page")
        source = urllib.parse.quote(f"rerun+http://127.0.0.1:{grpc}/proxy", safe="")
        url = f"http://127.0.0.1:{web}/?url={source}&renderer=webgl"
        return asyncio.run(_capture(ws_url, url, timeout=timeout, every=every, want=want, settle=settle))
    finally:
        _stop(chrome)
        _stop(server)


def main(argv: list[str] | None = None) -> int:
    """Screenshot a recording; exit 1 if its 3D view stayed empty."""
    parser = argparse.ArgumentParser(prog="python -m sims.recording.screenshot", description=__doc__.splitlines()[0])
    parser.add_argument("recording", type=Path)
    parser.add_argument("out", type=Path, help="the PNG to write")
    parser.add_argument("--timeout", type=float, default=150.0, help="seconds to wait for the viewer (default 150)")
    parser.add_argument(
        "--settle", type=float, default=30.0, help="seconds to wait once the arm is drawn, for the plots (default 30)"
    )
    args = parser.parse_args(argv)
    try:
        shot = screenshot(args.recording, timeout=args.timeout, settle=args.settle)
    except RuntimeError as exc:
        print(exc, file=sys.stderr)
        return 1
    args.out.write_bytes(shot.png)
    print(f"wrote {args.out}: the arm fills {shot.arm_fraction:.0%} of the 3D view after {shot.seconds:.0f} s")
    return 0 if shot.arm_fraction > 0 else 1


if __name__ == "__main__":
    sys.exit(main())

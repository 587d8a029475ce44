"""Open a mission's recording in the Rerun viewer, or render it headless to a PNG."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from pathlib import Path

from pipeline.errors import ConfigError, ExportError
from pipeline.export.verify import replay_files, rerun_cli
from pipeline.io import atomic_path

#: a headless render is accepted when two captures this far apart are identical ...
SETTLE_S = 1.0
#: ... after at least this many captures, and given up after this many seconds
MIN_CAPTURES, SCREENSHOT_TIMEOUT_S = 3, 120.0


def find_recording(out: Path, deployment: str | None = None, mission: str | None = None) -> Path:
    """The ``.rrd`` of one mission under ``out`` (an output dir, a deployment dir or the file itself).

    Without ``mission`` the first recording in name order is chosen.

    Raises
    ------
    ExportError
        Nothing matches; the message lists the recordings that exist.
    """
    out = Path(out)
    if out.is_file() and out.suffix == ".rrd":
        return out
    base = out / deployment if deployment else out
    found = [p for p in replay_files(base) if p.suffix == ".rrd"]
    chosen = [p for p in found if mission is None or p.stem == mission]
    if not chosen:
        have = ", ".join(f"{p.parents[1].name}/{p.stem}" for p in found) or "none"
        raise ExportError(f"{base}: no replay recording{f' for mission {mission}' if mission else ''} "
                            f"(recordings there: {have}); run `python -m pipeline export DIR/DEPLOYMENT` first")
    return chosen[0]


#: port of the web viewer of ``view --web`` (HTTP, on 127.0.0.1 only)
WEB_PORT = 9090


def has_display() -> bool:
    """Whether a native viewer window can open (X11 or Wayland on Linux; always elsewhere)."""
    return not sys.platform.startswith("linux") or bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def view(rrd: Path, web: bool = False) -> int:
    """Open the Rerun viewer on ``rrd`` (blocks until it is closed); returns its exit status.
    ``web``: serve the installed rerun-sdk's web viewer on http://127.0.0.1:WEB_PORT instead."""
    if web:
        print(f"serving the Rerun web viewer of {rrd} on http://127.0.0.1:{WEB_PORT} (Ctrl-C stops it)")
        return subprocess.call([rerun_cli(), str(rrd), "--web-viewer", "--bind", "127.0.0.1",
                                "--web-viewer-port", str(WEB_PORT)])
    if not has_display():
        raise ConfigError(f"no display (neither DISPLAY nor WAYLAND_DISPLAY is set) to open the Rerun viewer on {rrd}; "
                          f"add --web to serve Rerun's web viewer on http://127.0.0.1:{WEB_PORT} instead, or "
                          "--screenshot FILE to render it to a PNG")
    return subprocess.call([rerun_cli(), str(rrd)])


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def screenshot(rrd: Path, png: Path) -> Path:
    """Render ``rrd`` with a headless viewer (1920x1080) into ``png``, atomically.

    ``rerun --headless --screenshot-to`` captures as soon as the viewer paints, while it still
    fetches the recording's chunks lazily (half-drawn or empty views). So the viewer is driven
    through ``rerun.experimental.ViewerClient``: open the file, capture until two captures
    ``SETTLE_S`` apart are identical. Needs a Vulkan driver (``apt-get install -y
    mesa-vulkan-drivers``); map tiles need the internet, the logged data draws without them.
    """
    from rerun.experimental import ViewerClient

    png = Path(png)
    saved = os.environ.get("RUST_LOG")
    os.environ["RUST_LOG"] = saved or "error"  # the spawned viewer inherits it: no tile-fetch warnings
    try:
        client = ViewerClient.spawn(headless=True, port=_free_port(), hide_welcome_screen=True,
                                    executable_path=rerun_cli())
    except Exception as exc:  # the viewer's own errors (no graphics adapter, port taken)
        raise ExportError(f"{rrd}: could not start a headless Rerun viewer ({exc}); a Vulkan driver is "
                            "needed: apt-get install -y mesa-vulkan-drivers") from exc
    finally:
        if saved is None:
            del os.environ["RUST_LOG"]
    try:
        client.open(str(Path(rrd).resolve()))
        prev, image, n, start = b"", b"", 0, time.monotonic()
        while time.monotonic() - start < SCREENSHOT_TIMEOUT_S:
            time.sleep(SETTLE_S)
            image, n = client.take_screenshot(), n + 1
            if image == prev and n >= MIN_CAPTURES:
                break
            prev = image
        if not image:
            raise ExportError(f"{rrd}: the headless viewer returned no image")
    finally:
        client.quit()
    with atomic_path(png) as tmp:
        tmp.write_bytes(image)
    return png

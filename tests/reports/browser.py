"""A real headless Chromium (Debian's ``chromium``) driven over the DevTools protocol (tornado's
websocket client, already installed with dask): loads a page, reports its images and links, and
takes screenshots. Used by the HTML report tests."""

from __future__ import annotations

import asyncio
import base64
import itertools
import json
import re
import shutil
import subprocess
import tempfile
import time
import urllib.request
from pathlib import Path

from tornado.websocket import websocket_connect

#: what a page reports: every image (loaded or not), every link, every resource it fetched
PROBE = """JSON.stringify({
  images: Array.from(document.images).map(i => ({src: i.src, ok: i.complete && i.naturalWidth > 0})),
  links: Array.from(document.querySelectorAll('a[href]')).map(a => a.href),
  ids: Array.from(document.querySelectorAll('[id]')).map(e => e.id),
  resources: performance.getEntriesByType('resource').map(r => r.name),
  title: document.title})"""


def chromium() -> str | None:
    """Path of the chromium binary, or None."""
    return shutil.which("chromium") or shutil.which("chromium-browser")


class Browser:
    """``with Browser() as b: info = b.load(url); b.screenshot(path)``."""

    def __init__(self, width: int = 1280, height: int = 1400):
        self.width, self.height = width, height
        self._ids = itertools.count(1)

    def __enter__(self) -> Browser:
        self._profile = tempfile.TemporaryDirectory()
        self.proc = subprocess.Popen(
            [chromium(), "--headless=new", "--no-sandbox", "--disable-gpu", "--no-first-run",
             "--remote-debugging-port=0", "--remote-allow-origins=*", f"--user-data-dir={self._profile.name}",
             f"--window-size={self.width},{self.height}", "about:blank"],
            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        port = None
        deadline = time.monotonic() + 60
        while port is None and time.monotonic() < deadline:
            line = self.proc.stderr.readline()
            if not line and self.proc.poll() is not None:
                raise RuntimeError(f"chromium exited with status {self.proc.returncode}")
            hit = re.search(r"DevTools listening on ws://127\.0\.0\.1:(\d+)/", line)
            port = int(hit.group(1)) if hit else None
        if port is None:
            raise RuntimeError("chromium did not open its DevTools port within 60 s")
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=10) as r:
            pages = [t for t in json.load(r) if t["type"] == "page"]
        self.loop = asyncio.new_event_loop()

        async def connect():
            return await websocket_connect(pages[0]["webSocketDebuggerUrl"], max_message_size=256 * 2**20)

        self.ws = self.loop.run_until_complete(connect())
        self.call("Page.enable")
        self.call("Emulation.setDeviceMetricsOverride", width=self.width, height=self.height, deviceScaleFactor=1,
                  mobile=False)
        return self

    def __exit__(self, *exc) -> None:
        self.ws.close()
        self.loop.close()
        self.proc.terminate()
        self.proc.wait(timeout=30)
        self._profile.cleanup()

    async def _call(self, method: str, params: dict, until_event: str | None):
        i = next(self._ids)
        await self.ws.write_message(json.dumps({"id": i, "method": method, "params": params}))
        result, event = None, until_event is None
        while result is None or not event:
            msg = json.loads(await asyncio.wait_for(self.ws.read_message(), 60))
            if msg.get("id") == i:
                if "error" in msg:
                    raise RuntimeError(f"{method}: {msg['error']}")
                result = msg["result"]
            elif msg.get("method") == until_event:
                event = True
        return result

    def call(self, method: str, until_event: str | None = None, **params):
        """A DevTools command; with ``until_event`` also wait for that event."""
        return self.loop.run_until_complete(self._call(method, params, until_event))

    def load(self, url: str) -> dict:
        """Navigate to ``url``, wait for its load event, return :data:`PROBE`'s answer."""
        self.call("Page.navigate", until_event="Page.loadEventFired", url=url)
        res = self.call("Runtime.evaluate", expression=PROBE, returnByValue=True)
        return json.loads(res["result"]["value"])

    def screenshot(self, path: Path) -> Path:
        """The viewport of the current page as a PNG."""
        data = self.call("Page.captureScreenshot", format="png")["data"]
        Path(path).write_bytes(base64.b64decode(data))
        return Path(path)

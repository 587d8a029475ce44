"""A local HTTP server that honours Range requests (for netCDF's ``#mode=bytes`` access), started
and stopped by the tests. After ``stop_after`` requests it stops: the port closes and the request
in flight gets no answer (a server going away mid-fetch); the requests numbered in
``fail_requests`` (1-based) alone get a 503 (a transient error). ``log`` lists the Range headers."""

from __future__ import annotations

import http.server
import os
import re
import threading
from functools import partial


class _Handler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args) -> None:
        pass

    def send_head(self):
        srv = self.server
        srv.requests += 1
        srv.log.append(self.headers.get("Range", ""))
        if srv.requests in srv.fail_requests:
            self.close_connection = True
            self.send_error(503, "transient failure")
            return None
        if srv.stop_after is not None and srv.requests > srv.stop_after:
            # the server goes away: the port closes before this request gets an answer
            self.close_connection = True
            if not srv.stopped:
                srv.stopped = True
                srv.shutdown()  # (from a handler thread: serve_forever runs in another one)
                srv.server_close()
            return None
        path = self.translate_path(self.path)
        if not os.path.isfile(path):
            self.send_error(404)
            return None
        size = os.path.getsize(path)
        match = re.match(r"bytes=(\d*)-(\d*)", self.headers.get("Range", ""))
        with open(path, "rb") as fh:
            if not match:
                self.send_response(200)
                self.send_header("Content-Length", str(size))
                self.send_header("Accept-Ranges", "bytes")
                self.end_headers()
                self._body = fh.read() if self.command == "GET" else b""
                return _Body(self._body)
            start = int(match.group(1) or 0)
            end = min(int(match.group(2) or size - 1), size - 1)
            fh.seek(start)
            body = fh.read(end - start + 1)
        self.send_response(206)
        self.send_header("Content-Range", f"bytes {start}-{end}/{size}")
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Accept-Ranges", "bytes")
        self.end_headers()
        return _Body(body)


class _Body:
    def __init__(self, data: bytes):
        self.data = data

    def read(self, *_):
        data, self.data = self.data, b""
        return data

    def close(self):
        pass


class RangeServer:
    """``with RangeServer(directory, port) as srv: url = srv.url(name)``."""

    def __init__(self, directory, port: int = 0, stop_after: int | None = None, fail_requests=()):
        self.httpd = http.server.ThreadingHTTPServer(("127.0.0.1", port), partial(_Handler, directory=str(directory)))
        self.httpd.requests = 0
        self.httpd.stop_after = stop_after
        self.httpd.fail_requests = set(fail_requests)
        self.httpd.stopped = False
        self.httpd.log = []
        self.port = self.httpd.server_address[1]
        self._thread = threading.Thread(target=self.httpd.serve_forever, daemon=True)

    def url(self, name: str) -> str:
        return f"http://127.0.0.1:{self.port}/{name}#mode=bytes"

    def __enter__(self) -> RangeServer:
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self.httpd.shutdown()
        self.httpd.server_close()
        self._thread.join(timeout=5)

"""A local OPeNDAP (DAP2) server for the tests: pydap's server (``DapServer`` over its NetCDF
handler, served by werkzeug on 127.0.0.1), with two fixes without which netCDF-C cannot read it.

1. pydap 3.5.9's ``LazyVariable.__getitem__`` reshapes every slab to the variable's full shape,
   so each hyperslab request (``u[0][29][10:3:39][5:2:50]``, what netCDF-C and xarray send)
   fails with "cannot reshape array" and the client sees "NetCDF: DAP failure" (pydap issues
   #130, #184, #217). The fix reads the raw slab (no masking or scaling: the client applies the
   attributes) in the shape asked for, ``np.newaxis`` included (0-d variables).
2. Its DAS writes numbers with ``%.6g`` (``_FillValue`` 9.999999933815813e+36 becomes 1e+37)
   and does not escape ``"`` in strings; netCDF-C then drops every attribute of the dataset
   without an error (``wcofs_subset.nc`` has such a string). The fix writes numbers so that they
   round-trip and escapes strings.

xpublish-opendap 0.2.0 was tried too: it parses DAP's ``start:stride:stop`` as Python's
``start:stop:step`` and applies one slice to every variable; not fixable from outside.

Run as ``python dap_server.py DIR LOG [--stop-after N]``: prints ``PORT n`` once listening; files
of DIR are at ``http://127.0.0.1:n/<name>``; each request (path and query) is appended to LOG.
With ``--stop-after N`` the process exits on request N + 1, before answering it (a server that
goes away mid-fetch). :class:`DapServer` runs it.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path
from urllib.parse import unquote

import numpy as np


def _patch_pydap() -> None:
    from netCDF4 import Dataset
    from pydap.handlers.netcdf_handler import LazyVariable
    from pydap.responses import das

    def getitem(self, key):
        with Dataset(self.filepath, "r") as nc:
            var = nc[self.path]
            var.set_auto_maskandscale(False)
            keys = key if isinstance(key, tuple) else (key,)
            out = np.asarray(var[...])[key] if any(k is None for k in keys) else np.asarray(var[key])
            return out.astype(self.dtype, copy=False)

    def encode(obj):
        if isinstance(obj, np.ndarray) and obj.ndim == 0:
            obj = obj[()]
        if isinstance(obj, (bytes, np.bytes_)):
            obj = obj.decode("utf-8", "replace")
        if isinstance(obj, (str, np.str_)):
            return '"' + str(obj).replace("\\", "\\\\").replace('"', '\\"') + '"'
        if isinstance(obj, (bool, np.bool_, int, np.integer)):
            return str(int(obj))
        if isinstance(obj, (np.float16, np.float32)):
            return str(obj)  # the shortest text that reads back as the same float32
        if isinstance(obj, (float, np.floating)):
            return repr(float(obj))
        return original(obj)

    original = das.encode
    LazyVariable.__getitem__ = getitem
    das.encode = encode


def _serve(folder: str, log_path: str, stop_after: int | None) -> None:
    import logging

    from pydap.wsgi.app import DapServer as PydapApp
    from werkzeug.serving import make_server

    _patch_pydap()
    logging.getLogger("werkzeug").setLevel(logging.ERROR)
    app, count = PydapApp(folder), [0]

    def counted(environ, start_response):
        count[0] += 1
        with open(log_path, "a") as log:
            log.write(f"{environ['PATH_INFO']}?{unquote(environ.get('QUERY_STRING', ''))}\n")
        if stop_after is not None and count[0] > stop_after:
            os._exit(0)  # the port closes; this request gets no answer
        return app(environ, start_response)

    # one request at a time (HDF5 is not thread-safe); werkzeug then speaks HTTP/1.0: no connection
    # stays open between requests
    httpd = make_server("127.0.0.1", 0, counted, threaded=False)
    print(f"PORT {httpd.server_port}", flush=True)
    httpd.serve_forever()


class DapServer:
    """The server above in a subprocess: ``with DapServer(folder) as srv: srv.url(name)``;
    ``pause()`` / ``resume()`` stop and continue it (a server that accepts but never answers);
    ``requests()`` lists the requests it got (path?query)."""

    def __init__(self, folder: Path, stop_after: int | None = None):
        self.folder, self.stop_after = Path(folder), stop_after
        self.log = self.folder.parent / f".{self.folder.name}-dap-requests.log"

    def requests(self) -> list[str]:
        return self.log.read_text().splitlines() if self.log.exists() else []

    def __enter__(self) -> DapServer:
        self.log.unlink(missing_ok=True)
        extra = [] if self.stop_after is None else ["--stop-after", str(self.stop_after)]
        self.proc = subprocess.Popen([sys.executable, __file__, str(self.folder), str(self.log), *extra],
                                     stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
        line = self.proc.stdout.readline()
        if not line.startswith("PORT "):
            self.proc.kill()
            raise RuntimeError(f"the OPeNDAP test server did not start (said {line!r})")
        self.port = int(line.split()[1])
        return self

    def url(self, name: str) -> str:
        return f"http://127.0.0.1:{self.port}/{name}"

    def pause(self) -> None:
        self.proc.send_signal(signal.SIGSTOP)

    def resume(self) -> None:
        self.proc.send_signal(signal.SIGCONT)

    def __exit__(self, *exc: object) -> None:
        self.resume()
        self.proc.kill()
        self.proc.wait(10)


if __name__ == "__main__":
    args = sys.argv[1:]
    limit = int(args[args.index("--stop-after") + 1]) if "--stop-after" in args else None
    _serve(args[0], args[1], limit)

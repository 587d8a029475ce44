"""The UKF depth nodes on disk: each node's position covariance series and its filter's end
state, shared by every process and deployment of a run that point at the same folder (a run's
``<output>/_cache/ukf``, :func:`pipeline.layout.ukf_cache_dir`).

A node (noise model, depth-node ratio and index, pitch, speed) is a deterministic filter run:
the series read back are the very numbers a run in this process would give, and a node asked
for longer than it is stored is resumed from its stored state. Files live in a folder named
after the filter's code (the sources of :mod:`pipeline.replay.ukf.fast` and
:mod:`pipeline.replay.ukf.model`, and numba's version), so changed code never reads an old node;
the folders of other code versions are removed. A file is named by the SHA-256 of its key. It is
an uncompressed ``.npz``: its members' CRC-32 are checked as they are read, with the key and the
shapes; a file that fails any check is named in a warning, removed and run again. Files are
written atomically (:func:`pipeline.io.atomic_path`); two processes that run the same node write
the same numbers, and a file is not replaced by a shorter one.

Size: 32 bytes per 0.2 s filter step of the longest flight served, a few MB per node (the
shared catalog: 48 nodes, 275 MB).
"""

from __future__ import annotations

import contextlib
import contextvars
import functools
import hashlib
import io
import shutil
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from pipeline.layout import ukf_node_file
from pipeline.log import get_logger

log = get_logger(__name__)

#: the folder of the store in use (None: nodes are kept in memory only)
_FOLDER: contextvars.ContextVar[Path | None] = contextvars.ContextVar("ukf_node_store", default=None)


@contextlib.contextmanager
def node_store(folder: str | Path | None) -> Iterator[None]:
    """Keep the depth nodes run inside the block in ``folder`` and read them from there
    (None: in memory only, the default)."""
    token = _FOLDER.set(None if folder is None else Path(folder))
    try:
        yield
    finally:
        _FOLDER.reset(token)


def folder() -> Path | None:
    """The store's folder in this context (None: none)."""
    return _FOLDER.get()


@functools.cache
def _code() -> str:
    """What a node's numbers depend on besides its key: the filter's two modules and numba."""
    from pipeline import codegraph

    h = hashlib.sha256()
    for name in ("fast.py", "model.py"):
        h.update(name.encode() + b"\0" + (Path(__file__).parent / name).read_bytes() + b"\0")
    return h.hexdigest()[:16] + "-numba" + codegraph.installed_version("numba")


@functools.cache
def _folder(where: Path) -> Path:
    """This code's folder in ``where``; the first time in a process, the folders of other code
    versions (never read again) and temporary files older than an hour (a killed writer's) are
    removed."""
    mine = where / _code()
    if where.is_dir():
        for p in where.iterdir():
            if p.is_dir() and p != mine:
                shutil.rmtree(p, ignore_errors=True)
        for p in mine.glob(".*.tmp") if mine.is_dir() else ():
            with contextlib.suppress(OSError):
                if time.time() - p.stat().st_mtime > 3600:
                    p.unlink()
    return mine


def path_of(where: Path, key: tuple) -> Path:
    """The file of node ``key`` in the store ``where``."""
    return ukf_node_file(_folder(Path(where)), hashlib.sha256(repr(key).encode()).hexdigest()[:40])


def load(where: Path, key: tuple, state_size: int) -> tuple[np.ndarray, np.ndarray] | None:
    """Node ``key`` from the store ``where``.

    Returns
    -------
    (series, state) or None
        The (Pxx, Pxy, Pyy, Pzz) series (n + 1, 4) (m^2) and the filter state (``state_size``,)
        after its n steps; None when the node is not stored, or its file fails a check (it is
        then removed, with a warning naming it).
    """
    path = path_of(where, key)
    try:
        with np.load(path, allow_pickle=False) as z:
            stored_key, series, state = str(z["key"]), z["series"], z["state"]
    except FileNotFoundError:
        return None
    except Exception as exc:  # a damaged cache file is any error at all: it is run again
        return _reject(path, f"is unreadable ({type(exc).__name__}: {exc})")
    if stored_key != repr(key):
        return _reject(path, f"holds node {stored_key}, not {key!r}")
    if (series.ndim != 2 or series.shape[1] != 4 or series.dtype != np.float64 or state.shape != (state_size,)
            or state[0] != series.shape[0] - 1):
        return _reject(path, f"has a series of shape {series.shape} and a state of shape {state.shape}, which "
                             "do not match")
    return series, state


def _reject(path: Path, why: str) -> None:
    log.warning("ukf node store: %s %s; it is removed and its node run again", path, why)
    with contextlib.suppress(OSError):
        path.unlink(missing_ok=True)
    return None


def save(where: Path, key: tuple, series: np.ndarray, state: np.ndarray) -> None:
    """Write node ``key`` (``series`` (n + 1, 4), ``state``) into the store ``where``,
    atomically, unless a file at least as long is there (another worker ran it further). A
    failure to write only costs the next run the time: it is a warning."""
    from pipeline.io import atomic_path

    path = path_of(where, key)
    buf = io.BytesIO()
    np.savez(buf, key=np.array(repr(key)), series=series, state=state)
    with contextlib.suppress(OSError):
        if path.stat().st_size >= buf.tell():  # the same layout: a file as large holds as many steps
            return
    try:
        with atomic_path(path) as tmp:
            tmp.write_bytes(buf.getbuffer())
    except OSError as exc:
        log.warning("ukf node store: could not write %s (%s); the node stays in memory only", path, exc)


__all__ = ["folder", "load", "node_store", "path_of", "save"]

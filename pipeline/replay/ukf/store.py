"""The UKF depth nodes on disk: each node's position covariance series and its filter's end
state, shared by every process and deployment of a run that point at the same folder (a run's
``<output>/_cache/ukf``, :func:`pipeline.layout.ukf_cache_dir`).

A node (noise model, depth-node index, pitch, speed) is a deterministic filter run: the series
read back are the very numbers a run in this process would give, and a node asked for longer
than it is stored is resumed from its stored state. A file is named by the SHA-256 of its key
and of the code of the filter (:func:`pipeline.codegraph.code_digest` of
:mod:`pipeline.replay.ukf.fast`, with numba's version), so changed code never reads an old
node. It is an uncompressed ``.npz``: its members' CRC-32 are checked as they are read, with
the key and the shapes; a file that fails any check is named in a warning, removed and run
again. Files are written atomically (:func:`pipeline.io.atomic_path`); two processes that run
the same node write the same numbers, the last rename wins.

Size: 32 bytes per 0.2 s filter step of the longest flight served, a few MB per node (the
shared catalog: 48 nodes, about 290 MB).
"""

from __future__ import annotations

import contextlib
import contextvars
import functools
import hashlib
import zipfile
from collections.abc import Iterator
from pathlib import Path

import numpy as np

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
    from pipeline import codegraph

    return codegraph.code_digest(["pipeline.replay.ukf.fast"]) + "|numba " + codegraph.installed_version("numba")


def path_of(where: Path, key: tuple) -> Path:
    """The file of node ``key`` in ``where``."""
    return where / f"{hashlib.sha256((_code() + '|' + repr(key)).encode()).hexdigest()[:40]}.npz"


def load(where: Path, key: tuple, state_size: int) -> tuple[np.ndarray, np.ndarray] | None:
    """(series (n + 1, 4), state (state_size,)) of node ``key``, or None when it is not stored
    or its file fails a check (then it is removed, with a warning naming it)."""
    path = path_of(where, key)
    try:
        with np.load(path, allow_pickle=False) as z:
            stored_key, series, state = str(z["key"]), z["series"], z["state"]
    except FileNotFoundError:
        return None
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as exc:
        return _reject(path, f"unreadable ({exc})")
    if stored_key != repr(key):
        return _reject(path, f"holds node {stored_key}, not {key!r}")
    if (series.ndim != 2 or series.shape[1] != 4 or series.dtype != np.float64 or state.shape != (state_size,)
            or state[0] != series.shape[0] - 1):
        return _reject(path, f"series {series.shape} and state {state.shape} (at step {state[:1]}) do not match")
    return series, state


def _reject(path: Path, why: str) -> None:
    log.warning("ukf node store: %s %s; it is removed and its node run again", path, why)
    path.unlink(missing_ok=True)
    return None


def save(where: Path, key: tuple, series: np.ndarray, state: np.ndarray) -> None:
    """Write node ``key`` (atomically; a failure to write only costs the next run the time)."""
    from pipeline.io import atomic_path

    path = path_of(where, key)
    try:
        with atomic_path(path) as tmp, open(tmp, "wb") as fh:
            np.savez(fh, key=np.array(repr(key)), series=series, state=state)
    except OSError as exc:
        log.warning("ukf node store: could not write %s (%s); the node stays in memory only", path, exc)


__all__ = ["folder", "load", "node_store", "path_of", "save"]

"""Logging and progress: a quiet console, everything else in the run's log file.

At the default level the console (stderr) shows only the lines logged through :func:`console`
(one per stage per deployment), errors of this package, and progress; every other record,
library warnings (``warnings`` goes through logging) and dask's own logs included, goes to the
log file of the deployment being run (:func:`run_log`: ``DIR/<dep>/logs/run.log``; with several
deployments at once, each file gets its own deployment's thread's records). ``-v`` also
shows this package's INFO lines, ``-vv`` everything at DEBUG; ``-q`` only errors.
"""

from __future__ import annotations

import contextlib
import logging
import sys
import threading
import time
import warnings
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import TypeVar

from tqdm import tqdm

T = TypeVar("T")
#: logger of the console lines (one per stage per deployment, the summary's warnings)
CONSOLE = "pipeline.console"
#: the dask event topic of progress lines from workers
PROGRESS_TOPIC = "glider-replay-progress"
#: seconds between two progress lines when stderr is not a terminal
PROGRESS_EVERY_S = 10.0
_FORMAT = "%(asctime)s %(levelname)s %(processName)s %(name)s: %(message)s"
_state = {"verbose": 0, "quiet": False}
#: thread id -> run logs it has open; the root logger's level before the first was opened
_run_logs: dict[int, int] = {}
_root_level: list[int] = []
_run_logs_lock = threading.Lock()


def get_logger(name: str) -> logging.Logger:
    return logging.getLogger(name)


class _ConsoleFilter(logging.Filter):
    """What reaches the console at each verbosity."""

    def filter(self, record: logging.LogRecord) -> bool:
        ours = record.name == "pipeline" or record.name.startswith("pipeline.")
        if _state["quiet"]:
            return ours and record.levelno >= logging.ERROR
        if _state["verbose"] >= 2:
            return True
        if record.name == CONSOLE or (ours and record.levelno >= logging.ERROR):
            return True
        return _state["verbose"] == 1 and ours and record.levelno >= logging.INFO


def setup(verbose: int = 0, quiet: bool = False) -> None:
    """Console handler on stderr (see the module's docstring); warnings go through logging."""
    _state.update(verbose=verbose, quiet=quiet)
    handler = logging.StreamHandler(sys.stderr)
    handler.addFilter(_ConsoleFilter())
    handler.setFormatter(logging.Formatter("%(message)s"))
    root = logging.getLogger()
    for h in list(root.handlers):
        if not isinstance(h, logging.FileHandler):
            root.removeHandler(h)
    root.addHandler(handler)
    root.setLevel(logging.DEBUG if verbose >= 2 else logging.INFO)
    logging.captureWarnings(True)
    warnings.simplefilter("default")


def adopt(*names: str) -> None:
    """Send the records of libraries that install their own stderr handlers (distributed) through
    the root logger instead, so that they reach the log file and not the console."""
    for name in names:
        lg = logging.getLogger(name)
        for h in list(lg.handlers):
            lg.removeHandler(h)
        lg.propagate = True


def console(msg: str, *args) -> None:
    """A line for the console at the default level (also in the log file)."""
    logging.getLogger(CONSOLE).info(msg, *args)


class _OwnRecords(logging.Filter):
    """A run log's records: those of the thread that opened it, and those of threads with no run
    log of their own (dask's client, the summary's main thread)."""

    def __init__(self, owner: int):
        super().__init__()
        self.owner = owner

    def filter(self, record: logging.LogRecord) -> bool:
        return record.thread == self.owner or record.thread not in _run_logs


@contextlib.contextmanager
def run_log(path: Path) -> Iterator[Path]:
    """Append every log record (DEBUG and up, every logger) to ``path`` while the block runs;
    while another thread has its own run log open, that thread's records go to its file only."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    owner = threading.get_ident()
    handler = logging.FileHandler(path, encoding="utf-8")
    handler.setLevel(logging.DEBUG)
    handler.setFormatter(logging.Formatter(_FORMAT))
    handler.addFilter(_OwnRecords(owner))
    root = logging.getLogger()
    with _run_logs_lock:
        if not _run_logs:
            _root_level.append(root.level)
            root.setLevel(min(root.level, logging.INFO) if root.level else logging.INFO)
        _run_logs[owner] = _run_logs.get(owner, 0) + 1
        root.addHandler(handler)
    try:
        yield path
    finally:
        with _run_logs_lock:
            root.removeHandler(handler)
            _run_logs[owner] -= 1
            if not _run_logs[owner]:
                del _run_logs[owner]
            if not _run_logs:
                root.setLevel(_root_level.pop())
        handler.close()


def _lines(items: Iterable[T], desc: str, total: int | None, unit: str) -> Iterator[T]:
    """Progress as a console line every :data:`PROGRESS_EVERY_S` seconds (not for the first
    item, nor when everything finished within that time)."""
    last = t0 = time.monotonic()
    for i, item in enumerate(items, 1):
        yield item
        now = time.monotonic()
        if now - last >= PROGRESS_EVERY_S and (total is None or i < total):
            _progress_line(f"{desc}: {i}{f'/{total}' if total else ''} {unit} done ({now - t0:.0f} s)")
            last = now


def _progress_line(msg: str) -> None:
    """A progress line for the console; inside a dask worker, an event of :data:`PROGRESS_TOPIC`
    that the driver's client prints (``pipeline.run.executor``), since a worker's console is not
    the user's."""
    worker = _dask_worker()
    if worker is not None:
        worker.log_event(PROGRESS_TOPIC, msg)
    else:
        console("%s", msg)


def _dask_worker():
    """The dask worker running this code, or None (distributed not even imported: not a worker)."""
    if "distributed" not in sys.modules:
        return None
    from distributed import get_worker

    try:
        return get_worker()
    except ValueError:
        return None


def progress(items: Iterable[T], desc: str, total: int | None = None, unit: str = "it") -> Iterator[T]:
    """A progress bar on stderr when it is a terminal, else a line every
    :data:`PROGRESS_EVERY_S` seconds; nothing with ``-q``."""
    if _state["quiet"]:
        return iter(items)
    if not sys.stderr.isatty():
        return _lines(items, desc, total, unit)
    return iter(tqdm(items, desc=desc, total=total, unit=unit, file=sys.stderr, leave=False))

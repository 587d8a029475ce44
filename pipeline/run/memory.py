"""How a process of a run hands memory back: after each task on a worker (:func:`then_trim`),
and between deployments in the driver and in every worker (:func:`released_rss`). The executor
decides when (``pipeline.run.executor``: ``Executor.recycle``); ``docs/scale.md`` says why."""

from __future__ import annotations

import ctypes
import gc
import sys
from collections.abc import Callable
from typing import Any

#: whether :func:`released_rss` froze this process's surviving objects (once per process)
_FROZEN = False


def trim_heap() -> None:
    """Hand the heap this process freed back to the OS (glibc's ``malloc_trim``; a few ms)."""
    try:
        ctypes.CDLL("libc.so.6").malloc_trim(0)
    except (OSError, AttributeError):  # not glibc: the memory stays with the allocator
        pass


def then_trim(fn: Callable, *args: Any) -> Any:
    """``fn(*args)`` on a worker, then :func:`trim_heap`: what a task freed does not stay in the
    worker's heap while the next one runs (the heap grows to the largest arrays a task used)."""
    try:
        return fn(*args)
    finally:
        trim_heap()


def released_rss(drop_caches: bool = True) -> int:
    """In this process (a worker, or the driver between deployments): collect garbage and hand
    the freed heap back to the OS (glibc's ``malloc_trim``); returns the resident memory then
    (bytes). ``drop_caches``: first drop the caches kept for the next mission (the UKF's depth
    nodes; between deployments, not between the stages of one).

    The first call also freezes what survives its collection (``gc.freeze``): by then the process
    has imported the libraries it runs, objects that live as long as it does, and later
    collections (this one between deployments, and Python's own) no longer walk them: a full
    collection of a driver or worker took 80-100 ms, most of the time between two deployments.
    Frozen objects are still freed when no reference to them is left; only a reference cycle
    among them would never be."""
    import psutil

    global _FROZEN
    ukf = sys.modules.get("pipeline.replay.ukf")  # imported only where a replay ran
    if ukf is not None and drop_caches:
        ukf.clear_node_cache()
    gc.collect()
    if not _FROZEN:
        gc.freeze()
        _FROZEN = True
    trim_heap()
    return psutil.Process().memory_info().rss

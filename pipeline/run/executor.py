"""Where mission tasks run: ``sync`` (in order, in this process), ``threads`` (a thread pool in
this process), ``local`` (a dask ``LocalCluster`` of worker processes, the default) or
``tcp://HOST:PORT`` (an existing dask scheduler; also from ``DASK_SCHEDULER_ADDRESS``).

Tasks are coarse (one stage of one mission). Every executor offers ``submit`` / ``submit_all``
and ``as_completed``, so the driver records each result the moment it arrives. The dask client or
cluster starts on the first ``submit`` only: a run with nothing to do starts nothing, and on the
``local`` executor a stage with one task to run, before the cluster has started, runs it in this
process (starting a cluster and importing the stage in its workers would cost more than the task:
a re-run after one mission changed starts no cluster). Workers of
a ``tcp://`` cluster must see the same file system paths as the driver, have this package
installed, and run one thread each (``dask worker --nthreads 1``: the stages read NetCDF through
HDF5, which is not thread-safe; the ``local`` cluster is made that way).
"""

from __future__ import annotations

import concurrent.futures as cf
import logging
import os
from collections.abc import Callable, Iterable, Iterator
from typing import Any

import dask

from pipeline.errors import ConfigError
from pipeline.log import adopt, get_logger

log = get_logger(__name__)
SCHEDULERS = ("sync", "threads", "local")
#: memory of one ``local`` worker before its nanny restarts it (a mission needs well under 1 GB)
WORKER_MEMORY_LIMIT = "4GiB"
#: resident memory above which a ``local`` worker is restarted between stages: native libraries
#: keep memory from task to task (rerun-sdk about 2.5 MB per recording written), so without it a
#: worker's memory grows with the number of missions it has run rather than with the largest one
RECYCLE_RSS_BYTES = 640 * 2**20
#: the same between deployments: a worker that ran a replay (caches of the UKF's depth nodes,
#: numba's compiled kernels) starts the next deployment afresh
RECYCLE_DEPLOYMENT_RSS_BYTES = 384 * 2**20


def _rss_bytes() -> int:
    import psutil

    return psutil.Process().memory_info().rss


def resolve_scheduler(scheduler: str | None) -> str:
    """``scheduler``, else ``$DASK_SCHEDULER_ADDRESS``, else ``local``; validated."""
    value = scheduler or os.environ.get("DASK_SCHEDULER_ADDRESS") or "local"
    if value not in SCHEDULERS and not value.startswith("tcp://"):
        raise ConfigError(f"--scheduler {value!r}: expected sync, threads, local or tcp://HOST:PORT")
    return value


class _Deferred:
    """A future that runs its call when first asked for (the ``sync`` executor)."""

    def __init__(self, fn: Callable, args: tuple):
        self._fn, self._args, self._done, self._value = fn, args, False, None

    def result(self) -> Any:
        if not self._done:
            self._value, self._done = self._fn(*self._args), True
        return self._value


class Executor:
    """Submit calls and collect their results as they complete.

    Parameters
    ----------
    scheduler : str | None
        ``sync``, ``threads``, ``local`` or ``tcp://HOST:PORT`` (see :func:`resolve_scheduler`).
    n_workers : int | None
        Workers of the ``threads`` pool and the ``local`` cluster (default: the CPU count).
    """

    def __init__(self, scheduler: str | None = None, n_workers: int | None = None):
        self.scheduler = resolve_scheduler(scheduler)
        self.n_workers = n_workers or os.cpu_count() or 1
        self._pool: cf.ThreadPoolExecutor | None = None
        self._client = None
        self._cluster = None

    def _start(self) -> None:
        if self.scheduler == "threads" and self._pool is None:
            self._pool = cf.ThreadPoolExecutor(self.n_workers, thread_name_prefix="glider-replay")
        elif self.scheduler not in ("sync", "threads") and self._client is None:
            from distributed import Client, LocalCluster

            adopt("distributed", "tornado", "bokeh")  # their records go to the run's log file, not the console
            for name in ("distributed", "tornado", "bokeh"):  # their INFO chatter drowns the stages' log
                logging.getLogger(name).setLevel(logging.WARNING)
            if self.scheduler == "local":
                # a runaway mission is killed by its nanny and fails after one retry; the others go on
                with dask.config.set({"distributed.scheduler.allowed-failures": 1}):
                    self._cluster = LocalCluster(n_workers=self.n_workers, threads_per_worker=1, processes=True,
                                                 memory_limit=WORKER_MEMORY_LIMIT, dashboard_address=None,
                                                 silence_logs=logging.CRITICAL)  # workers' stderr is the console
                self._client = Client(self._cluster, set_as_default=False)
            else:
                try:
                    self._client = Client(self.scheduler, timeout="20s", set_as_default=False)
                except OSError as exc:
                    raise ConfigError(f"--scheduler {self.scheduler}: cannot reach the dask scheduler ({exc}); "
                                      "start it (`dask scheduler`) or check the address") from None
            log.info("dask: %s, %d workers", self._client.scheduler.address,
                     len(self._client.scheduler_info()["workers"]))

    def submit(self, fn: Callable, *args: Any):
        """Schedule ``fn(*args)``; returns a future (``.result()``)."""
        if self.scheduler == "sync":
            return _Deferred(fn, args)
        self._start()
        if self._pool is not None:
            return self._pool.submit(fn, *args)
        return self._client.submit(fn, *args, pure=False)

    def submit_all(self, fn: Callable, calls: Iterable[tuple]) -> list:
        """``submit(fn, *args)`` for each ``args`` of ``calls``; on ``local``, a lone call while
        the cluster has not started runs in this process instead (when it is asked for)."""
        calls = list(calls)
        if self.scheduler == "local" and self._client is None and len(calls) == 1:
            log.debug("one task: run in this process, no cluster started")
            return [_Deferred(fn, calls[0])]
        return [self.submit(fn, *args) for args in calls]

    def as_completed(self, futures: Iterable) -> Iterator:
        """The futures in the order they finish (in-process ones: in order, each run when reached)."""
        futures = list(futures)
        if all(isinstance(f, _Deferred) for f in futures):
            return iter(futures)
        if self._pool is not None:
            return cf.as_completed(futures)
        from distributed import as_completed

        return iter(as_completed(futures, loop=self._client.loop))

    def recycle(self, above_bytes: int = RECYCLE_RSS_BYTES) -> list[str]:
        """Restart the workers of this executor's own ``local`` cluster that hold more than
        ``above_bytes``; call it while no task runs. Returns their addresses (a ``tcp://``
        cluster's workers are never touched)."""
        if self._cluster is None:
            return []
        big = sorted(a for a, rss in self._client.run(_rss_bytes).items() if rss > above_bytes)
        if big:
            log.info("restarting %d dask worker(s) above %d MiB", len(big), above_bytes // 2**20)
            self._client.restart_workers(big, timeout=60, raise_for_error=False)
        return big

    def close(self) -> None:
        """Stop what this executor started (an external ``tcp://`` cluster keeps running)."""
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None
        if self._client is not None:
            if self._cluster is not None:  # what the workers logged (they write nothing to the console)
                try:
                    for worker, records in self._client.get_worker_logs().items():
                        for level, msg in records:
                            log.debug("worker %s: %s %s", worker, level, msg)
                except Exception as exc:  # a worker already gone: its log is lost, the run is not
                    log.debug("worker logs not collected: %s", exc)
            self._client.close()
            self._client = None
        if self._cluster is not None:
            self._cluster.close()
            self._cluster = None

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

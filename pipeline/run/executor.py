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
installed, and run one thread each (``dask worker --nthreads 1``: the report's figures are drawn
with matplotlib, which is not thread-safe, and the NetCDF work of a process takes turns,
``pipeline.io.NETCDF_LOCK``; the ``local`` cluster is made that way).

Reliability: the ``local`` cluster listens on 127.0.0.1 only, over TLS with credentials made for
this run (``security=True``: another local user cannot submit code to it), serves no dashboard
unless asked (``dashboard=True``), and is closed with the executor. Memory is bounded by
replacing the whole cluster between the driver's steps (:meth:`Executor.recycle`), never by restarting
workers while futures are held, so no finished task is lost and recomputed. Every wait has a
timeout: :meth:`Executor.as_completed` polls, and a cluster that has had no worker for
:data:`LOST_AFTER_S` seconds fails the tasks it still holds, naming them.

Several driver threads may share one executor (deployments side by side, ``--deployments-at-once``,
:data:`DEPLOYMENTS_AT_ONCE`): the cluster is started once, it is recycled only while no thread
holds futures (:meth:`Executor.holding`), and work run in the driver process itself (deployment
stages, lone tasks) takes :data:`IN_PROCESS` first, one piece at a time (matplotlib and HDF5 are
not thread-safe).
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import logging
import multiprocessing
import os
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from typing import Any

import dask

from pipeline.errors import ConfigError, PipelineError
from pipeline.log import PROGRESS_TOPIC, adopt, console, get_logger
from pipeline.run.memory import released_rss, then_trim
from pipeline.run.registry import serial_map

log = get_logger(__name__)
SCHEDULERS = ("sync", "threads", "local")
#: memory of one ``local`` worker before its nanny restarts it (a mission needs well under 1 GB)
WORKER_MEMORY_LIMIT = "4GiB"
#: resident memory above which a ``local`` worker is restarted, between the driver's steps (after a
#: chain of mission stages, :func:`pipeline.run.registry.steps`) and between
#: deployments: native libraries keep memory from task to task (rerun-sdk about 2.5 MB per
#: recording written), so without it a worker's memory grows with the number of missions it has
#: run rather than with the largest one. Between deployments it is measured after the worker
#: dropped its caches (the UKF's depth nodes) and gave its freed heap back to the OS
#: (:func:`released_rss`). What stays then is the imported libraries and compiled kernels
#: (520-570 MiB for a worker that ran every stage), which a fresh worker loads again in its first
#: tasks; at the 512 MiB limit used there before, whether the cluster was replaced after a
#: deployment depended on a few MiB (docs/scale.md, "Measured")
RECYCLE_RSS_BYTES = 640 * 2**20
#: how a ``local`` cluster starts its worker processes: forked from a server process that
#: imported :data:`WORKER_PRELOAD` once (``forkserver``, where the platform has it) instead of
#: fresh interpreters that import them again for every worker (``spawn``). The pages of those
#: imports stay shared with the server until a worker writes them. With the limit above, the
#: shared catalog ran in 98-99 s instead of 107-111 s, peaking 110-130 MiB higher (PSS). The
#: method is set while the cluster starts: a worker its nanny restarts after a crash is spawned
WORKER_START = "forkserver"
#: what the fork server imports: the libraries nearly every stage needs, whose import costs the
#: most time. Not the project's own modules or xarray: Python objects are written as they are
#: used (reference counts), so their pages would be copied into every worker anyway (with them
#: the catalog peaked 195 MiB higher for 1.6 s less). A module that fails to import there is
#: imported by the worker when a task needs it
WORKER_PRELOAD = ("distributed", "numpy", "pandas", "pyarrow.parquet", "numba", "netCDF4", "pyproj")
#: environment variables dask sets before it starts a worker process
#: (``distributed.nanny.pre-spawn-environ``) that a ``local`` cluster does not set: glibc's
#: ``MALLOC_TRIM_THRESHOLD_`` (65536 by dask's default) also fixes its mmap threshold, so every
#: array of 128 KiB or more is a fresh mmap whose pages fault in again (the replay's flight
#: arrays): 30 fleet missions replayed on 2 workers in 27.2 s with it, 15.7 s without, as fast as
#: in threads of one process (14.4 s). Memory stays bounded without it: a worker gives its freed
#: heap back after each task (:func:`pipeline.run.memory.then_trim`) and the executor replaces
#: workers above RECYCLE_RSS_BYTES between steps
WORKER_ENV_DROPPED = ("MALLOC_TRIM_THRESHOLD_",)
#: how often a wait for tasks looks at the cluster's health (s)
POLL_S = 5.0
#: a cluster without any worker for this long has lost the tasks it holds (s)
LOST_AFTER_S = 60.0
#: starting, querying and closing the cluster (s)
CLUSTER_TIMEOUT_S = 60.0
#: deployments a run works on at once on a dask cluster (``local``, ``tcp://``; ``sync`` and
#: ``threads`` run one at a time). More keep a large cluster busy: while one deployment runs its
#: deployment stages in the driver (the report, og1) or waits at a stage barrier for its slowest
#: mission, the others' tasks use the workers it leaves idle. On 2 cores it does not pay (the
#: CPUs are already busy): the shared catalog took 247.5, 263.5 and 274.3 s two at a time against
#: 257.4, 376.3 and 273.4 s one at a time in the runs beside them, and peaked at 2198-2307 MiB
#: instead of 2062-2115 (a worker keeps its caches while another deployment holds tasks on it),
#: so the default is one
DEPLOYMENTS_AT_ONCE = 1
#: held by whatever runs in the driver process itself: a deployment stage, a lone mission task
IN_PROCESS = threading.RLock()


def resolve_scheduler(scheduler: str | None) -> str:
    """``scheduler``, else ``$DASK_SCHEDULER_ADDRESS``, else ``local``; validated."""
    value = scheduler or os.environ.get("DASK_SCHEDULER_ADDRESS") or "local"
    if value not in SCHEDULERS and not value.startswith("tcp://"):
        raise ConfigError(f"--scheduler {value!r}: expected sync, threads, local or tcp://HOST:PORT")
    return value


def _worker_start() -> str:
    """:data:`WORKER_START` where this platform can start processes that way, else ``spawn``."""
    return WORKER_START if WORKER_START in multiprocessing.get_all_start_methods() else "spawn"


def _preload_fork_server() -> None:
    """Have the fork server import :data:`WORKER_PRELOAD` (under the multiprocessing method of
    the current dask config; nothing for ``spawn``). distributed sets its own preload list the
    first time it makes its context, so it is made first and ours replaces it; a fork server
    already running keeps what it imported."""
    from distributed.utils import get_mp_context

    ctx = get_mp_context()
    if ctx.get_start_method() == "forkserver":
        ctx.set_forkserver_preload(list(WORKER_PRELOAD))


class _Deferred:
    """A future that runs its call when first asked for (the ``sync`` executor)."""

    def __init__(self, fn: Callable, args: tuple):
        self._fn, self._args, self._done, self._value = fn, args, False, None

    def result(self) -> Any:
        if not self._done:
            with IN_PROCESS:
                self._value, self._done = self._fn(*self._args), True
        return self._value


class _Lost:
    """A task the cluster lost (no worker came back): its result raises, naming why; ``future``
    is the future it stands for."""

    def __init__(self, why: str, future: Any):
        self.why, self.future = why, future

    def result(self) -> Any:
        raise PipelineError(self.why)


class Executor:
    """Submit calls and collect their results as they complete.

    Parameters
    ----------
    scheduler : str | None
        ``sync``, ``threads``, ``local`` or ``tcp://HOST:PORT`` (see :func:`resolve_scheduler`).
    n_workers : int | None
        Workers of the ``threads`` pool and the ``local`` cluster (default: the CPU count).
    """

    def __init__(self, scheduler: str | None = None, n_workers: int | None = None, *, dashboard: bool = False):
        self.scheduler = resolve_scheduler(scheduler)
        self.n_workers = n_workers or os.cpu_count() or 1
        self.dashboard = dashboard
        self._pool: cf.ThreadPoolExecutor | None = None
        self._client = None
        self._cluster = None
        self._started = False  # a cluster ran once: later lone tasks go to a cluster too
        self._lock = threading.RLock()  # starting, recycling and closing; the count of holders
        self._holders = 0  # driver threads between their first submit and their last result
        self._closed = False  # closed (the run was interrupted): nothing more is submitted

    def deployments_at_once(self, asked: int | None = None) -> int:
        """How many deployments the driver runs side by side on this executor: ``asked`` (default
        :data:`DEPLOYMENTS_AT_ONCE`) on a dask cluster, one on ``sync`` and ``threads``."""
        n = DEPLOYMENTS_AT_ONCE if asked is None else asked
        if n < 1:
            raise ConfigError(f"--deployments-at-once must be >= 1, got {n}")
        return 1 if self.scheduler in ("sync", "threads") else n

    @contextlib.contextmanager
    def holding(self) -> Iterator[None]:
        """Mark the block in which the calling thread submits tasks and waits for them: the
        cluster is not recycled meanwhile (:meth:`recycle` in another thread leaves it be)."""
        with self._lock:
            self._holders += 1
        try:
            yield
        finally:
            with self._lock:
                self._holders -= 1

    def _check_open(self) -> None:
        if self._closed:
            raise PipelineError("the run was interrupted: no more tasks are started (the next run does them)")

    def _start(self) -> None:
        with self._lock:
            self._check_open()
            if self.scheduler == "threads" and self._pool is None:
                self._pool = cf.ThreadPoolExecutor(self.n_workers, thread_name_prefix="glider-replay")
            elif self.scheduler not in ("sync", "threads") and self._client is None:
                from distributed import Client, LocalCluster

                adopt("distributed", "tornado", "bokeh")  # their records go to the run's log file, not the console
                for name in ("distributed", "tornado", "bokeh"):  # their INFO chatter drowns the stages' log
                    logging.getLogger(name).setLevel(logging.WARNING)
                if self.scheduler == "local":
                    # a runaway mission is killed by its nanny and fails after one retry; the others go on
                    env = {k: v for k, v in dask.config.get("distributed.nanny.pre-spawn-environ", {}).items()
                           if k not in WORKER_ENV_DROPPED}
                    conf = {"distributed.scheduler.allowed-failures": 1,
                            "distributed.worker.multiprocessing-method": _worker_start(),
                            "distributed.nanny.pre-spawn-environ": env}
                    if not self.dashboard:
                        conf["distributed.scheduler.http.routes"] = []
                    with dask.config.set(conf):
                        _preload_fork_server()
                        self._cluster = LocalCluster(
                            n_workers=self.n_workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                            security=True, memory_limit=WORKER_MEMORY_LIMIT, silence_logs=logging.CRITICAL,
                            # (workers' stderr is the console) dask always starts the scheduler's HTTP
                            # server: without --dashboard it gets a random local port, no route and no
                            # Bokeh dashboard
                            dashboard_address="127.0.0.1:8787" if self.dashboard else "127.0.0.1:0",
                            scheduler_kwargs={"dashboard": self.dashboard}, worker_dashboard_address=None)
                    self._client = Client(self._cluster, set_as_default=False, timeout=CLUSTER_TIMEOUT_S)
                    if self.dashboard:
                        log.info("dask dashboard: %s", self._cluster.dashboard_link)
                    self._started = True
                else:
                    try:
                        self._client = Client(self.scheduler, timeout="20s", set_as_default=False)
                    except OSError as exc:
                        raise ConfigError(f"--scheduler {self.scheduler}: cannot reach the dask scheduler ({exc}); "
                                          "start it (`dask scheduler`) or check the address") from None
                # progress inside a mission, from the workers, printed here (pipeline.log.progress)
                self._client.subscribe_topic(PROGRESS_TOPIC, lambda event: console("%s", event[1]))
                log.info("dask: %s, %d workers", self._client.scheduler.address,
                         len(self._client.scheduler_info()["workers"]))

    def submit(self, fn: Callable, *args: Any):
        """Schedule ``fn(*args)``; returns a future (``.result()``)."""
        if self.scheduler == "sync":
            return _Deferred(fn, args)
        self._start()
        if self._pool is not None:
            return self._pool.submit(fn, *args)
        return self._client.submit(then_trim, fn, *args, pure=False)

    def submit_all(self, fn: Callable, calls: Iterable[tuple]) -> list:
        """``submit(fn, *args)`` for each ``args`` of ``calls``; on ``local``, a lone call while
        the cluster has not started runs in this process instead (when it is asked for)."""
        calls = list(calls)
        if self.scheduler == "local" and not self._started and len(calls) == 1:
            log.debug("one task: run in this process, no cluster started")
            return [_Deferred(fn, calls[0])]
        return [self.submit(fn, *args) for args in calls]

    def map(self, fn: Callable, calls: Iterable[tuple]) -> list:
        """``[fn(*args) for args in calls]``, the calls spread over the workers of a dask cluster
        this executor has running (``local`` once a mission stage started it, ``tcp://`` once
        connected); in this process otherwise (``sync``; ``threads``, since what a deployment
        stage fans out, matplotlib figures, is not thread-safe; no cluster started for so
        little). Returns the results in the order of ``calls``; when calls fail, the first
        failure is raised after every call came back."""
        calls = list(calls)
        with self.holding():
            self._check_open()
            client = self._client
            if client is None or len(calls) < 2:
                return serial_map(fn, calls)
            # ahead of the mission tasks queued by another deployment: the driver waits for these
            futures = [client.submit(then_trim, fn, *args, pure=False, priority=1) for args in calls]
            order = {id(f): i for i, f in enumerate(futures)}
            results: list = [None] * len(calls)
            errors: list[Exception] = []
            for f in self.as_completed(futures):  # every one waited for (a lost cluster is then closed)
                try:
                    results[order[id(getattr(f, "future", f))]] = f.result()  # a lost task names its future
                except Exception as exc:  # a failed or lost task (no worker left): raised once all are back
                    errors.append(exc)
                if hasattr(f, "release"):
                    f.release()
        if errors:
            raise errors[0]
        return results

    def as_completed(self, futures: Iterable) -> Iterator:
        """The futures in the order they finish (in-process ones: in order, each run when reached).
        On a dask cluster the wait polls every :data:`POLL_S`; when the cluster has had no worker
        for :data:`LOST_AFTER_S`, the tasks not finished come back as failed (their ``result()``
        raises, saying they were lost) instead of waiting forever."""
        futures = list(futures)
        if all(isinstance(f, _Deferred) for f in futures):
            return iter(futures)
        if self._pool is not None:
            return cf.as_completed(futures)
        return self._dask_completed(futures)

    def _dask_completed(self, futures: list) -> Iterator:
        pending, checked, alone_since = list(futures), time.monotonic(), None
        while pending:
            done = [f for f in pending if f.done()]
            if done:
                gone = {id(f) for f in done}
                pending = [f for f in pending if id(f) not in gone]
                alone_since = None
                yield from done
                continue
            time.sleep(0.05)
            if time.monotonic() - checked < POLL_S:
                continue
            checked = time.monotonic()
            try:
                n = len(self._client.scheduler_info()["workers"]) if self._client.status == "running" else 0
            except Exception:  # the scheduler itself is gone
                n = 0
            alone_since = None if n else (alone_since or checked)
            if alone_since is not None and checked - alone_since >= LOST_AFTER_S:
                why = (f"lost: the dask cluster ({self.scheduler}) had no worker for {LOST_AFTER_S:.0f} s; "
                       "the task did not finish (it is retried at the next run)")
                log.error("%s; %d task(s) lost", why, len(pending))
                for f in pending:
                    f.release()
                yield from (_Lost(why, f) for f in pending)
                self._close_dask()  # the next stage starts a fresh cluster (local) or reconnects
                return

    def recycle(self, above_bytes: int = RECYCLE_RSS_BYTES, *, release: bool = False) -> list[str]:
        """Replace this executor's own ``local`` cluster when one of its workers holds more than
        ``above_bytes`` (the next task starts a fresh one); call it when no future is held. A
        worker above it by its heartbeat first returns its freed memory to the OS
        (:func:`released_rss`, keeping its caches), and what it holds then is compared.
        ``release``: every worker first also drops its caches (between deployments: a warm worker
        saves the next deployment its imports). Returns the addresses of the workers above
        the limit (a ``tcp://`` cluster is never touched). While another thread holds futures
        (:meth:`holding`), nothing is replaced and no cache dropped: the workers only hand back
        their freed heap."""
        with self._lock:
            if self._cluster is None:
                return []
            try:
                if release:  # caches are dropped only under nobody's tasks; freed heap is handed back
                    rss = self._client.run(released_rss, not self._holders)
                else:  # the workers' memory as their last heartbeat told the scheduler (no wait on a worker)
                    rss = {a: w["metrics"]["memory"]
                           for a, w in self._client.scheduler_info(n_workers=-1)["workers"].items()}
                    if any(b > above_bytes for b in rss.values()):
                        # freed heap the allocator kept is often most of it (after a large replay:
                        # 120-170 MiB); handed back, the worker keeps its warm imports and caches
                        rss = self._client.run(released_rss, False)
                big = sorted(a for a, b in rss.items() if b > above_bytes)
            except Exception as exc:  # a cluster that cannot answer is replaced as well (below)
                log.warning("dask workers did not report their memory (%s)", exc)
                big = ["?"]
            if big and self._holders:
                log.info("%d dask worker(s) above %d MiB; the cluster stays while another deployment holds "
                         "tasks on it (the next recycle looks again)", len(big), above_bytes // 2**20)
                return []
            if big:
                log.info("replacing the dask cluster: %d worker(s) above %d MiB", len(big), above_bytes // 2**20)
                self._close_dask()
            return big

    def _close_dask(self) -> None:
        with self._lock:
            if self._client is not None and self._cluster is not None:  # what the workers logged (not the console)
                try:
                    for worker, records in self._client.get_worker_logs().items():
                        for level, msg in records:
                            log.debug("worker %s: %s %s", worker, level, msg)
                except Exception as exc:  # a worker already gone: its log is lost, the run is not
                    log.debug("worker logs not collected: %s", exc)
            for obj in (self._client, self._cluster):
                if obj is not None:
                    try:
                        obj.close(timeout=CLUSTER_TIMEOUT_S)
                    except Exception as exc:  # a broken cluster is abandoned, not waited for
                        log.warning("closing dask %s: %s", type(obj).__name__, exc)
            self._client = self._cluster = None

    def close(self) -> None:
        """Stop what this executor started (an external ``tcp://`` cluster keeps running); later
        submits raise :class:`PipelineError`."""
        self._closed = True
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None
        self._close_dask()

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

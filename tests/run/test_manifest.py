"""Content hashes, the manifest's freshness rule, the lock and the executors."""

from __future__ import annotations

import hashlib
import multiprocessing as mp
import os
import threading
import time

import pytest

from pipeline.errors import ConfigError, LockedError, PipelineError
from pipeline.run.executor import Executor, resolve_scheduler
from pipeline.run.memory import released_rss
from pipeline.run.lock import deployment_lock
from pipeline.run.manifest import HashCache, Manifest, code_version, tool_versions


def test_hash_cache_hashes_content_and_reuses_stat(tmp_path):
    f = tmp_path / "a.bin"
    f.write_bytes(b"glider" * 1000)
    cache = HashCache(tmp_path / ".h.json")
    assert cache.sha256(f) == hashlib.sha256(b"glider" * 1000).hexdigest()
    cache.save()
    # a stale cache entry with the same (size, mtime) is trusted: proves no re-read happens
    again = HashCache(tmp_path / ".h.json")
    again._table[str(f)][2] = "cached"
    assert again.sha256(f) == "cached"
    os.utime(f, ns=(time.time_ns(), time.time_ns() + 10**9))  # touch: re-hashed, same content
    assert again.sha256(f) == hashlib.sha256(b"glider" * 1000).hexdigest()
    assert again.sha256(tmp_path / "none") is None


def test_manifest_freshness(tmp_path):
    dep = tmp_path / "dep"
    (dep / "replay").mkdir(parents=True)
    src, out = tmp_path / "in.txt", dep / "replay" / "m.parquet"
    src.write_text("one")
    hashes, man = HashCache(dep / ".h.json"), Manifest(dep, "dep")
    plan = man.plan("replay", [src], {"speed_mps": 0.2}, hashes)
    assert not man.fresh("m", "replay", plan, hashes)
    out.write_text("result")
    man.record("m", "replay", plan, [out], hashes, seconds=1.0)
    reloaded = Manifest(dep, "dep")
    assert reloaded.get("m", "replay")["outputs"] == {"replay/m.parquet": hashlib.sha256(b"result").hexdigest()}
    assert reloaded.fresh("m", "replay", man.plan("replay", [src], {"speed_mps": 0.2}, hashes), hashes)
    assert not reloaded.fresh("m", "replay", man.plan("replay", [src], {"speed_mps": 0.3}, hashes), hashes)
    src.write_text("two")
    assert not reloaded.fresh("m", "replay", man.plan("replay", [src], {"speed_mps": 0.2}, hashes), hashes)
    src.write_text("one")
    out.write_text("tampered")
    assert not reloaded.fresh("m", "replay", man.plan("replay", [src], {"speed_mps": 0.2}, hashes), hashes)
    assert reloaded.fresh("m", "replay", plan, hashes, check_content=False)
    out.unlink()
    assert not reloaded.fresh("m", "replay", plan, hashes, check_content=False)
    man.record("m", "replay", plan, [], hashes, seconds=0.1, error="boom")
    assert not Manifest(dep, "dep").fresh("m", "replay", plan, hashes)
    assert man.forget("m") == [] and Manifest(dep, "dep").missions() == []


def test_code_and_tool_versions():
    assert len(code_version("export")) == 64 and code_version("export") != code_version("ingest")
    assert tool_versions("export")["rerun-sdk"] == "0.41.0"
    assert tool_versions("export")["foxglove-sdk"] == "0.30.3"


def _hold(path, ready, release):
    with deployment_lock(path):
        ready.set()
        release.wait(10)


def _start_holder(path):
    """A process holding the deployment lock of ``path`` until ``release`` is set."""
    ctx = mp.get_context("spawn")
    ready, release = ctx.Event(), ctx.Event()
    holder = ctx.Process(target=_hold, args=(path, ready, release))
    holder.start()
    assert ready.wait(30)
    return holder, release


def test_lock_refuses_then_waits(tmp_path):
    holder, release = _start_holder(tmp_path)
    try:
        with pytest.raises(LockedError, match=rf"another run \(pid {holder.pid}.*--wait"):
            with deployment_lock(tmp_path):
                pass
        t0 = time.monotonic()
        timer = threading.Timer(0.5, release.set)
        timer.start()
        with deployment_lock(tmp_path, wait_s=20):
            assert time.monotonic() - t0 >= 0.4
        timer.join()
    finally:
        release.set()
        holder.join(10)


def test_lock_released_by_sigkill(tmp_path):
    holder, _ = _start_holder(tmp_path)
    holder.kill()
    holder.join(10)
    with deployment_lock(tmp_path):  # the kernel dropped the dead holder's lock
        pass


def _square(x):
    return x * x


@pytest.mark.parametrize("scheduler", ["sync", "threads"])
def test_executor_results(scheduler):
    with Executor(scheduler, n_workers=2) as ex:
        futs = {ex.submit(_square, i): i for i in range(5)}
        assert sorted(f.result() for f in ex.as_completed(futs)) == [0, 1, 4, 9, 16]


def _worker_env() -> str | None:
    import os

    return os.environ.get("MALLOC_TRIM_THRESHOLD_")


def test_local_workers_start_without_dask_malloc_trim_threshold(monkeypatch):
    """dask's default MALLOC_TRIM_THRESHOLD_ fixes glibc's mmap threshold in its workers (every
    large array a fresh mapping: a replay took 1.7x the CPU); a ``local`` cluster drops it."""
    monkeypatch.delenv("MALLOC_TRIM_THRESHOLD_", raising=False)
    with Executor("local", n_workers=1) as ex:
        futs = [ex.submit(_worker_env), ex.submit(_worker_env)]
        assert [f.result() for f in ex.as_completed(futs)] == [None, None]


def test_sync_executor_runs_lazily_in_order():
    seen = []
    with Executor("sync") as ex:
        futs = [ex.submit(seen.append, i) for i in range(3)]
        assert seen == []
        it = ex.as_completed(futs)
        next(it).result()
        assert seen == [0]


def test_scheduler_resolution(monkeypatch):
    monkeypatch.delenv("DASK_SCHEDULER_ADDRESS", raising=False)
    assert resolve_scheduler(None) == "local"
    monkeypatch.setenv("DASK_SCHEDULER_ADDRESS", "tcp://127.0.0.1:1")
    assert resolve_scheduler(None) == "tcp://127.0.0.1:1"
    assert resolve_scheduler("sync") == "sync"
    with pytest.raises(ConfigError, match="tcp://HOST:PORT"):
        resolve_scheduler("mpi")


def test_local_executor_runs_a_lone_task_in_this_process():
    """One task before the cluster started: run here, no cluster; two: on the cluster's workers."""
    import os

    with Executor("local", n_workers=1) as ex:
        (lone,) = ex.submit_all(os.getpid, [()])
        assert next(iter(ex.as_completed([lone]))).result() == os.getpid() and ex._client is None
        pids = [f.result() for f in ex.as_completed(ex.submit_all(os.getpid, [(), ()]))]
        assert ex._client is not None and os.getpid() not in pids
        (after,) = ex.submit_all(os.getpid, [()])  # the cluster is up: it takes lone tasks too
        assert next(iter(ex.as_completed([after]))).result() != os.getpid()


def test_recycle_replaces_the_cluster_only_above_the_limit():
    import os

    with Executor("local", n_workers=1) as ex:
        assert ex.recycle(0) == []  # no cluster started: nothing to replace
        before = {f.result() for f in ex.as_completed(ex.submit_all(os.getpid, [(), ()]))}
        assert ex.recycle(2**40) == []
        assert len(ex.recycle(0)) == 1
        after = {f.result() for f in ex.as_completed(ex.submit_all(os.getpid, [(), ()]))}
        assert len(before) == len(after) == 1 and before != after


def test_recycle_after_release_keeps_a_warm_worker_and_replaces_one_holding_more():
    """Between deployments the workers first drop their caches and return freed memory; the
    limit is then compared with what they really hold."""
    import os

    with Executor("local", n_workers=1) as ex:
        before = {f.result() for f in ex.as_completed(ex.submit_all(os.getpid, [(), ()]))}
        assert ex.recycle(2**40, release=True) == []  # kept: the same worker runs the next tasks
        kept = {f.result() for f in ex.as_completed(ex.submit_all(os.getpid, [(), ()]))}
        assert kept == before
        assert len(ex.recycle(0, release=True)) == 1
        after = {f.result() for f in ex.as_completed(ex.submit_all(os.getpid, [(), ()]))}
        assert after != before


def test_released_rss_drops_the_node_cache():
    import pipeline.replay.ukf as ukf
    from pipeline.run.memory import released_rss

    ukf.segment_ellipses([800.0], 33.3, pitch_deg=26.0, speed_mps=0.25)
    assert ukf._NODES
    assert released_rss(drop_caches=False) > 0 and ukf._NODES  # between stages: the cache stays
    assert released_rss() > 0 and not ukf._NODES and not ukf._NODE_STATES


_HELD: list = []


def _fragment_heap() -> tuple[int, int]:
    """Leave about 256 MiB of freed heap that glibc keeps (a live block above it stops the heap
    from shrinking at its top): what a large replay leaves behind. Returns the resident bytes
    before (imports done, freed heap handed back) and after."""
    import numpy as np
    import psutil

    before = released_rss(drop_caches=False)
    blocks = [np.ones(8192) for _ in range(4096)]  # 64 KiB each: heap, not mmap
    _HELD.append(blocks[-1])
    del blocks
    return before, psutil.Process().memory_info().rss


def test_recycle_keeps_a_worker_whose_memory_is_freed_heap():
    """A worker over the limit by its heartbeat first hands its freed heap back to the OS; only
    what it still holds is compared, so it keeps its warm imports and caches."""
    with Executor("local", n_workers=1) as ex:
        base = ex.submit(os.getpid).result()
        before, high = ex.submit(_fragment_heap).result()
        assert high > before + 150 * 2**20
        deadline = time.monotonic() + 15.0  # the scheduler hears of it at the next heartbeat
        while time.monotonic() < deadline and max(
                w["metrics"]["memory"] for w in ex._client.scheduler_info()["workers"].values()) < before + 150 * 2**20:
            time.sleep(0.2)
        assert ex.recycle(before + 100 * 2**20) == []
        assert ex.submit(os.getpid).result() == base


def test_local_cluster_is_private_and_serves_no_dashboard():
    """The local cluster listens on 127.0.0.1 over TLS (credentials of this run only) and its
    HTTP server (dask always starts one) serves nothing without --dashboard."""
    import os
    import urllib.error
    import urllib.request

    with Executor("local", n_workers=1) as ex:
        assert next(iter(ex.as_completed(ex.submit_all(os.getpid, [(), ()])))).result() != os.getpid()
        sched = ex._cluster.scheduler
        assert sched.address.startswith("tls://127.0.0.1:")
        assert sched.http_server.port != 8787
        for route in ("/status", "/health", "/info/main/workers.html"):
            with pytest.raises(urllib.error.HTTPError, match="404"):
                urllib.request.urlopen(f"http://127.0.0.1:{sched.http_server.port}{route}", timeout=10)
    assert ex._cluster is None and ex._client is None  # closed with the executor


def _how_started(modules: tuple[str, ...]) -> tuple[str, list[str]]:
    """In a worker: its parent's command line, and which of ``modules`` it has imported."""
    import sys

    import psutil

    return " ".join(psutil.Process(os.getppid()).cmdline()), [m for m in modules if m in sys.modules]


def test_local_workers_are_forked_from_a_server_that_imported_the_preloads():
    """Where the platform has it, the workers come from a fork server that imported the heavy
    libraries once (``WORKER_START``, ``WORKER_PRELOAD``), a replaced cluster's workers too."""
    import pipeline.run.executor as executor

    if "forkserver" not in mp.get_all_start_methods():
        pytest.skip("no forkserver start method on this platform")
    with Executor("local", n_workers=1) as ex:
        for _ in range(2):
            ex.submit_all(os.getpid, [(), ()])[0].result()  # two calls: the cluster starts
            parent, preloaded = ex.submit(_how_started, executor.WORKER_PRELOAD).result()
            assert "forkserver" in parent
            assert preloaded == list(executor.WORKER_PRELOAD)  # numba, netCDF4, pyproj: no task imports them
            assert ex.recycle(0)  # replaced: the next submit starts a fresh cluster


def test_recycle_leaves_the_cluster_while_another_thread_holds_tasks():
    """Two deployments at once: one finishing a stage must not replace the cluster, nor drop the
    workers' caches, under the tasks of the other; once nobody holds tasks, it does."""
    with Executor("local", n_workers=1) as ex:
        before = ex.submit(os.getpid).result()
        inside, leave = threading.Event(), threading.Event()

        def other_deployment() -> None:
            with ex.holding():
                inside.set()
                leave.wait(60)

        t = threading.Thread(target=other_deployment)
        t.start()
        inside.wait(60)
        assert ex.recycle(0) == [] and ex.recycle(0, release=True) == []
        assert ex.submit(os.getpid).result() == before  # the same worker: nothing was replaced
        leave.set()
        t.join()
        assert len(ex.recycle(0)) == 1
        assert ex.submit(os.getpid).result() != before


def test_a_closed_executor_starts_no_more_tasks():
    """After an interrupt the driver closes the executor: a deployment still running in another
    thread gets an error at its next stage, not a fresh cluster."""
    ex = Executor("local", n_workers=1)
    ex.close()
    with pytest.raises(PipelineError, match="interrupted"):
        ex.submit(os.getpid)
    with pytest.raises(PipelineError, match="interrupted"):
        ex.map(os.getpid, [(), ()])
    assert ex._client is None

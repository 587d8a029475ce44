"""The driver under faults, on the tiny generated deployment of tests/run/test_driver.py: a dask
worker SIGKILLed in the middle of a run does not stop it, a finished task is never recomputed
(the second run after any first one is a no-op, with the ``local`` scheduler), leftovers of a
killed write are removed under the lock, and an archive outside the project runs end to end."""

from __future__ import annotations

import os
import shutil
import signal
import threading
import time
from pathlib import Path

import psutil
import pytest

from pipeline.io import read_json
from pipeline.run import run
from tests.run.test_driver import assert_same_tables, base, clean, fresh, ran, root  # noqa: F401 (fixtures)


def _workers() -> list[psutil.Process]:
    """The dask worker processes this process started: forked by the multiprocessing fork
    server (``pipeline.run.executor.WORKER_START``), or spawned (``spawn_main``)."""
    found = []
    for p in psutil.Process().children(recursive=True):
        try:
            cmd, parent = " ".join(p.cmdline()), p.parent()
            forked = parent is not None and "forkserver" in " ".join(parent.cmdline())
        except psutil.Error:  # ended meanwhile, or a zombie not yet reaped
            continue
        if "resource_tracker" not in cmd and (forked or "spawn_main" in cmd):
            found.append(p)
    return found


def test_a_worker_killed_mid_run_the_run_finishes_and_the_next_is_a_no_op(base, fresh):
    root = fresh
    manifest = root / "out" / "tiny" / "manifest.json"
    killed: list[int] = []

    def killer() -> None:
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline and not killed:
            try:
                started = any("replay" in e for e in read_json(manifest)["missions"].values())
            except (FileNotFoundError, ValueError, KeyError):
                started = False
            workers = _workers()
            if started and workers:
                workers[0].send_signal(signal.SIGKILL)
                killed.append(workers[0].pid)
            time.sleep(0.05)

    t = threading.Thread(target=killer, daemon=True)
    t.start()
    s = run([root / "desc.toml"], scheduler="local", n_workers=2)
    t.join(5)
    assert killed, "no worker was running while the replay stage ran"
    assert s.ok, s.render()
    assert_same_tables(clean(base), root / "out" / "tiny")
    again = run([root / "desc.toml"], scheduler="local", n_workers=2)
    assert again.ok and ran(again) == {}, again.render()


@pytest.mark.parametrize("repeat", range(2))
def test_second_local_run_after_a_fresh_one_is_a_no_op(base, fresh, repeat):
    first = run([fresh / "desc.toml"], scheduler="local", n_workers=2)
    assert first.ok, first.render()
    second = run([fresh / "desc.toml"], scheduler="local", n_workers=2)
    assert second.ok and ran(second) == {}, second.render()


def test_stale_tmp_files_are_removed_under_the_lock(base, fresh):
    dep = fresh / "out" / "tiny"
    (dep / "replay").mkdir(parents=True, exist_ok=True)
    stale = [dep / "replay" / ".x.parquet.abc123.tmp", dep / ".manifest.json.q1w2.tmp"]
    for p in stale:
        p.write_bytes(b"half a file")
    s = run([fresh / "desc.toml"], scheduler="sync")
    assert s.ok, s.render()
    assert not any(p.exists() for p in stale)
    assert not list(dep.rglob(".*.tmp"))


def test_an_archive_outside_the_project_runs_end_to_end(base, tmp_path_factory):
    """A descriptor naming its archive and ocean files by absolute paths in a temporary folder
    (outside the project and ../shared) runs every stage."""
    _, pristine = base
    data = tmp_path_factory.mktemp("elsewhere")
    src = pristine / "out" / "_generated" / "seed-7" / "tiny"
    shutil.copytree(src / "archive", data / "archive")
    shutil.copytree(src / "ocean", data / "ocean")
    desc = tmp_path_factory.mktemp("catalog") / "abs.toml"
    desc.write_text(f'name = "abs"\narchive = ["{data / "archive"}"]\noutput = "out"\n'
                    f'[ocean]\nname = "tiny-model"\nlocation = "glob"\npath = "{data / "ocean"}/*.nc"\n')
    assert Path(os.path.commonpath([data, desc.parent])) != desc.parent  # really elsewhere
    s = run([desc], scheduler="sync")
    assert s.ok, s.render()
    (d,) = s.deployments
    assert d.segments == 12 and len(d.missions) == 4 and sorted(ran(s)["verify"]) == sorted(d.missions)


def _damage_keeping_mtime(path: Path, n: int = 64) -> None:
    st = path.stat()
    b = bytearray(path.read_bytes())
    for i in range(n):
        k = len(b) // 2 + 97 * i
        b[k] ^= 0xFF
    path.write_bytes(bytes(b))
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns))


def test_a_corrupted_cached_subset_is_fetched_again(base, root):
    dep = root / "out" / "tiny"
    mission = sorted(read_json(dep / "manifest.json")["missions"])[0]
    record = read_json(dep / "ocean" / f"{mission}.json")
    cached = Path(record["cache_file"])
    _damage_keeping_mtime(cached)
    s = run([root / "desc.toml"], scheduler="sync")
    assert s.ok, s.render()
    assert mission in ran(s)["fetch"]
    from pipeline.io import sha256_file

    assert sha256_file(cached) == read_json(dep / "ocean" / f"{mission}.json")["sha256"] == record["sha256"]
    assert_same_tables(clean(base), dep)
    again = run([root / "desc.toml"], scheduler="sync")
    assert again.ok and ran(again) == {}, again.render()


def test_an_output_changed_in_place_with_its_mtime_kept_is_recomputed(base, root):
    dep = root / "out" / "tiny"
    target = sorted((dep / "tracks").glob("*.parquet"))[0]
    mission = target.name.split(".")[0]
    _damage_keeping_mtime(target)
    s = run([root / "desc.toml"], scheduler="sync")
    assert s.ok, s.render()
    assert ran(s)["replay"] == [mission]
    assert_same_tables(clean(base), dep)


def test_a_cluster_that_lost_every_worker_is_reported_not_waited_for(monkeypatch):
    """Tasks held by a cluster without workers come back as failed within the bound (here 2 s),
    saying they were lost; the executor then starts a fresh cluster for the next task."""
    from pipeline.errors import PipelineError
    from pipeline.run import executor as ex_mod

    monkeypatch.setattr(ex_mod, "LOST_AFTER_S", 2.0)
    monkeypatch.setattr(ex_mod, "POLL_S", 0.2)
    with ex_mod.Executor("local", n_workers=1) as ex:
        futures = ex.submit_all(time.sleep, [(60,), (60,)])
        time.sleep(1.0)
        ex._cluster.scale(0)  # every worker leaves; nothing will run the tasks
        t0 = time.monotonic()
        results = list(ex.as_completed(futures))
        assert time.monotonic() - t0 < 30
        for f in results:
            with pytest.raises(PipelineError, match="lost: the dask cluster"):
                f.result()
        assert next(iter(ex.as_completed(ex.submit_all(os.getpid, [(), ()])))).result() != os.getpid()

"""The driver end to end on a tiny generated deployment (2 gliders x 2 missions x 3 segments):
incremental re-runs, dask scale-out, SIGKILL mid-replay, concurrent runs, bad inputs.

One clean ``sync`` run (session fixture) is the reference; each test works on a copy of it
(the manifest stores paths relative to the deployment folder, so a copy stays valid).
"""

from __future__ import annotations

import fcntl
import hashlib
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pyarrow.parquet as pq
import pytest

from bench.run import perturb_fix
from pipeline.ingest import group_by_mission
from pipeline.io import read_json
from pipeline.run import run
from pipeline.run.catalog import ROOT
from pipeline.run.summary import DEPLOYMENT

SCENARIO = """
name = "tiny"
description = "test scenario: two gliders, two short missions each (synthetic)"
seed = 7
[region]
lat_deg = [33.30, 33.56]
lon_deg = [-118.66, -118.40]
[ocean]
field = "coastal"
grid_step_km = 3.0
n_levels = 6
time_step_h = 1.0
file_hours = 24
angle_deg = 30.0
[ocean.options]
coast = [[32.6, -117.1], [34.1, -119.2]]
n_eddies = 2
[model_error]
rms_mps = 0.05
length_scale_km = 20.0
time_scale_h = 24.0
[[gliders]]
name = "rusalka"
[[gliders.missions]]
start_utc = "2009-04-22T00:30:00Z"
start_lat_deg = 33.518
start_lon_deg = -118.520
segments = 3
waypoints = [[33.500, -118.520], [33.500, -118.4985], [33.518, -118.4985]]
[[gliders.missions]]
start_utc = "2009-04-22T12:00:00Z"
start_lat_deg = 33.518
start_lon_deg = -118.520
segments = 3
waypoints = [[33.500, -118.520], [33.500, -118.4985], [33.518, -118.4985]]
[[gliders]]
name = "heha"
[[gliders.missions]]
start_utc = "2009-04-22T02:00:00Z"
start_lat_deg = 33.350
start_lon_deg = -118.5785
segments = 3
waypoints = [[33.368, -118.5785], [33.368, -118.600], [33.350, -118.600]]
[[gliders.missions]]
start_utc = "2009-04-22T14:00:00Z"
start_lat_deg = 33.350
start_lon_deg = -118.5785
segments = 3
waypoints = [[33.368, -118.5785], [33.368, -118.600], [33.350, -118.600]]
"""
# as catalog/deployments/demo.toml: archive and ocean (the model hindcast) generated on first use
DESCRIPTOR = 'name = "tiny"\noutput = "out"\n[simulate]\nscenario = "tiny.toml"\nseed = 7\n'


def _py(*args: str, **kw) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "pipeline", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **kw)


def tables(dep_dir: Path) -> dict[str, pd.DataFrame]:
    """Every Parquet table of a deployment."""
    return {str(p.relative_to(dep_dir)): pq.read_table(p).to_pandas() for p in sorted(dep_dir.rglob("*.parquet"))}


def assert_same_tables(a: Path, b: Path) -> None:
    """Same files, same rows, same values: exact for text, times and integers; floats to 1e-9
    relative (the UKF's parallel numba kernels differ between processes in the last bits)."""
    ta, tb = tables(a), tables(b)
    assert sorted(ta) == sorted(tb)
    for k in ta:
        pd.testing.assert_frame_equal(ta[k], tb[k], check_exact=False, rtol=1e-9, atol=0.0, obj=k)
    assert sorted(p.name for p in (a / "replays").iterdir()) == sorted(p.name for p in (b / "replays").iterdir())


def ran(summary) -> dict[str, list[str]]:
    (dep,) = summary.deployments
    return dep.ran


@pytest.fixture(scope="session")
def base(tmp_path_factory) -> tuple[Path, Path]:
    """A clean sync run of the tiny deployment, made in ``work`` and kept in ``pristine``
    (``<root>/{tiny.toml,desc.toml,out/}``). Tests run in ``work``, restored from ``pristine``,
    so every absolute path is the same as in the clean run."""
    top = tmp_path_factory.mktemp("driver")
    work, pristine = top / "work", top / "pristine"
    work.mkdir()
    (work / "tiny.toml").write_text(SCENARIO)
    (work / "desc.toml").write_text(DESCRIPTOR)
    summary = run([work / "desc.toml"], scheduler="sync")
    assert summary.ok, summary.render()
    shutil.copytree(work, pristine, symlinks=True)
    return work, pristine


def _restore(base: tuple[Path, Path], *, outputs: bool) -> Path:
    work, pristine = base
    shutil.rmtree(work)
    shutil.copytree(pristine, work, symlinks=True)
    if not outputs:
        shutil.rmtree(work / "out" / "tiny")
    return work


@pytest.fixture
def root(base) -> Path:
    """The clean run, to re-run."""
    return _restore(base, outputs=True)


@pytest.fixture
def fresh(base) -> Path:
    """The generated archive only (no deployment outputs)."""
    return _restore(base, outputs=False)


def clean(base) -> Path:
    return base[1] / "out" / "tiny"


def mission_files(root: Path) -> dict[str, list[Path]]:
    groups = group_by_mission([root / "out" / "_generated" / "seed-7" / "tiny" / "archive"])
    return {m: fs for m, fs in groups.items() if m not in ("", "unassigned")}


def test_first_run_did_every_stage(base):
    man = read_json(clean(base) / "manifest.json")
    missions = sorted(man["missions"])
    assert len(missions) == 4 and {m.split("-")[0] for m in missions} == {"rusalka", "heha"}
    for m in missions:
        assert set(man["missions"][m]) == {"ingest", "fetch", "replay", "export", "verify"}
        assert all(e["status"] == "ok" for e in man["missions"][m].values())
        rep = man["missions"][m]["replay"]
        assert rep["params"]["replay"]["pitch_deg"] == 26.0 and len(rep["code"]) == 64
        assert set(rep["outputs"]) == {f"replay/{m}.parquet", f"tracks/{m}.parquet", f"aims/{m}.parquet"}
        assert man["missions"][m]["export"]["tools"]["rerun-sdk"] == "0.41.0"
    assert {"simulate", "ingest", "aggregate", "forecast", "report"} <= set(man["deployment_stages"])
    assert pq.read_metadata(clean(base) / "segments.parquet").num_rows == 12


def test_noop_and_touch_recompute_nothing(root):
    s = run([root / "desc.toml"], scheduler="sync")
    assert s.ok and ran(s) == {}, s.render()
    assert len(s.deployments[0].missions_skipped()) == 4
    later = time.time_ns() + 5 * 10**9
    for p in (root / "out" / "_generated").rglob("*"):
        os.utime(p, ns=(later, later))
    s = run([root / "desc.toml"], scheduler="sync")
    assert s.ok and ran(s) == {}, s.render()


def _forecast_digests(root: Path) -> dict[str, str]:
    """The content of each mission's forecasts file (the replay input that other missions change)."""
    folder = root / "out" / "tiny" / "forecasts"
    return {p.stem: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.glob("*.parquet"))}


def test_content_change_recomputes_that_mission_only(root):
    files = mission_files(root)
    target = sorted(files)[1]
    before = _forecast_digests(root)
    perturb_fix(next(p for p in sorted(files[target]) if p.suffix == ".log"))
    s = run([root / "desc.toml"], scheduler="sync")
    assert s.ok, s.render()
    r = ran(s)
    # another mission is replayed again only where its (fleet) forecasts changed: the changed
    # mission's dives are observations of the other glider's later dives
    moved = {m for m, d in _forecast_digests(root).items() if before.get(m) != d}
    assert r["ingest"] == [target] and set(r["replay"]) == {target} | moved and set(r["export"]) == {target} | moved
    assert r["aggregate"] == [DEPLOYMENT] and r["report"] == [DEPLOYMENT]
    assert all(set(ms) <= {target, DEPLOYMENT} | moved for ms in r.values()), r


def test_replay_parameter_recomputes_replay_and_later_only(root):
    with open(root / "desc.toml", "a") as fh:
        fh.write("[replay]\npitch_deg = 20.0\n")
    s = run([root / "desc.toml"], scheduler="sync")
    assert s.ok, s.render()
    r = ran(s)
    missions = sorted(mission_files(root))
    assert "ingest" not in r and "fetch" not in r and "aggregate" not in r
    assert sorted(r["replay"]) == missions and sorted(r["export"]) == missions and r["report"] == [DEPLOYMENT]
    assert (pq.read_table(root / "out" / "tiny" / "replay" / f"{missions[0]}.parquet")
            .column("pitch_used_deg").to_pylist()[0] == 20.0)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_scale_out_on_a_real_dask_cluster_equals_sync(base, fresh, tmp_path):
    root = fresh
    port = _free_port()
    dask = str(Path(sys.executable).with_name("dask"))
    # the workers import the pipeline under test (this checkout), whatever the environment's install points at
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1",
               PYTHONPATH=os.pathsep.join([str(ROOT)] + [p for p in [os.environ.get("PYTHONPATH")] if p]))
    procs = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)]
    try:
        for i in range(2):
            procs.append(subprocess.Popen([dask, "worker", f"tcp://127.0.0.1:{port}", "--nthreads", "1",
                                           "--no-dashboard", "--name", f"w{i}", "--local-directory", str(tmp_path)],
                                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env))
        from distributed import Client

        with Client(f"tcp://127.0.0.1:{port}", timeout="60s") as c:
            c.wait_for_workers(2, timeout=60)
        s = run([root / "desc.toml"], scheduler=f"tcp://127.0.0.1:{port}")
    finally:
        for p in reversed(procs):
            p.send_signal(signal.SIGTERM)
        for p in procs:
            p.wait(30)
    assert s.ok, s.render()
    assert sorted(ran(s)["replay"]) == sorted(mission_files(root))
    assert_same_tables(clean(base), root / "out" / "tiny")


def _locked(path: Path) -> bool:
    try:
        fd = os.open(path, os.O_RDWR)
    except FileNotFoundError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        return False
    except BlockingIOError:
        return True
    finally:
        os.close(fd)


def test_concurrent_runs_then_sigkill_mid_replay_resume_to_a_clean_result(base, fresh):
    """Run A holds the lock: B refuses (naming A), W queues (--wait). A is SIGKILLed in the middle
    of its replay stage: no half-written file is visible, the kernel frees the lock, W takes over,
    recomputes only what A had not finished, and the result equals the clean run."""
    root = fresh
    manifest = root / "out" / "tiny" / "manifest.json"
    first = _py("run", str(root / "desc.toml"), "--scheduler", "sync")
    deadline = time.monotonic() + 120
    while not _locked(root / "out" / "tiny" / ".lock") and time.monotonic() < deadline:
        time.sleep(0.01)
    refused = run([root / "desc.toml"], scheduler="sync")
    assert not refused.ok and "another run" in refused.deployments[0].error
    assert f"pid {first.pid}" in refused.deployments[0].error and "--wait" in refused.deployments[0].error
    waiter = _py("run", str(root / "desc.toml"), "--scheduler", "sync", "--wait", "600")
    while time.monotonic() < deadline and first.poll() is None:
        try:
            if any("replay" in e for e in read_json(manifest)["missions"].values()):
                break
        except (FileNotFoundError, ValueError, KeyError):
            pass
        time.sleep(0.005)
    first.kill()
    first.wait()
    assert first.returncode == -signal.SIGKILL, "the run finished before it could be killed mid-replay"
    done = {m: e["replay"] for m, e in read_json(manifest)["missions"].items() if "replay" in e}
    assert 1 <= len(done) < 4
    for p in (root / "out").rglob("*.parquet"):  # every file at a final path is complete
        pq.read_table(p)
    out, err = waiter.communicate(timeout=600)
    assert waiter.returncode == 0, out + err
    assert "waiting up to 600 s" in err
    after = read_json(manifest)["missions"]
    assert sorted(after) == sorted(mission_files(root))
    assert all(after[m]["replay"] == done[m] for m in done)  # what A finished was not redone
    assert_same_tables(clean(base), root / "out" / "tiny")
    s = run([root / "desc.toml"], scheduler="sync")
    assert s.ok and ran(s) == {}, s.render()


def test_bad_descriptor_and_bad_archive_do_not_stop_the_others(root, tmp_path, shared_data):
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "bad"\narchive = "archive"\nspeed = 3\n')
    # a real archive where one mission lacks its first (unfactored) file and no cache is given
    arch = tmp_path / "archive"
    arch.mkdir()
    src = shared_data / "slocum" / "gutils_mod" / "real" / "binary" / "modena-20160909T1758"
    for name in ("modena-2016-252-7-1.sbd", "modena-2016-252-7-2.sbd", "modena-2016-252-8-0.sbd"):
        shutil.copy(src / name, arch / name)
    (tmp_path / "real.toml").write_text(
        'name = "real"\narchive = "archive"\noutput = "out"\n[ocean]\nlocation = "synthetic"\n')
    s = run([bad, tmp_path / "real.toml", root / "desc.toml"], scheduler="sync")
    assert not s.ok
    by_name = {d.name: d for d in s.deployments}
    assert "key 'speed': unknown key" in by_name["bad"].error and str(bad) in by_name["bad"].error
    real = by_name["real"]
    assert not real.error and "modena-2016-252-7" in real.failed
    assert "430d9abc.cac" in real.failed["modena-2016-252-7"].lower()
    assert "modena-2016-252-8" not in real.failed and "modena-2016-252-8" in real.ran["ingest"]
    assert by_name["tiny"].ok
    cli = _py("run", str(bad))
    out, err = cli.communicate(timeout=120)
    assert cli.returncode == 1 and "unknown key" in out


def test_missions_filter_and_unknown_mission(root):
    target = sorted(mission_files(root))[0]
    shutil.rmtree(root / "out" / "tiny" / "replays")
    s = run([root / "desc.toml"], scheduler="sync", missions=[target])
    assert s.ok and ran(s)["export"] == [target], s.render()
    s = run([root / "desc.toml"], scheduler="sync", missions=["nope-2009-1-1"])
    assert not s.ok and "not in the archive" in s.deployments[0].error


def test_mission_removed_from_the_archive_is_pruned(root):
    # the same deployment described by its archive (a simulated one would regenerate the files)
    (root / "plain.toml").write_text(
        'name = "tiny"\narchive = "out/_generated/seed-7/tiny/archive"\noutput = "out"\n'
        '[ocean]\nname = "tiny-model"\nlocation = "glob"\npath = "out/_generated/seed-7/tiny/ocean/*.nc"\n')
    s = run([root / "plain.toml"], scheduler="sync")
    assert s.ok and ran(s) == {}, s.render()
    files = mission_files(root)
    target = sorted(files)[0]
    before = _forecast_digests(root)
    for p in files[target]:
        p.unlink()
    s = run([root / "plain.toml"], scheduler="sync")
    assert s.ok and s.deployments[0].missions == sorted(files)[1:], s.render()
    dep = root / "out" / "tiny"
    assert target not in read_json(dep / "manifest.json")["missions"]
    assert not (dep / "replay" / f"{target}.parquet").exists() and not (dep / "replays" / f"{target}.rrd").exists()
    assert not (dep / "segments" / f"{target}.parquet").exists()
    assert target not in set(pq.read_table(dep / "segments.parquet").column("mission").to_pylist())
    assert ran(s)["aggregate"] == [DEPLOYMENT]
    moved = {m for m, d in _forecast_digests(root).items() if before.get(m) != d}
    assert set(ran(s).get("replay", [])) == moved  # only where the fleet forecasts lost the mission's dives


def _log_span(path: Path) -> tuple[str, str]:
    stamps = [line[:23] for line in path.read_text().splitlines() if line[:4].isdigit()]
    return stamps[0], stamps[-1]


def test_two_deployments_at_once_on_a_local_cluster_equal_sync_and_keep_their_logs_apart(base, fresh):
    """``--deployments-at-once 2`` on a ``local`` cluster (the driver's threads share it): each
    deployment comes out as the ``sync`` reference, and each log file holds its own deployment."""
    root = fresh
    (root / "copy.toml").write_text(  # the same archive and ocean as another deployment
        'name = "tiny-copy"\narchive = "out/_generated/seed-7/tiny/archive"\noutput = "out"\n'
        '[ocean]\nname = "tiny-model"\nlocation = "glob"\npath = "out/_generated/seed-7/tiny/ocean/*.nc"\n')
    s = run([root / "desc.toml", root / "copy.toml"], scheduler="local", n_workers=2, deployments_at_once=2)
    assert s.ok, s.render()
    assert [d.name for d in s.deployments] == ["tiny", "tiny-copy"]
    assert_same_tables(clean(base), root / "out" / "tiny")
    tiny, copy = (root / "out" / n / "logs" / "run.log" for n in ("tiny", "tiny-copy"))
    (a0, a1), (b0, b1) = _log_span(tiny), _log_span(copy)
    assert a0 < b1 and b0 < a1, "the two deployments did not run at the same time"
    assert "tiny-copy" not in tiny.read_text()
    assert "tiny " not in copy.read_text() and "tiny:" not in copy.read_text()
    for t in ("replay", "tracks"):  # the copy's are the same but for the deployment's name
        for p in sorted((root / "out" / "tiny" / t).glob("*.parquet")):
            a, b = (pq.read_table(f).to_pandas().drop(columns="deployment", errors="ignore")
                    for f in (p, root / "out" / "tiny-copy" / t / p.name))
            pd.testing.assert_frame_equal(a, b, check_exact=False, rtol=1e-9, atol=0.0, obj=str(p))

"""What each stage of the driver reads, is parameterised by, calls and writes.

``run_task`` is what an executor runs (on a dask worker, a thread or in line): one stage of one
mission, calling the stage function of its area. It never raises; a failure comes back as a
:class:`TaskResult` with the reason. ``inputs`` / ``params`` / ``outputs`` feed the manifest.
"""

from __future__ import annotations

import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import dask
import pyarrow.parquet as pq

from pipeline.errors import PipelineError
from pipeline.ingest.files import DEPLOYMENT_KEY, UNASSIGNED, archive_root
from pipeline.io import read_json
from pipeline.layout import INGEST_PARTS
from pipeline.run.catalog import Deployment
from pipeline.schema import (AIMS, FORECASTS, NAVIGATION, REJECTS, REPLAY, SEGMENTS, SENSORS, SETTINGS, STEERING, SURFACINGS, TRACKS,
                             WAYPOINTS)

#: Stages per mission: ingest, fetch, replay, export, verify. Deployment-level stages run in the
#: driver: ``simulate`` first, ``ingest`` of the mission files (.ma/.mi -> waypoints, settings)
#: and of the files of no mission (``UNASSIGNED``) after the missions' ingest, then
#: ``aggregate`` and ``forecast`` (tidal / fleet forecasts, per mission file); ``report`` after export (its
#: pages link the replays); ``og1`` (the OG1 / IOOS DAC NetCDF per glider) after export.
DEPLOYMENT_TABLES = (SURFACINGS, SEGMENTS, REJECTS, SENSORS, WAYPOINTS, SETTINGS)


@dataclass(frozen=True)
class TaskResult:
    """Outcome of one stage of one mission (``error`` empty when it succeeded)."""

    stage: str
    mission: str
    seconds: float
    error: str = ""
    info: dict[str, Any] = field(default_factory=dict)
    #: the full traceback of an unexpected error (for the run's log file), else ''
    trace: str = ""

    @property
    def ok(self) -> bool:
        return not self.error


def _files(folder: Path, pattern: str = "*") -> list[Path]:
    return sorted(p for p in folder.rglob(pattern) if p.is_file() and not p.name.startswith("."))


def num_rows(path: Path) -> int:
    """Rows of a Parquet file from its footer (0 when missing)."""
    return pq.read_metadata(path).num_rows if path.is_file() else 0


def has_segments(dep: Deployment, mission: str) -> bool:
    return num_rows(dep.layout.part(SEGMENTS, mission)) > 0


def _call(stage: str, dep: Deployment, mission: str, sources: tuple[Path, ...]) -> dict[str, Any]:
    d = dep.deployment_dir
    if stage == "ingest":
        from pipeline.ingest import ingest

        res = ingest(list(sources), dep.name, dep.output_dir, cache_dirs=list(dep.cache_dirs), missions=[mission],
                     root=archive_root(dep.archive))
        if res.missing_caches:  # its files were not decoded: the mission is not complete
            raise res.missing_cache_error()
        return {"surfacings": res.n_surfacings, "segments": res.n_segments, "rejects": res.n_rejects}
    if stage == "fetch":
        from pipeline.ocean import fetch

        fetch(d, dep.ocean, dep.ocean_cache, missions=[mission], params=dep.replay)
        return {}
    if stage == "replay":
        from pipeline.replay import replay

        replay(d, dep.replay, missions=[mission])
        return {}
    if stage == "export":
        from pipeline.export import export

        export(d, missions=[mission])
        return {}
    if stage == "verify":
        from pipeline.export import verify

        paths = outputs("export", dep, mission)
        problems = verify(paths)
        if problems:
            raise PipelineError("; ".join(problems))
        return {"verified": [p.name for p in paths]}
    raise ValueError(f"unknown stage {stage!r}")


def describe(exc: Exception) -> str:
    """The reason a stage failed: a pipeline error's message; for anything else (a bug) also its
    type and where it was raised."""
    if isinstance(exc, PipelineError):
        return str(exc) or type(exc).__name__
    tb = traceback.extract_tb(exc.__traceback__)
    where = f" (at {Path(tb[-1].filename).name}:{tb[-1].lineno})" if tb else ""
    return f"{type(exc).__name__}: {exc}{where}"


def run_task(stage: str, dep: Deployment, mission: str, sources: tuple[Path, ...] = ()) -> TaskResult:
    """Run one stage of one mission; any exception becomes the result's ``error``."""
    t0 = time.perf_counter()
    try:
        # a stage's own dask work (xarray's lazy arrays) runs in this task's thread: no nested use
        # of the cluster, and no concurrent HDF5 calls in one process (HDF5 is not thread-safe)
        with dask.config.set(scheduler="synchronous"):
            info = _call(stage, dep, mission, sources)
        return TaskResult(stage, mission, time.perf_counter() - t0, info=info)
    except Exception as exc:  # a bug in a stage fails its mission, not the run
        return TaskResult(stage, mission, time.perf_counter() - t0, error=describe(exc), trace=traceback.format_exc())


def inputs(stage: str, dep: Deployment, mission: str | None, sources: tuple[Path, ...] = ()) -> list[Path]:
    """Files whose contents decide the stage's outputs."""
    lay = dep.layout
    if stage == "simulate":
        return [dep.simulate.scenario_path]
    if stage == "ingest":
        return list(sources)
    if stage == "aggregate":
        return [p for t in INGEST_PARTS if t not in (NAVIGATION, STEERING) for p in lay.parts(t)]
    if stage == "forecast":
        return [lay.table(SEGMENTS)]
    if stage == "fetch":
        files = [lay.part(SEGMENTS, mission)]
        if dep.ocean.location == "file":
            files.append(Path(dep.ocean.path))
        elif dep.ocean.location == "directory":
            files += sorted(Path(dep.ocean.path).glob("*.nc"))
        elif dep.ocean.location == "glob":
            files += sorted(Path(dep.ocean.path).parent.glob(Path(dep.ocean.path).name))
        return files
    if stage == "replay":
        return [lay.part(SEGMENTS, mission), lay.part(SURFACINGS, mission), lay.part(STEERING, mission),
                lay.table(SETTINGS), lay.ocean_record(mission), lay.forecasts(mission)]
    if stage == "report":  # the HTML pages also summarise the deployment tables and link the replays
        return (lay.parts(REPLAY) + lay.parts(TRACKS) + lay.parts(AIMS)
                + [lay.table(t) for t in (SURFACINGS, SEGMENTS, REJECTS)] + _files(lay.replays_dir))
    if stage == "og1":
        return [lay.table(SURFACINGS)] + lay.parts(NAVIGATION) + lay.parts(REPLAY)
    if stage == "export":  # it also reads the mission's rows of the deployment's surfacings table
        return outputs("replay", dep, mission) + [lay.part(SURFACINGS, mission)]
    if stage == "verify":
        return outputs("export", dep, mission)
    raise ValueError(f"unknown stage {stage!r}")


def params(stage: str, dep: Deployment) -> dict[str, Any]:
    """The parameters of a stage that are not files (the manifest records them)."""
    if stage == "simulate":
        return {"scenario": dep.simulate.scenario, "seed": dep.simulate.seed}
    if stage in ("ingest", "aggregate"):
        return {"deployment": dep.name, "cache_dirs": [str(c) for c in dep.cache_dirs]}
    if stage == "fetch":  # the subset holds the replay's flights (max_dive_s at speed_mps)
        return {"ocean": dep.ocean.to_dict(), "cache": str(dep.ocean_cache),
                "flights": {"max_dive_s": dep.replay.max_dive_s, "speed_mps": dep.replay.speed_mps}}
    if stage in ("replay", "forecast"):
        return {"replay": dep.replay.to_dict()}
    if stage == "report":  # the UKF figures, the method pairs of tables.csv
        return {"ukf": dep.replay.to_dict()["ukf"], "report": dep.report.to_dict()}
    return {}


def outputs(stage: str, dep: Deployment, mission: str | None) -> list[Path]:
    """Files the stage wrote (found at their contract paths)."""
    lay = dep.layout
    if stage == "simulate":
        return _files(dep.generated_dir / dep.simulate.scenario)
    if stage == "ingest":
        own = [lay.part(t, mission or UNASSIGNED) for t in INGEST_PARTS]
        shared = [lay.table(WAYPOINTS), lay.table(SETTINGS)] if mission is None else []
        return [p for p in shared + own if p.is_file()]
    if stage == "aggregate":
        return [lay.table(t) for t in DEPLOYMENT_TABLES if lay.table(t).is_file()]
    if stage == "forecast":
        return lay.parts(FORECASTS)
    if stage == "fetch":  # the record and the cached subset it points to
        record = lay.ocean_record(mission)
        if not record.is_file():
            return []
        cached = read_json(record).get("cache_file")
        return [record] + ([Path(cached)] if cached and Path(cached).is_file() else [])
    if stage == "replay":
        return [p for p in (lay.replay(mission), lay.tracks(mission), lay.aims(mission)) if p.is_file()]
    if stage == "report":
        return _files(lay.reports_dir)
    if stage == "og1":
        return _files(lay.netcdf_dir, "*.nc")
    if stage == "export":
        return [p for p in (lay.rrd(mission), lay.mcap(mission)) if p.is_file()]
    if stage == "verify":
        return []
    raise ValueError(f"unknown stage {stage!r}")


def run_deployment_stage(stage: str, dep: Deployment, sources: tuple[Path, ...] = ()) -> None:
    """Run a deployment-level stage in this process (raises on failure). ``ingest``: the mission
    files and the files of no mission (``sources``); it owns ``waypoints`` / ``settings`` and
    the ``UNASSIGNED`` partitions."""
    d = dep.deployment_dir
    if stage == "ingest":
        from pipeline.ingest import ingest

        res = ingest(list(sources), dep.name, dep.output_dir, cache_dirs=list(dep.cache_dirs), missions=[UNASSIGNED],
                     root=archive_root(dep.archive))
        if res.missing_caches:
            raise res.missing_cache_error()
    elif stage == "simulate":
        from pipeline.sim import load_scenario, simulate

        simulate(load_scenario(dep.simulate.scenario_path), dep.simulate.seed, dep.generated_dir)
    elif stage == "aggregate":
        from pipeline.ingest import aggregate

        aggregate(d)
    elif stage == "forecast":
        from pipeline.aiming.stage import forecast

        forecast(d, dep.replay)
    elif stage == "report":
        from pipeline.reports import report

        report(d, dep.replay.ukf, dep.report)
    elif stage == "og1":
        from pipeline.export import export_og1

        export_og1(d)
    else:
        raise ValueError(f"unknown deployment stage {stage!r}")

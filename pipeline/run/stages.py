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
from pipeline.ingest.files import DEPLOYMENT_KEY, UNASSIGNED
from pipeline.io import read_json
from pipeline.run.catalog import Deployment
from pipeline.schema import NAVIGATION, REJECTS, SEGMENTS, SENSORS, SETTINGS, STEERING, SURFACINGS, WAYPOINTS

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
    return num_rows(dep.deployment_dir / "missions" / mission / SEGMENTS.path) > 0


def _call(stage: str, dep: Deployment, mission: str, sources: tuple[Path, ...]) -> dict[str, Any]:
    d = dep.deployment_dir
    if stage == "ingest":
        from pipeline.ingest import ingest

        res = ingest(list(sources), dep.name, dep.output_dir, cache_dirs=list(dep.cache_dirs), missions=[mission])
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
    d = dep.deployment_dir
    m = d / "missions" / (mission or "")
    if stage == "simulate":
        return [dep.simulate.scenario_path]
    if stage == "ingest":
        return list(sources)
    if stage == "aggregate":
        return _files(d / "missions", "*.parquet")
    if stage == "forecast":
        return [d / SEGMENTS.path]
    if stage == "fetch":
        files = [m / SEGMENTS.path]
        if dep.ocean.location == "file":
            files.append(Path(dep.ocean.path))
        elif dep.ocean.location == "directory":
            files += sorted(Path(dep.ocean.path).glob("*.nc"))
        elif dep.ocean.location == "glob":
            files += sorted(Path(dep.ocean.path).parent.glob(Path(dep.ocean.path).name))
        return files
    if stage == "replay":
        return [m / SEGMENTS.path, m / SURFACINGS.path, m / STEERING.path, d / SETTINGS.path,
                d / "ocean" / f"{mission}.json", d / "forecasts" / f"{mission}.parquet"]
    if stage == "report":  # the HTML pages also summarise the deployment tables and link the replays
        return (_files(d / "replay", "*.parquet") + _files(d / "aims", "*.parquet")
                + [d / t.path for t in (SURFACINGS, SEGMENTS, REJECTS)] + _files(d / "replays"))
    if stage == "og1":
        return [d / SURFACINGS.path] + _files(d / "missions", NAVIGATION.path) + _files(d / "replay", "*.parquet")
    if stage == "export":  # it also reads the mission's rows of the deployment's surfacings table
        return outputs("replay", dep, mission) + [m / SURFACINGS.path]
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
    if stage == "report":  # the UKF figures
        return {"ukf": dep.replay.to_dict()["ukf"]}
    return {}


def outputs(stage: str, dep: Deployment, mission: str | None) -> list[Path]:
    """Files the stage wrote (found at their contract paths)."""
    d = dep.deployment_dir
    if stage == "simulate":
        return _files(dep.generated_dir / dep.simulate.scenario)
    if stage == "ingest" and mission is None:
        return [p for p in (d / WAYPOINTS.path, d / SETTINGS.path) if p.is_file()] + _files(d / "missions" / UNASSIGNED)
    if stage == "ingest":
        return _files(d / "missions" / mission)
    if stage == "aggregate":
        return [d / t.path for t in DEPLOYMENT_TABLES if (d / t.path).is_file()]
    if stage == "forecast":
        return _files(d / "forecasts", "*.parquet")
    if stage == "fetch":  # the record and the cached subset it points to
        record = d / "ocean" / f"{mission}.json"
        if not record.is_file():
            return []
        cached = read_json(record).get("cache_file")
        return [record] + ([Path(cached)] if cached and Path(cached).is_file() else [])
    if stage == "replay":
        return [p for p in (d / "replay" / f"{mission}.parquet", d / "replay" / f"{mission}.tracks.parquet",
                            d / "aims" / f"{mission}.parquet") if p.is_file()]
    if stage == "report":
        return _files(d / "reports")
    if stage == "og1":
        return _files(d / "netcdf", "*.nc")
    if stage == "export":
        return [p for p in (d / "replays" / f"{mission}.rrd", d / "replays" / f"{mission}.mcap") if p.is_file()]
    if stage == "verify":
        return []
    raise ValueError(f"unknown stage {stage!r}")


def run_deployment_stage(stage: str, dep: Deployment, sources: tuple[Path, ...] = ()) -> None:
    """Run a deployment-level stage in this process (raises on failure). ``ingest``: the mission
    files and the files of no mission (``sources``); it owns ``waypoints`` / ``settings`` and
    ``missions/_unassigned/``."""
    d = dep.deployment_dir
    if stage == "ingest":
        from pipeline.ingest import ingest

        res = ingest(list(sources), dep.name, dep.output_dir, cache_dirs=list(dep.cache_dirs), missions=[UNASSIGNED])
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

        report(d, dep.replay.ukf)
    elif stage == "og1":
        from pipeline.export import export_og1

        export_og1(d)
    else:
        raise ValueError(f"unknown deployment stage {stage!r}")

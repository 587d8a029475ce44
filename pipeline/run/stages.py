"""The built-in stages, each declared once in the stage registry (:mod:`pipeline.run.registry`).

Each stage's ``run`` adapts its area's public function (``pipeline.ingest.ingest``,
``pipeline.replay.replay``, ...: their signatures stay those of the CLI and the tests) to the
one stage signature ``run(ctx) -> StageResult``, importing the area inside the function: those
imports are what the stage's code version is derived from. ``run_task`` is what an executor
runs (on a dask worker, a thread or in line): one stage of one mission. It never raises; a
failure comes back as a :class:`TaskResult` with the reason.

Order (the topological order of ``after``): simulate (when the descriptor generates its archive)
-> ingest (per mission, then the mission files .ma/.mi and the files of no mission) -> aggregate
-> forecast (tidal / fleet forecasts) -> fetch -> replay (per mission) -> export -> report (its
pages link the replays) -> verify -> og1 (the OG1 / IOOS DAC NetCDF per glider).
"""

from __future__ import annotations

import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pipeline.errors import ExportError, PipelineError
from pipeline.io import read_json
from pipeline.layout import INGEST_PARTS, UNASSIGNED, files_under
from pipeline.run.registry import Stage, StageContext, StageResult, register
from pipeline.schema import (AIMS, FORECASTS, NAVIGATION, REJECTS, REPLAY, SEGMENTS, SENSORS, SETTINGS, STEERING,
                             SURFACINGS, TRACKS, WAYPOINTS)

#: the deployment-level tables aggregate writes
DEPLOYMENT_TABLES = (SURFACINGS, SEGMENTS, REJECTS, SENSORS, WAYPOINTS, SETTINGS)


@dataclass(frozen=True)
class TaskResult:
    """Outcome of one stage of one mission (``error`` empty when it succeeded)."""

    stage: str
    mission: str
    seconds: float
    error: str = ""
    info: dict[str, Any] = field(default_factory=dict)
    #: the files the run says it wrote (:attr:`StageResult.outputs`)
    outputs: tuple[Path, ...] = ()
    #: the full traceback of an unexpected error (for the run's log file), else ''
    trace: str = ""

    @property
    def ok(self) -> bool:
        return not self.error


def num_rows(path: Path) -> int:
    """Rows of a Parquet file from its footer (0 when missing)."""
    import pyarrow.parquet as pq

    return pq.read_metadata(path).num_rows if path.is_file() else 0


def describe(exc: Exception) -> str:
    """The reason a stage failed: a pipeline error's message; for anything else (a bug) also its
    type and where it was raised."""
    if isinstance(exc, PipelineError):
        return str(exc) or type(exc).__name__
    tb = traceback.extract_tb(exc.__traceback__)
    where = f" (at {Path(tb[-1].filename).name}:{tb[-1].lineno})" if tb else ""
    return f"{type(exc).__name__}: {exc}{where}"


def run_task(stage: Stage, ctx: StageContext) -> TaskResult:
    """Run one stage of one mission; any exception becomes the result's ``error``."""
    import dask

    t0 = time.perf_counter()
    try:
        # a stage's own dask work (xarray's lazy arrays) runs in this task's thread: no nested use
        # of the cluster, and no concurrent HDF5 calls in one process (HDF5 is not thread-safe)
        with dask.config.set(scheduler="synchronous"):
            res = stage.run(ctx)
        return TaskResult(stage.name, ctx.mission or "", time.perf_counter() - t0, info=dict(res.counts),
                          outputs=tuple(res.outputs))
    except Exception as exc:  # a bug in a stage fails its mission, not the run
        return TaskResult(stage.name, ctx.mission or "", time.perf_counter() - t0, error=describe(exc),
                          trace=traceback.format_exc())


def _existing(paths: list[Path]) -> list[Path]:
    return [p for p in paths if p.is_file()]


# -- simulate ---------------------------------------------------------------------------------
def _simulate(ctx: StageContext) -> StageResult:
    from pipeline.sim import load_scenario, simulate

    simulate(load_scenario(ctx.dep.simulate.scenario_path), ctx.dep.simulate.seed, ctx.dep.generated_dir)
    return StageResult(tuple(_simulated(ctx)))


def _simulated(ctx: StageContext) -> list[Path]:
    return files_under(ctx.dep.generated_dir / ctx.dep.simulate.scenario)


register(Stage(
    "simulate", "deployment", _simulate, summary="generate the descriptor's archive and ocean (scenario, seed)",
    inputs=lambda ctx: [ctx.dep.simulate.scenario_path], outputs=_simulated,
    params=lambda ctx: {"scenario": ctx.dep.simulate.scenario, "seed": ctx.dep.simulate.seed},
    applies=lambda ctx: ctx.dep.simulate is not None, required=True, check_content=False))


# -- ingest -----------------------------------------------------------------------------------
def _ingest(ctx: StageContext) -> StageResult:
    """A mission's files, or (``mission`` None) the mission files and the files of no mission,
    which own ``waypoints`` / ``settings`` and the ``UNASSIGNED`` partitions."""
    from pipeline.ingest import ingest
    from pipeline.ingest.files import archive_root

    dep = ctx.dep
    res = ingest(list(ctx.sources), dep.name, dep.output_dir, cache_dirs=list(dep.cache_dirs),
                 missions=[ctx.mission or UNASSIGNED], root=archive_root(dep.archive), aggregate_tables=False)
    if res.missing_caches:  # its files were not decoded: the mission is not complete
        raise res.missing_cache_error()
    return StageResult(tuple(_ingested(ctx)),
                       {"surfacings": res.n_surfacings, "segments": res.n_segments, "rejects": res.n_rejects})


def _ingested(ctx: StageContext) -> list[Path]:
    lay = ctx.layout
    own = [lay.part(t, ctx.mission or UNASSIGNED) for t in INGEST_PARTS]
    shared = [lay.table(WAYPOINTS), lay.table(SETTINGS)] if ctx.mission is None else []
    return _existing(shared + own)


def _ingest_params(ctx: StageContext) -> dict[str, Any]:
    return {"deployment": ctx.dep.name, "cache_dirs": [str(c) for c in ctx.dep.cache_dirs]}


register(Stage(
    "ingest", "mission", _ingest, after=("simulate",), shared=True,
    summary="Slocum binaries, Dockserver logs and mission files -> per-mission tables",
    inputs=lambda ctx: list(ctx.sources), outputs=_ingested, params=_ingest_params))


# -- aggregate, forecast ----------------------------------------------------------------------
def _aggregate(ctx: StageContext) -> StageResult:
    from pipeline.ingest import aggregate

    aggregate(ctx.dep.deployment_dir)
    return StageResult(tuple(_aggregated(ctx)))


def _aggregated(ctx: StageContext) -> list[Path]:
    return _existing([ctx.layout.table(t) for t in DEPLOYMENT_TABLES])


register(Stage(
    "aggregate", "deployment", _aggregate, after=("ingest",), required=True,
    summary="the deployment tables from the mission partitions",
    inputs=lambda ctx: [p for t in INGEST_PARTS if t not in (NAVIGATION, STEERING) for p in ctx.layout.parts(t)],
    outputs=_aggregated, params=_ingest_params))


def _replay_params(ctx: StageContext) -> dict[str, Any]:
    return {"replay": ctx.dep.replay.to_dict()}


def _forecast(ctx: StageContext) -> StageResult:
    from pipeline.aiming.stage import forecast

    forecast(ctx.dep.deployment_dir, ctx.dep.replay)
    return StageResult(tuple(ctx.layout.parts(FORECASTS)))


register(Stage(
    "forecast", "deployment", _forecast, after=("aggregate",),
    summary="causal tidal / fleet current forecasts per segment (a failure: replay aims without them)",
    inputs=lambda ctx: [ctx.layout.table(SEGMENTS)], outputs=lambda ctx: ctx.layout.parts(FORECASTS),
    params=_replay_params))


# -- fetch, replay ----------------------------------------------------------------------------
def has_segments(ctx: StageContext) -> bool:
    """True when ingest wrote segments for the mission (else fetch, replay and export skip it)."""
    return num_rows(ctx.layout.part(SEGMENTS, ctx.mission)) > 0


def _fetch(ctx: StageContext) -> StageResult:
    from pipeline.ocean import fetch

    fetch(ctx.dep.deployment_dir, ctx.dep.ocean, ctx.dep.ocean_cache, missions=[ctx.mission], params=ctx.dep.replay)
    return StageResult(tuple(_fetched(ctx)))


def _fetch_inputs(ctx: StageContext) -> list[Path]:
    spec = ctx.dep.ocean
    files = [ctx.layout.part(SEGMENTS, ctx.mission)]
    if spec.location == "file":
        files.append(Path(spec.path))
    elif spec.location == "directory":
        files += sorted(Path(spec.path).glob("*.nc"))
    elif spec.location == "glob":
        files += sorted(Path(spec.path).parent.glob(Path(spec.path).name))
    return files


def _fetched(ctx: StageContext) -> list[Path]:
    """The record and the cached subset it points to."""
    record = ctx.layout.ocean_record(ctx.mission)
    if not record.is_file():
        return []
    cached = read_json(record).get("cache_file")
    return [record] + ([Path(cached)] if cached and Path(cached).is_file() else [])


register(Stage(
    "fetch", "mission", _fetch, after=("aggregate",), applies=has_segments,
    summary="the ocean model's subset around the mission (cached, sealed)",
    inputs=_fetch_inputs, outputs=_fetched,
    # the subset holds the replay's flights (max_dive_s at speed_mps)
    params=lambda ctx: {"ocean": ctx.dep.ocean.to_dict(), "cache": str(ctx.dep.ocean_cache),
                        "flights": {"max_dive_s": ctx.dep.replay.max_dive_s, "speed_mps": ctx.dep.replay.speed_mps}}))


def _replay(ctx: StageContext) -> StageResult:
    from pipeline.replay import replay

    replay(ctx.dep.deployment_dir, ctx.dep.replay, missions=[ctx.mission], ukf_cache=ctx.dep.ukf_cache)
    return StageResult(tuple(_replayed(ctx)))


def _replayed(ctx: StageContext) -> list[Path]:
    return _existing([ctx.layout.part(t, ctx.mission) for t in (REPLAY, TRACKS, AIMS)])


register(Stage(
    "replay", "mission", _replay, after=("fetch", "forecast"),
    summary="both paper aims, every aiming method, the heading controller and the UKF per segment",
    inputs=lambda ctx: [ctx.layout.part(SEGMENTS, ctx.mission), ctx.layout.part(SURFACINGS, ctx.mission),
                        ctx.layout.part(STEERING, ctx.mission), ctx.layout.table(SETTINGS),
                        ctx.layout.ocean_record(ctx.mission), ctx.layout.forecasts(ctx.mission)],
    outputs=_replayed, params=_replay_params))


# -- export, report ----------------------------------------------------------------------------
def _export(ctx: StageContext) -> StageResult:
    from pipeline.export.stage import export

    return StageResult(tuple(export(ctx.dep.deployment_dir, missions=[ctx.mission])))


def _exported(ctx: StageContext) -> list[Path]:
    from pipeline.export.formats import formats

    return _existing([ctx.layout.export_file(ctx.mission, f.suffix) for f in formats("mission")])


def _export_writers() -> list[str]:
    from pipeline.export.formats import writer_modules

    return writer_modules()


register(Stage(
    "export", "mission", _export, after=("replay",), code=_export_writers,
    summary="one file per export format (Rerun .rrd, MCAP, ...) per mission",
    # it also reads the mission's rows of the deployment's surfacings table
    inputs=lambda ctx: _replayed(ctx) + [ctx.layout.part(SURFACINGS, ctx.mission)], outputs=_exported))


def _has_replays(ctx: StageContext) -> bool:
    return bool(ctx.layout.parts(REPLAY))


def _report(ctx: StageContext) -> StageResult:
    from pipeline.reports import report

    report(ctx.dep.deployment_dir, ctx.dep.replay.ukf, ctx.dep.report, fan_out=ctx.fan_out)
    return StageResult(tuple(files_under(ctx.layout.reports_dir)))


register(Stage(
    "report", "deployment", _report, after=("export",), applies=_has_replays,
    summary="Tables 1-3, figures and the HTML pages (they link the replays)",
    # the HTML pages also summarise the deployment tables and link the replays
    inputs=lambda ctx: (ctx.layout.parts(REPLAY) + ctx.layout.parts(TRACKS) + ctx.layout.parts(AIMS)
                        + [ctx.layout.table(t) for t in (SURFACINGS, SEGMENTS, REJECTS)]
                        + files_under(ctx.layout.replays_dir)),
    outputs=lambda ctx: files_under(ctx.layout.reports_dir),
    # the UKF figures, the method pairs of tables.csv
    params=lambda ctx: {"ukf": ctx.dep.replay.to_dict()["ukf"], "report": ctx.dep.report.to_dict()}))


# -- verify, og1 ------------------------------------------------------------------------------
def _verify(ctx: StageContext) -> StageResult:
    from pipeline.export.verify import verify

    paths = _exported(ctx)
    problems = verify(paths)
    if problems:
        raise ExportError("; ".join(problems))
    return StageResult(counts={"verified": [p.name for p in paths]})


def _export_verifiers() -> list[str]:
    from pipeline.export.formats import verifier_modules

    return verifier_modules()


register(Stage(
    "verify", "mission", _verify, after=("export",), code=_export_verifiers, tools=("rerun-sdk", "mcap"),
    summary="each export file checked by its format's verifier (rerun rrd verify, rerun mcap check --full)",
    inputs=_exported, outputs=lambda ctx: []))


def _og1(ctx: StageContext) -> StageResult:
    from pipeline.export.og1 import export_og1

    return StageResult(tuple(export_og1(ctx.dep.deployment_dir)))


register(Stage(
    "og1", "deployment", _og1, after=("replay",), applies=_has_replays,
    summary="OG1 1.0 / IOOS DAC NetCDF per glider",
    inputs=lambda ctx: [ctx.layout.table(SURFACINGS)] + ctx.layout.parts(NAVIGATION) + ctx.layout.parts(REPLAY),
    outputs=lambda ctx: files_under(ctx.layout.netcdf_dir, "*.nc")))

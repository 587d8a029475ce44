"""``simulate()``: a scenario flown by its virtual gliders, written as a deployment archive."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pipeline.config import UkfNoise
from pipeline.log import get_logger
from pipeline.sim import fields
from pipeline.sim.archive import write_archive, write_truth
from pipeline.sim.glider import fly_missions, runs_of
from pipeline.sim.scenario import Scenario

log = get_logger(__name__)

#: the model hindcast covers the deployment from this long before its first start to after its end
_OCEAN_MARGIN = np.timedelta64(2, "h")


@dataclass(frozen=True)
class SimResult:
    """What :func:`simulate` wrote under ``out_dir/<scenario>/``."""

    scenario: str
    seed: int
    root: Path
    archive_dir: Path
    logs: list[Path] = field(default_factory=list)
    mission_files: list[Path] = field(default_factory=list)
    ocean_files: list[Path] = field(default_factory=list)
    truth_path: Path | None = None
    n_surfacings: int = 0
    n_segments: int = 0


def simulate(scenario: Scenario, seed: int, out_dir: Path, *, noise: UkfNoise = UkfNoise(),
             write_ocean: bool = True) -> SimResult:
    """Fly every mission of ``scenario`` and write its archive.

    Parameters
    ----------
    scenario : Scenario
        From :func:`pipeline.sim.load_scenario`.
    seed : int
        Seed of the GPS and dead-reckoning noise (the model and its error field are seeded by the
        scenario's own ``seed``); the same seed gives the same bytes.
    out_dir : Path
        Writes ``out_dir/<scenario>/archive/<glider>/*.log``, ``archive/missions/*.ma, *.mi``,
        ``ocean/<scenario>_his_<YYYYMMDDTHH>.nc`` (native ROMS, synthetic, one continuous hindcast
        over the deployment) and ``truth.parquet``.
    noise : UkfNoise
        Dead-reckoning noise model.
    write_ocean : bool
        Write the model hindcast NetCDF files (False: archive and truth only).

    Returns
    -------
    SimResult
    """
    root = Path(out_dir) / scenario.name
    model = fields.model_field(scenario)
    truth_field = fields.truth_field(scenario, model)
    runs = runs_of(scenario)
    truth = fly_missions(runs, truth_field, model, seed, noise, model_error_mps=scenario.model_error.rms_mps)
    archive = root / "archive"
    paths = write_archive(truth, runs, scenario, seed, archive)
    truth_path = write_truth(truth, root / "truth.parquet")
    ocean_files: list[Path] = []
    if write_ocean:
        # one continuous hindcast over the deployment, as a model archive is
        t0 = truth["arrive_time_utc"].min().to_datetime64().astype("datetime64[ns]") - _OCEAN_MARGIN
        t1 = truth["dive_time_utc"].max().to_datetime64().astype("datetime64[ns]") + _OCEAN_MARGIN
        ocean_files = fields.write_hindcast(scenario, model, t0, t1, root / "ocean")
    logs = [p for p in paths if p.suffix == ".log"]
    n_seg = int((truth["surfacing_id"] > 0).sum())
    log.info("simulated %s (seed %d): %d surfacings, %d segments, %d logs, %d ocean files under %s",
             scenario.name, seed, len(truth), n_seg, len(logs), len(ocean_files), root)
    return SimResult(scenario.name, seed, root, archive, logs, [p for p in paths if p.suffix != ".log"],
                     ocean_files, truth_path, len(truth), n_seg)

"""Where every output of one deployment lives: ``DIR/<deployment>/...`` (one place for each path).

Every folder of Parquet files holds one table, so ``pandas.read_parquet(folder)``,
``pyarrow.dataset.dataset(folder)``, DuckDB ``read_parquet('folder/**/*.parquet')`` and polars
``scan_parquet`` each read it in one call::

    DIR/<dep>/
      surfacings.parquet segments.parquet rejects.parquet sensors.parquet   deployment tables (all missions)
      waypoints.parquet settings.parquet                                    from the mission files
      surfacings/<mission>.parquet  segments/  rejects/  sensors/  navigation/  steering/   per-mission partitions
      forecasts/<mission>.parquet                                           tidal / fleet forecasts (FORECASTS)
      replay/<mission>.parquet                                              one row per segment (REPLAY)
      tracks/<mission>.parquet                                              flown samples (TRACKS)
      aims/<mission>.parquet                                                one row per segment and method (AIMS)
      ocean/<mission>.json                                                  what fetch took, from where
      replays/<mission>.rrd, <mission>.mcap, foxglove_layout.json
      reports/tables.{csv,md,tex}, reports/figures/*.png, reports/index.html, reports/missions/<mission>.html
      <stage>/<mission><suffix>                                             a stage registered from outside the package
      netcdf/<glider>_<start>_R.nc, <glider>_depth_averaged_current.nc
      logs/run.log                                                          what a run did
      manifest.json  .hashcache.json  .lock

Partitions are plain ``<mission>.parquet`` files rather than Hive ``mission=<id>/`` folders: each
file already holds its ``mission`` column, and pyarrow (so pandas) refuses to merge that string
column with the dictionary-typed partition column of the same name. File names never start
with ``_`` or ``.``, which pyarrow skips and DuckDB's glob does not.
"""

from __future__ import annotations

import logging
import shutil
from collections.abc import Collection
from dataclasses import dataclass
from pathlib import Path

from pipeline.errors import PipelineError
from pipeline.schema import (AIMS, FORECASTS, NAVIGATION, REJECTS, REPLAY, SEGMENTS, SENSORS, STEERING, SURFACINGS,
                             TRACKS, Table)

log = logging.getLogger(__name__)

#: the partition of records that belong to no mission (unreadable files, mission-file rejects); no
#: leading "_": pyarrow would skip its files and DuckDB would not
UNASSIGNED = "unassigned"
#: tables written per mission by ingest (each its own folder)
INGEST_PARTS: tuple[Table, ...] = (SURFACINGS, SEGMENTS, REJECTS, SENSORS, NAVIGATION, STEERING)
#: every per-mission table, each in ``DIR/<dep>/<table.name>/<mission>.parquet``
PARTITIONED: tuple[Table, ...] = INGEST_PARTS + (FORECASTS, REPLAY, TRACKS, AIMS)
#: the folder name of the export files (readers that take an output root find them by it)
REPLAYS_DIR = "replays"


#: the report's tables, one file per format: ``reports/tables.<format>``
REPORT_TABLE_FORMATS = ("csv", "md", "tex")


def figure_file(folder: Path, stem: str) -> Path:
    """A figure ``<stem>.png`` in ``folder`` (the writers take a folder: ``reports/figures/``)."""
    return Path(folder) / f"{stem}.png"


def report_table_file(folder: Path, fmt: str) -> Path:
    """The report's tables in one of :data:`REPORT_TABLE_FORMATS`: ``tables.<fmt>`` in ``folder``."""
    return Path(folder) / f"tables.{fmt}"


def og1_file(folder: Path, glider: str, start: str = "*") -> Path:
    """A glider's OG1 trajectory ``<glider>_<start>_R.nc`` in ``folder`` (``start`` ``*``: the glob
    of every one of its files)."""
    return Path(folder) / f"{glider}_{start}_R.nc"


def dac_current_file(folder: Path, glider: str) -> Path:
    """A glider's IOOS DAC depth-averaged current ``<glider>_depth_averaged_current.nc`` in ``folder``."""
    return Path(folder) / f"{glider}_depth_averaged_current.nc"


def ocean_cache_dir(output_root: Path) -> Path:
    """The ocean cache of an output root, shared by its deployments: ``<output>/_cache/ocean``."""
    return Path(output_root) / "_cache" / "ocean"


def ukf_cache_dir(output_root: Path) -> Path:
    """The UKF depth-node store of an output root, shared by its deployments (their numbers are
    the filter's, whichever deployment first ran them): ``<output>/_cache/ukf``."""
    return Path(output_root) / "_cache" / "ukf"


def ukf_node_file(folder: Path, key_digest: str) -> Path:
    """One depth node in a code version's folder of the UKF node store (:func:`ukf_cache_dir`,
    :mod:`pipeline.replay.ukf.store`): ``<key digest>.npz``."""
    return Path(folder) / f"{key_digest}.npz"


def files_under(folder: Path, pattern: str = "*") -> list[Path]:
    """Every file matching ``pattern`` under ``folder``, recursively (hidden ones left out), sorted."""
    return sorted(p for p in Path(folder).rglob(pattern) if p.is_file() and not p.name.startswith("."))


@dataclass(frozen=True)
class DeploymentLayout:
    """The paths of one deployment's outputs under ``root`` (= ``DIR/<deployment>``)."""

    root: Path

    def __post_init__(self) -> None:
        object.__setattr__(self, "root", Path(self.root))

    @property
    def name(self) -> str:
        return self.root.name

    def is_deployment(self) -> bool:
        """True when ``root`` holds a deployment's outputs (a manifest or the segments table)."""
        return self.manifest.is_file() or self.table(SEGMENTS).is_file()

    # -- Parquet tables -------------------------------------------------------------------------
    def table(self, table: Table) -> Path:
        """The deployment-level file of ``table`` (all missions): ``<table>.parquet``."""
        return self.root / f"{table.name}.parquet"

    def part_dir(self, table: Table) -> Path:
        """The folder of ``table``'s per-mission partitions (one schema)."""
        return self.root / table.name

    def part(self, table: Table, mission: str) -> Path:
        """One mission's partition of ``table``: ``<table>/<mission>.parquet``."""
        return self.part_dir(table) / f"{mission}.parquet"

    def parts(self, table: Table) -> list[Path]:
        """Every partition file of ``table``, sorted by mission."""
        folder = self.part_dir(table)
        return sorted(p for p in folder.glob("*.parquet") if not p.name.startswith((".", "_"))) if folder.is_dir() else []

    def missions(self, table: Table) -> list[str]:
        """The missions that have a partition of ``table`` (sorted)."""
        return [p.stem for p in self.parts(table)]

    def ingested_missions(self) -> list[str]:
        """The missions ingest wrote segments for (``UNASSIGNED`` left out)."""
        return [m for m in self.missions(SEGMENTS) if m != UNASSIGNED]

    def select_missions(self, table: Table, missions: Collection[str] | None, *,
                        error: type[PipelineError], hint: str) -> list[str]:
        """The missions of ``missions`` (None: every mission) that have a partition of ``table``.

        Raises
        ------
        error
            No partition at all, or a requested mission without one: the message names the folder,
            the missions lacking and those there are, and ends with ``hint`` (the stage to run).
        """
        available = [m for m in self.missions(table) if m != UNASSIGNED]
        folder = self.part_dir(table)
        if not available:
            raise error(f"{folder}: no <mission>.parquet {table.name} tables; {hint}")
        if missions is None:
            return available
        chosen = list(dict.fromkeys(missions))
        lacking = [m for m in chosen if m not in available]
        if lacking:
            raise error(f"{folder}: no {table.name} tables for missions {lacking} "
                        f"(available: {', '.join(available)}); {hint}")
        return chosen

    def replay(self, mission: str) -> Path:
        return self.part(REPLAY, mission)

    def tracks(self, mission: str) -> Path:
        return self.part(TRACKS, mission)

    def aims(self, mission: str) -> Path:
        return self.part(AIMS, mission)

    def forecasts(self, mission: str) -> Path:
        return self.part(FORECASTS, mission)

    def dataset_dirs(self) -> list[Path]:
        """Every per-table folder that exists (for readers that take a folder)."""
        return [self.part_dir(t) for t in PARTITIONED if self.part_dir(t).is_dir()]

    # -- everything else ------------------------------------------------------------------------
    def ocean_record(self, mission: str) -> Path:
        """What fetch took for ``mission``, from where, with its coverage (JSON)."""
        return self.root / "ocean" / f"{mission}.json"

    def stage_file(self, stage: str, mission: str, suffix: str) -> Path:
        """One mission's file of a stage registered from outside the package (one folder per
        stage, named after it): ``<stage>/<mission><suffix>``."""
        return self.root / stage / f"{mission}{suffix}"

    @property
    def replays_dir(self) -> Path:
        return self.root / REPLAYS_DIR

    def export_file(self, mission: str, suffix: str) -> Path:
        """One mission's file of an export format (``pipeline.export.formats``): ``replays/<mission><suffix>``."""
        return self.replays_dir / f"{mission}{suffix}"

    @property
    def foxglove_layout(self) -> Path:
        """The Foxglove layout of the MCAP files."""
        return self.replays_dir / "foxglove_layout.json"

    @property
    def reports_dir(self) -> Path:
        return self.root / "reports"

    @property
    def figures_dir(self) -> Path:
        return self.reports_dir / "figures"

    def figure(self, stem: str) -> Path:
        return figure_file(self.figures_dir, stem)

    def report_table(self, fmt: str) -> Path:
        return report_table_file(self.reports_dir, fmt)

    @property
    def report_index(self) -> Path:
        """The report's first page."""
        return self.reports_dir / "index.html"

    @property
    def mission_pages_dir(self) -> Path:
        return self.reports_dir / "missions"

    def mission_page(self, mission: str) -> Path:
        return self.mission_pages_dir / f"{mission}.html"

    def mission_pages(self) -> list[Path]:
        """Every mission page there is (a mission that left the deployment included)."""
        return sorted(self.mission_pages_dir.glob("*.html"))

    @property
    def netcdf_dir(self) -> Path:
        return self.root / "netcdf"

    @property
    def run_log(self) -> Path:
        return self.root / "logs" / "run.log"

    @property
    def manifest(self) -> Path:
        return self.root / "manifest.json"

    @property
    def hash_cache(self) -> Path:
        return self.root / ".hashcache.json"

    @property
    def lock(self) -> Path:
        return self.root / ".lock"

    def remove_legacy(self) -> list[Path]:
        """Delete what versions before the one-table-per-folder layout wrote (``missions/<m>/``,
        ``replay/<m>.tracks.parquet``): left there, ``replay/`` would mix two schemas. Returns
        what was removed."""
        gone = sorted(self.part_dir(REPLAY).glob("*.tracks.parquet")) if self.part_dir(REPLAY).is_dir() else []
        for p in gone:
            p.unlink()
        if (old := self.root / "missions").is_dir():
            shutil.rmtree(old)
            gone.append(old)
        if gone:
            log.info("%s: removed %d outputs of the former layout (missions/, replay/*.tracks.parquet)",
                     self.name, len(gone))
        return gone


__all__ = ["DeploymentLayout", "INGEST_PARTS", "PARTITIONED", "REPLAYS_DIR", "REPORT_TABLE_FORMATS", "UNASSIGNED",
           "dac_current_file", "figure_file", "files_under", "ocean_cache_dir", "og1_file", "report_table_file",
           "ukf_cache_dir", "ukf_node_file"]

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
      reports/tables.{csv,md,tex}, reports/figures/*.png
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
from dataclasses import dataclass
from pathlib import Path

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


@dataclass(frozen=True)
class DeploymentLayout:
    """The paths of one deployment's outputs under ``root`` (= ``DIR/<deployment>``)."""

    root: Path

    def __post_init__(self) -> None:
        object.__setattr__(self, "root", Path(self.root))

    @property
    def name(self) -> str:
        return self.root.name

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

    @property
    def replays_dir(self) -> Path:
        return self.root / "replays"

    def rrd(self, mission: str) -> Path:
        return self.replays_dir / f"{mission}.rrd"

    def mcap(self, mission: str) -> Path:
        return self.replays_dir / f"{mission}.mcap"

    @property
    def reports_dir(self) -> Path:
        return self.root / "reports"

    @property
    def figures_dir(self) -> Path:
        return self.reports_dir / "figures"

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


__all__ = ["DeploymentLayout", "INGEST_PARTS", "PARTITIONED", "UNASSIGNED"]

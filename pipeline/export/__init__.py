"""Replay export: a Rerun recording (``.rrd``) and an MCAP file (``.mcap``, Foxglove) per mission,
written from ``replay/<mission>.parquet`` + ``.tracks.parquet`` and ``surfacings.parquet``;
``verify`` checks them with the Rerun CLI, ``view`` opens or screenshots a recording.
Entity paths and topics: ``docs/entities.md``."""

from pipeline.export.stage import export, export_mission
from pipeline.export.verify import replay_files, verify

__all__ = ["export", "export_mission", "replay_files", "verify"]

"""Replay export: a Rerun recording (``.rrd``) and an MCAP file (``.mcap``, Foxglove) per mission,
written from ``replay/<mission>.parquet`` + ``tracks/<mission>.parquet`` and ``surfacings.parquet``;
``verify`` checks them with the Rerun CLI, ``view`` opens or screenshots a recording.
Entity paths and topics: ``docs/entities.md``. :func:`export_og1` writes the OG1 1.0 NetCDF and
the IOOS Glider DAC depth-averaged current per glider (``netcdf/``)."""

from pipeline.export.og1 import export_og1
from pipeline.export.stage import export, export_mission
from pipeline.export.verify import replay_files, verify

__all__ = ["export", "export_mission", "export_og1", "replay_files", "verify"]

"""Replay export: one file per mission and registered export format (:mod:`pipeline.export.formats`:
a Rerun recording ``.rrd`` and an MCAP file ``.mcap`` for Foxglove built in), written from
``replay/<mission>.parquet`` + ``tracks/<mission>.parquet`` and ``surfacings.parquet``;
``verify`` checks each file with its format's verifier, ``view`` opens or screenshots a recording.
Entity paths and topics: ``docs/entities.md``. :func:`export_og1` writes the OG1 1.0 NetCDF and
the IOOS Glider DAC depth-averaged current per glider (``netcdf/``).

The writers' names are imported on first use, so that ``pipeline.export.formats`` (the format
choices of ``glider-replay export --help``) loads without the writers; ``verify`` (light) is
imported here, since the name of its function would otherwise be taken by its module. Code that
a stage's code version is derived from imports the defining modules (``pipeline.export.stage``)."""

from __future__ import annotations

import importlib

from pipeline.export.verify import replay_files, verify

_NAMES = {"export": "stage", "export_mission": "stage", "export_og1": "og1"}


def __getattr__(name: str):
    if name in _NAMES:
        return getattr(importlib.import_module(f"pipeline.export.{_NAMES[name]}"), name)
    raise AttributeError(f"module 'pipeline.export' has no attribute {name!r}")


__all__ = ["export", "export_mission", "export_og1", "replay_files", "verify"]

"""Ingest: Slocum binaries (dbdreader), Dockserver surface dialogs and mission files into
per-mission Parquet partitions (``<table>/<mission>.parquet``) and deployment tables.

Public API: :func:`discover`, :func:`group_by_mission`, :func:`ingest`, :func:`aggregate`,
:class:`IngestResult`, :class:`SurfacingRules`. Conventions: ``docs/ingest.md``.
"""

from pipeline.ingest.build import SurfacingRules
from pipeline.ingest.files import discover, group_by_mission
from pipeline.ingest.stage import IngestResult, aggregate, ingest

__all__ = ["IngestResult", "SurfacingRules", "aggregate", "discover", "group_by_mission", "ingest"]

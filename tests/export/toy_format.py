"""A toy export format, registered by the registry test only: per mission, a CSV of the two paper
aim points of every segment (``replays/<mission>.aims.csv``). It is this one module plus the
test's ``formats.register(FORMAT)``; nothing in ``pipeline`` names it."""

from __future__ import annotations

import csv
from pathlib import Path

from pipeline.export.formats import ExportFormat
from pipeline.export.frames import MissionGeometry, MissionInputs, Written
from pipeline.io import atomic_path

COLUMNS = ("segment_id", "aim_glider_lat_deg", "aim_glider_lon_deg", "aim_ocean_lat_deg", "aim_ocean_lon_deg")


def write(inp: MissionInputs, geom: MissionGeometry, path: Path) -> Written:
    rows = inp.replay[list(COLUMNS)]
    with atomic_path(path) as tmp:
        rows.to_csv(tmp, index=False)
    return Written(path, len(rows))


def check(path: Path) -> str | None:
    with open(path, newline="") as fh:
        table = list(csv.reader(fh))
    if not table or tuple(table[0]) != COLUMNS:
        return f"{path}: header {table[0] if table else 'missing'}, expected {list(COLUMNS)}"
    return None if len(table) > 1 else f"{path}: no aim point"


FORMAT = ExportFormat("toy_aims_csv", ".aims.csv", f"{__name__}:write", f"{__name__}:check",
                      summary="toy: the paper's aim points per segment as CSV")

"""Fixtures of the export tests: a synthetic mission's replay outputs, exported once per session."""

from __future__ import annotations

from pathlib import Path

import pyarrow as pa
import pytest
from rerun.chunk import RrdReader

from pipeline.export import export
from pipeline.export.frames import load_mission, mission_geometry
from pipeline.testing.export_sample import write_synthetic

N_SEGMENTS = 10


@pytest.fixture(scope="session")
def exported(tmp_path_factory):
    """(deployment_dir, mission, inputs, geometry, {suffix: path}) of an exported 10-segment mission."""
    dep = tmp_path_factory.mktemp("out") / "demo"
    mission = write_synthetic(dep, N_SEGMENTS, step_s=30.0)
    paths = export(dep)
    inp = load_mission(dep, mission)
    return dep, mission, inp, mission_geometry(inp), {p.suffix: p for p in paths}


@pytest.fixture(scope="session")
def rrd(exported) -> dict[str, pa.Table]:
    """The exported recording read back with rerun.chunk.RrdReader: entity path -> rows."""
    return rrd_tables(exported[4][".rrd"])


def rrd_tables(path: Path) -> dict[str, pa.Table]:
    """Every entity of the first recording in ``path`` -> its rows (all chunks, sorted by time when
    timed; an entity with timed rows leaves out its static style row)."""
    parts: dict[str, list[pa.Table]] = {}
    static: dict[str, list[pa.Table]] = {}
    for chunk in RrdReader(path).stream():
        (static if chunk.is_static else parts).setdefault(chunk.entity_path, []).append(
            pa.Table.from_batches([chunk.to_record_batch()]))
    out = {}
    for entity, tables in {**static, **parts}.items():
        table = pa.concat_tables(tables, promote_options="permissive")
        out[entity] = table.sort_by("time") if "time" in table.column_names else table
    return out

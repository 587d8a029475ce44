"""A Rerun recording of few entities: paths by kind, one row per segment, so the number of
entity paths does not depend on the number of segments."""

from __future__ import annotations

import numpy as np
from rerun.chunk import RrdReader

from pipeline.export import export, verify
from pipeline.testing.export_sample import write_synthetic

MAX_ENTITIES = 40


def _entities(path) -> set[str]:
    return {c.entity_path for c in RrdReader(path).stream()}


def test_a_300_segment_mission_has_at_most_40_entity_paths_and_verifies(tmp_path):
    counts = {}
    for n in (10, 300):
        dep = tmp_path / f"n{n}" / "demo"
        mission = write_synthetic(dep, n, step_s=60.0)
        rrd, mcap = export(dep)
        entities = _entities(rrd)
        counts[n] = len(entities)
        assert not any("/segment/" in e for e in entities)
        assert verify([rrd, mcap]) == []  # rerun rrd verify, rerun mcap check --full
        rows = [c.num_rows for c in RrdReader(rrd).stream() if c.entity_path == f"/mission/{mission}/legs"
                and not c.is_static]
        assert sum(rows) == n  # every segment's leg, batched into few chunks
        assert len(rows) == int(np.ceil(n / 64))  # one send_columns per batch of 64 segments
    assert counts[300] == counts[10] <= MAX_ENTITIES, counts

"""The replays draw every registered aiming method from its AIMS rows: one Rerun entity and one
MCAP channel per method, whatever the number of segments."""

from __future__ import annotations

import json

import numpy as np
from mcap.reader import make_reader
from rerun.chunk import RrdReader

from pipeline import aiming
from pipeline.export import export, verify
from pipeline.testing.export_sample import write_synthetic
from pipeline.io import read_table
from tests.export.conftest import rrd_tables
from tests.export.test_rerun_entities import MAX_ENTITIES


def test_every_method_is_one_entity_and_one_channel_on_300_segments(tmp_path, toy):
    n = 300
    dep = tmp_path / "demo"
    mission = write_synthetic(dep, n, step_s=60.0, aims=True)
    aims = read_table(dep / "aims" / f"{mission}.parquet")
    names = [m.name for m in aiming.methods()]
    assert len(names) == 8 and set(aims["method"]) == set(names)  # the 7 built-ins and the toy
    rrd, mcap = export(dep)
    entities = {c.entity_path for c in RrdReader(rrd).stream()}
    assert len(entities) <= MAX_ENTITIES, sorted(entities)
    root = f"/mission/{mission}"
    assert {e for e in entities if e.startswith(f"{root}/aim/")} == {f"{root}/aim/{m}" for m in names}
    tables = rrd_tables(rrd)
    for m in names:
        got = np.array([p[0] for p in tables[f"{root}/aim/{m}"].column("GeoPoints:positions").to_pylist()])
        np.testing.assert_array_equal(got, aims[aims["method"] == m][["aim_lat_deg", "aim_lon_deg"]].to_numpy())
    miss = tables[f"{root}/series/aim/realised_miss_m"]  # one entity, a series per method
    assert miss.num_rows == n
    np.testing.assert_array_equal(np.array(miss.column("Scalars:scalars").to_pylist()),
                                  aims.pivot(index="segment_id", columns="method", values="realised_miss_m")[names])
    legend = tables[f"{root}/legend"].column("TextDocument:text").to_pylist()[0][0]
    assert "`aim/toy`" in legend and "#000000" in legend  # its registered colour
    with open(mcap, "rb") as fh:
        summary = make_reader(fh).get_summary()
    counts = {summary.channels[k].topic: v for k, v in summary.statistics.channel_message_counts.items()}
    assert {t for t in counts if t.startswith("/aim/") and t != "/aim/diagnostics"} == {f"/aim/{m}" for m in names}
    assert all(counts[f"/aim/{m}"] == n for m in names)
    diag = next(s for s in summary.schemas.values() if s.name == "glider_replay.AimDiagnostics")
    assert {f"realised_miss_{m}_m" for m in names} <= set(json.loads(diag.data)["properties"])
    layout = json.loads((dep / "replays" / "foxglove_layout.json").read_text())
    assert "/aim/toy" in json.dumps(layout)
    assert verify([rrd, mcap]) == []

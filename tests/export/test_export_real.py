"""Real data end to end: ramses-20170905T1728 (../shared/data) ingested and replayed through a
uniform current, exported, read back: counts and times equal the replay rows and surfacings."""

from __future__ import annotations

import numpy as np
import pytest
from mcap.reader import make_reader

from tests.export.conftest import rrd_tables

from pipeline.export import export, verify
from pipeline.ingest import ingest
from pipeline.io import read_table
from pipeline.ocean.zoo import UniformCurrent
from pipeline.replay.stage import replay

MISSIONS = ["ramses-2017-248-0"]


@pytest.fixture(scope="module")
def real(shared_data, tmp_path_factory):
    base = shared_data / "slocum" / "gutils_mod" / "real"
    out = tmp_path_factory.mktemp("real")
    ingest([base / "binary" / "ramses-20170905T1728"], "ramses", out, cache_dirs=[base / "cac"], missions=MISSIONS)
    dep = out / "ramses"
    replay(dep, missions=MISSIONS, ocean=UniformCurrent(u_east_mps=0.1, v_north_mps=-0.05))
    return dep, export(dep, MISSIONS)


def test_real_replays_verify_and_match_the_rows(real):
    dep, paths = real
    assert sorted(p.name for p in paths) == sorted(f"{m}{s}" for m in MISSIONS for s in (".rrd", ".mcap"))
    assert verify(paths) == []
    surf = read_table(dep / "surfacings.parquet")
    for mission in MISSIONS:
        rep = read_table(dep / "replay" / f"{mission}.parquet")
        trk = read_table(dep / "tracks" / f"{mission}.parquet")
        assert len(rep) > 0 and len(trk) > 0
        has_aim = np.isfinite(rep["aim_ocean_lat_deg"].to_numpy())
        tables = rrd_tables(dep / "replays" / f"{mission}.rrd")
        aims = tables.get(f"/mission/{mission}/aim/ocean")
        assert (aims.column("segment").to_pylist() if aims is not None else []) == rep["segment_id"][has_aim].tolist()
        with open(dep / "replays" / f"{mission}.mcap", "rb") as fh:
            reader = make_reader(fh)
            summary = reader.get_summary()
            topics = {c.id: c.topic for c in summary.channels.values()}
            counts = {topics[k]: v for k, v in summary.statistics.channel_message_counts.items()}
            assert counts["/aim/ocean"] == has_aim.sum()
            assert counts["/aim/diagnostics"] == len(rep)
            assert counts["/gps/fix"] == (surf["mission"] == mission).sum()
            assert counts["/track/position"] == len(trk)
            fix_ns = [m.log_time for _, _, m in reader.iter_messages(topics=["/gps/fix"])]
        want = surf.loc[surf["mission"] == mission, "time_utc"].sort_values()
        assert fix_ns == [int(t.value) for t in want]

"""The demo deployment end to end: archive -> ingest (zero rejects) -> replay's A_glider equals
the simulator's own on-board aim points; same seed, same bytes; everything marked synthetic."""

from __future__ import annotations

import hashlib
from pathlib import Path

import netCDF4
import numpy as np
import pytest

from pipeline import geo
from pipeline.config import ReplayParams
from pipeline.ingest import ingest
from pipeline.io import read_table
from pipeline.ocean import open_reader
from pipeline.ocean.zoo import UniformCurrent
from pipeline.replay import replay
from pipeline.sim import fields, load_scenario, simulate


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    out = tmp_path_factory.mktemp("sim")
    sc = load_scenario("demo")
    return sc, simulate(sc, sc.seed, out)


def test_demo_archive_layout(demo):
    sc, res = demo
    assert res.n_surfacings == 144 and res.n_segments == 138
    assert {p.parent.name for p in res.logs} == {"rusalka", "heha"}
    assert len(res.logs) == 144
    names = sorted(p.name for p in res.mission_files)
    assert names == sorted([f"goto_l{10 + k}.ma" for k in range(6)]
                           + [f"{g}_{i}.mi" for g in ("rusalka", "heha") for i in range(3)])
    truth = read_table(res.truth_path)
    span_days = (truth.dive_time_utc.max() - truth.arrive_time_utc.min()).total_seconds() / 86400
    assert 25.0 < span_days < 27.0  # 26 days at sea
    # the model hindcast (read back by the ocean reader) covers every surfacing and is the model
    reader = open_reader(res.ocean_files[0].parent)
    assert reader.synthetic
    times = truth.fix_time_utc.dt.tz_localize(None).to_numpy()
    lat, lon = truth.fix_lat_deg.to_numpy(), truth.fix_lon_deg.to_numpy()
    got = reader.sample(times, lat, lon, np.full(lat.size, 30.0))
    want = fields.model_field(sc).sample(times, lat, lon, np.full(lat.size, 30.0))
    assert got.ok.all()
    assert np.max(np.hypot(got.u_east_mps - want.u_east_mps, got.v_north_mps - want.v_north_mps)) < 0.005


def test_every_file_says_synthetic(demo):
    _, res = demo
    for p in res.logs + res.mission_files:
        first = p.read_text().splitlines()[:3]
        assert any("synthetic" in line for line in first), p
    for p in res.ocean_files:
        with netCDF4.Dataset(p) as nc:
            assert "synthetic" in nc.getncattr("synthetic")
    assert read_table(res.truth_path)["synthetic"].all()


def test_demo_ingests_with_zero_rejects_and_replay_reproduces_the_onboard_aim(demo, tmp_path):
    sc, res = demo
    ing = ingest([res.archive_dir], "demo", tmp_path)
    assert ing.n_rejects == 0 and ing.n_rejected_files == 0
    assert ing.n_surfacings == 144 and ing.n_segments == 138
    assert len(read_table(tmp_path / "demo" / "rejects.parquet")) == 0
    # A_glider does not depend on the ocean: replay with a still one (fast ocean aiming)
    paths = replay(tmp_path / "demo", ReplayParams(), ocean=UniformCurrent(name="still"))
    rep = [read_table(p) for p in paths if p.parent.name == "replay"]
    truth = read_table(res.truth_path).set_index(["mission", "surfacing_id"])
    n, n_aims = 0, 0
    for r in rep:
        t = truth.loc[list(zip(r["mission"], r["segment_id"]))]
        d, _ = geo.inverse(r.aim_glider_lat_deg, r.aim_glider_lon_deg, t.aim_glider_lat_deg, t.aim_glider_lon_deg)
        assert np.nanmax(d) < 1.0
        # the replay leaves A_glider out only where it says why (e.g. wpt_out_of_reach)
        assert (r["flags"][~np.isfinite(d)] != "").all()
        n_aims += int(np.isfinite(d).sum())
        # the replay's actual error is |first fix after surfacing - W|, the truth's uses the true arrival
        np.testing.assert_allclose(r.wpt_lat_deg, t.wpt_lat_deg, atol=1e-9)
        n += len(r)
    assert n == 138 and n_aims >= 130


def _digests(root: Path) -> dict[str, str]:
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*")) if p.is_file()}


def test_same_seed_same_bytes(make_scenario, tmp_path):
    sc = make_scenario(glider={"dr_noise_scale": 1.0, "gps_noise_m": 5.0, "surface_time_s": 600.0})
    a = simulate(sc, 7, tmp_path / "a")
    b = simulate(sc, 7, tmp_path / "b")
    c = simulate(sc, 8, tmp_path / "c", write_ocean=False)
    da, db, dc = _digests(a.root), _digests(b.root), _digests(c.root)
    assert da == db and any(k.endswith(".nc") for k in da)
    logs_a = {k: v for k, v in da.items() if k.endswith(".log")}
    assert logs_a and logs_a != {k: v for k, v in dc.items() if k.endswith(".log")}

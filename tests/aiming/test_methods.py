"""Aiming methods behind one registry: a toy method registered from outside the package shows up
in every output; the model-free forecasts are causal; the oracle is exact."""

from __future__ import annotations

import numpy as np
import pandas as pd
from mcap.reader import make_reader

from pipeline import aiming
from pipeline.aiming.stage import forecast_frame
from pipeline.export import export
from pipeline.io import read_table, write_table
from pipeline.layout import DeploymentLayout
from pipeline.ocean.zoo import UniformCurrent
from pipeline.replay import replay
from pipeline.reports import report
from pipeline.reports.figures import mission_map
from pipeline.schema import SURFACINGS, empty_frame
from tests.export.conftest import rrd_tables


def test_a_registered_method_is_in_every_output(tmp_path, factories, toy):
    make_segments, write_deployment = factories
    seg = make_segments(5)
    seg["realised_water_vx_mps"], seg["realised_water_vy_mps"] = 0.05, -0.03
    dep = write_deployment(tmp_path / "t", {"g-2016-253-0": seg})
    replay(dep, ocean=UniformCurrent(u_east_mps=0.05, v_north_mps=-0.03))
    aims = read_table(dep / "aims" / "g-2016-253-0.parquet")
    assert set(aims["method"]) == {m.name for m in aiming.methods()} and "toy" in set(aims["method"])
    t = aims[aims["method"] == "toy"]
    assert (t["status"] == "ok").all()
    # straight at W (no current believed): A = W
    np.testing.assert_allclose(t["aim_lat_deg"].to_numpy(), seg["wpt_lat_deg"].to_numpy(), atol=1e-9)
    report(dep)
    csv = pd.read_csv(dep / "reports" / "tables.csv")
    assert (csv["statistic"] == "toy:median_realised_miss_m").any()
    assert "| toy |" in (dep / "reports" / "tables.md").read_text()
    # the report's map draws its aim points, in its colour, under its own legend entry
    rows = read_table(dep / "replay" / "g-2016-253-0.parquet")
    fig = mission_map(rows, read_table(dep / "tracks" / "g-2016-253-0.parquet"), aims)
    ax = fig.axes[0]
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert {f"A_{m.name}" for m in aiming.methods()} <= set(legend) and "A_toy" in legend
    (toy_layer,) = [c for c in ax.collections if c.get_label() == "A_toy"]
    np.testing.assert_allclose(toy_layer.get_offsets()[:, 1], seg["wpt_lat_deg"].to_numpy(), atol=1e-9)
    np.testing.assert_allclose(toy_layer.get_facecolor()[0][:3], 0.0)  # black, as registered
    # the replays: an entity aim/toy (one row per segment) and an MCAP channel /aim/toy
    write_table(empty_frame(SURFACINGS), DeploymentLayout(dep).table(SURFACINGS), SURFACINGS.schema)  # no fixes
    rrd, mcap = export(dep)
    entities = rrd_tables(rrd)
    assert entities["/mission/g-2016-253-0/aim/toy"].num_rows == len(seg)
    assert {f"/mission/g-2016-253-0/aim/{m.name}" for m in aiming.methods()} <= set(entities)
    with open(mcap, "rb") as fh:
        summary = make_reader(fh).get_summary()
    counts = {summary.channels[k].topic: v for k, v in summary.statistics.channel_message_counts.items()}
    assert counts["/aim/toy"] == len(seg)
    assert "/aim/toy" in (dep / "replays" / "foxglove_layout.json").read_text()


def test_oracle_and_persistence_are_exact_in_the_realised_current(tmp_path, factories):
    """The realised current held at the dive too: persistence = oracle, both land on W."""
    make_segments, write_deployment = factories
    seg = make_segments(6, seed=3)
    seg["realised_water_vx_mps"], seg["realised_water_vy_mps"] = seg["water_vx_mps"], seg["water_vy_mps"]
    dep = write_deployment(tmp_path / "o", {"g-2016-253-0": seg})
    replay(dep, ocean=UniformCurrent())
    aims = read_table(dep / "aims" / "g-2016-253-0.parquet").set_index(["method", "segment_id"])["realised_miss_m"]
    assert (aims.loc["oracle"] < 1e-3).all() and (aims.loc["persistence"] < 1e-3).all()


def _deployment_segments(n=60, seed=0) -> pd.DataFrame:
    """Two gliders, 3 h dives over 4 days, a tidal current: SEGMENTS-like rows for the forecasts."""
    rng = np.random.default_rng(seed)
    rows = []
    for g, lon in (("a", -74.0), ("b", -73.9)):
        t = pd.Timestamp("2017-09-05T00:00Z") + pd.to_timedelta(np.arange(n) * 3.2, "h")
        mid = (t + pd.Timedelta("1.5h")).astype("int64").to_numpy() / 1e9
        w = 2 * np.pi / (12.4206012 * 3600)
        rows.append(pd.DataFrame({
            "deployment": "d", "glider": g, "mission": f"{g}-2017-248-0", "segment_id": np.arange(n, dtype=np.int32),
            "start_time_utc": t, "end_time_utc": t + pd.Timedelta("3h"), "start_lat_deg": 39.0 + rng.normal(0, 0.01, n),
            "start_lon_deg": lon, "end_lat_deg": 39.0, "end_lon_deg": lon, "range_wpt_m": 2000.0,
            "avg_speed_mps": 0.25, "is_dive": True,
            "realised_water_vx_mps": 0.05 + 0.2 * np.cos(w * mid) + rng.normal(0, 0.01, n),
            "realised_water_vy_mps": -0.02 + 0.1 * np.sin(w * mid) + rng.normal(0, 0.01, n)}))
    return pd.concat(rows, ignore_index=True)


def test_forecasts_are_causal():
    """Every observation realised after a dive starts is changed: that dive's forecasts are not."""
    seg = _deployment_segments()
    base = forecast_frame(seg)
    cut = pd.Timestamp("2017-09-07T00:00Z")
    later = seg["end_time_utc"] > cut
    bent = seg.copy()
    bent.loc[later, ["realised_water_vx_mps", "realised_water_vy_mps"]] += 1.0
    again = forecast_frame(bent)
    before = seg.loc[seg["start_time_utc"] <= cut, ["mission", "segment_id"]]
    key = ["method", "mission", "segment_id"]
    a = base.merge(before, on=["mission", "segment_id"]).sort_values(key)
    b = again.merge(before, on=["mission", "segment_id"]).sort_values(key)
    np.testing.assert_array_equal(a["water_vx_mps"].to_numpy(), b["water_vx_mps"].to_numpy())
    assert np.isfinite(a["water_vx_mps"]).sum() > 30
    # ... and the later dives do see the change
    assert not np.allclose(base.sort_values(key)["water_vx_mps"].fillna(0), again.sort_values(key)["water_vx_mps"].fillna(0))


def test_tidal_fit_predicts_a_pure_tide():
    """A noiseless M2 + mean current: after two days the tidal forecast is the tide averaged over
    the coming dive (closed form), within 1 cm/s."""
    seg = _deployment_segments(n=40)
    w = 2 * np.pi / (12.4206012 * 3600)
    for name in ("realised_water_vx_mps",):
        mid = (seg["start_time_utc"] + pd.Timedelta("1.5h")).astype("int64").to_numpy() / 1e9
        seg[name] = 0.05 + 0.2 * np.cos(w * mid)
    seg["realised_water_vy_mps"] = 0.0
    f = forecast_frame(seg)
    f = f[(f["method"] == "tidal")].merge(seg[["mission", "segment_id", "start_time_utc"]], on=["mission", "segment_id"])
    late = f[f["start_time_utc"] > pd.Timestamp("2017-09-07T00:00Z")]
    t0 = late["start_time_utc"].astype("int64").to_numpy() / 1e9
    dur = 2000.0 / 0.25
    expected = 0.05 + 0.2 * (np.sin(w * (t0 + dur)) - np.sin(w * t0)) / (w * dur)
    assert np.abs(late["water_vx_mps"].to_numpy() - expected).max() < 0.01

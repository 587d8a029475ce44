"""The replay stage: every segment replayed, columns recomputed independently, flags."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from pipeline import geo
from pipeline.config import ReplayParams
from pipeline.errors import ReplayError
from pipeline.io import read_table, write_table
from pipeline.ocean.zoo import UniformCurrent
from pipeline.replay import replay
from pipeline.glider.onboard import aim_glider
from pipeline.replay.stage import problem_flags
from pipeline.schema import REPLAY, SETTINGS, STEERING, TRACKS

OCEAN = UniformCurrent(name="uniform-test", u_east_mps=0.05, v_north_mps=-0.03)


def test_replay_writes_every_segment(deployment):
    paths = replay(deployment, ocean=OCEAN)
    assert sorted(f"{p.parent.name}/{p.name}" for p in paths) == sorted(
        [f"{d}/{m}.parquet" for m in ("g-2016-253-0", "g-2016-260-1") for d in ("replay", "tracks", "aims")])
    seg = read_table(deployment / "segments" / "g-2016-253-0.parquet")
    rows = read_table(deployment / "replay" / "g-2016-253-0.parquet")
    assert list(rows.columns) == REPLAY.names and len(rows) == len(seg)
    assert problem_flags(rows["flags"]).tolist()[:3] == ["no_current_estimate", "", "no_waypoint"]
    assert np.isnan(rows.loc[2, "aim_ocean_lat_deg"]) and rows.loc[2, "ocean_iterations"] == 0
    ok = problem_flags(rows["flags"]) == ""
    r = rows[ok]
    # ranges/bearings recomputed from the aim points with pyproj directly
    rng, brg = geo.inverse(r["start_lat_deg"], r["start_lon_deg"], r["aim_ocean_lat_deg"], r["aim_ocean_lon_deg"])
    np.testing.assert_allclose(r["range_ocean_m"], rng)
    np.testing.assert_allclose(r["bearing_ocean_deg"], brg)
    np.testing.assert_allclose(r["flight_time_ocean_s"], r["range_ocean_m"] / ReplayParams().speed_mps)
    glat, glon = aim_glider(r["start_lat_deg"], r["start_lon_deg"], r["wpt_lat_deg"], r["wpt_lon_deg"],
                            r["water_vx_mps"], r["water_vy_mps"], speed_mps=ReplayParams().speed_mps)
    np.testing.assert_allclose(r["aim_glider_lat_deg"], glat)
    np.testing.assert_allclose(r["range_wpt_m"], geo.inverse(r["start_lat_deg"], r["start_lon_deg"],
                                                             r["wpt_lat_deg"], r["wpt_lon_deg"])[0], atol=1e-6)
    np.testing.assert_allclose(r["actual_error_m"], geo.inverse(r["end_lat_deg"], r["end_lon_deg"],
                                                                r["wpt_lat_deg"], r["wpt_lon_deg"])[0])
    # no c_heading in this archive: no heading comparison, and the rows say so
    assert rows["heading_offset_deg"].isna().all() and rows["heading_residual_n"].eq(0).all()
    assert rows["flags"].str.contains("no_c_heading").all()
    assert (r["ocean_miss_m"] < 1.0).all()
    # the predicted surfacing towards A_ocean is W (within the tolerance)
    assert (geo.inverse(r["pred_ocean_lat_deg"], r["pred_ocean_lon_deg"], r["wpt_lat_deg"], r["wpt_lon_deg"])[0] < 1.0).all()
    assert (rows["ocean_source"] == "uniform-test").all() and rows["ocean_synthetic"].all()
    assert rows["max_depth_used_m"].eq(50.0).all() and rows["current_correction"].all()


def test_tracks_are_decimated_to_a_minute(deployment):
    replay(deployment, ocean=OCEAN, missions=["g-2016-260-1"])
    tracks = read_table(deployment / "tracks" / "g-2016-260-1.parquet")
    rows = read_table(deployment / "replay" / "g-2016-260-1.parquet")
    assert list(tracks.columns) == TRACKS.names
    assert set(tracks["segment_id"]) == set(rows["segment_id"])
    for sid, tr in tracks.groupby("segment_id"):
        dt = np.diff(tr["time_utc"].to_numpy("datetime64[ns]")).astype("timedelta64[s]").astype(float)
        assert (dt[:-1] == 60.0).all() and 0 < dt[-1] <= 60.0
        row = rows[rows["segment_id"] == sid].iloc[0]
        last = tr.iloc[-1]
        assert geo.inverse(last["lat_deg"], last["lon_deg"], row["pred_ocean_lat_deg"], row["pred_ocean_lon_deg"])[0] < 0.05
        np.testing.assert_allclose(tr["u_east_mps"], 0.05)
        assert tr["depth_m"].between(0, 50.0 + 1e-9).all()


def test_settings_turn_the_current_correction_off(deployment):
    settings = pd.DataFrame({"deployment": ["t"], "source_file": ["goto_l10.ma"], "behavior": [""],
                             "name": ["u_use_current_correction"], "value": [0.0], "units": ["nodim"]})
    write_table(settings, deployment / SETTINGS.path, SETTINGS.schema)
    replay(deployment, ocean=OCEAN)
    rows = read_table(deployment / "replay" / "g-2016-260-1.parquet")
    assert not rows["current_correction"].any()
    d = geo.inverse(rows["aim_glider_lat_deg"], rows["aim_glider_lon_deg"], rows["wpt_lat_deg"], rows["wpt_lon_deg"])[0]
    assert d.max() < 1e-6
    # the parameter overrides the mission files
    replay(deployment, ReplayParams(current_correction=True), ocean=OCEAN)
    assert read_table(deployment / "replay" / "g-2016-260-1.parquet")["current_correction"].all()


def test_bearings_wrap_across_north(tmp_path, factories):
    make_segments, write_deployment = factories
    seg = make_segments(1)
    lat0, lon0 = seg.loc[0, "start_lat_deg"], seg.loc[0, "start_lon_deg"]
    seg.loc[0, ["wpt_lat_deg", "wpt_lon_deg"]] = geo.forward(lat0, lon0, 358.0, 3000.0)
    seg.loc[0, ["water_vx_mps", "water_vy_mps"]] = [-0.02, 0.0]  # pushes west: aim east of north
    dep = write_deployment(tmp_path / "n", {"g-2016-253-0": seg})
    _write_steering(dep, seg, c_heading_deg=[359.0, 1.0])
    replay(dep, ocean=UniformCurrent(u_east_mps=-0.02))
    row = read_table(dep / "replay" / "g-2016-253-0.parquet").iloc[0]
    assert row["bearing_wpt_deg"] == pytest.approx(358.0, abs=1e-6)
    assert 0.0 < row["bearing_glider_deg"] < 10.0 and 0.0 < row["bearing_ocean_deg"] < 10.0
    assert 0.0 < row["heading_offset_deg"] < 11.0


def _write_steering(dep, seg, c_heading_deg):
    """A STEERING partition for segment 0 of ``seg``: records at L and 10 min later, commanding
    ``c_heading_deg``, DR at L, the glider's current and speed in force, correction on."""
    n = len(c_heading_deg)
    r = seg.iloc[0]
    st = pd.DataFrame({
        "deployment": "t", "glider": "g", "mission": r["mission"], "segment_id": np.zeros(n, np.int32),
        "time_utc": pd.Timestamp(r["start_time_utc"]) + pd.to_timedelta(np.arange(n) * 600.0, "s"),
        "c_heading_deg": c_heading_deg, "x_lmc_m": np.nan, "y_lmc_m": np.nan, "wpt_x_lmc_m": np.nan,
        "wpt_y_lmc_m": np.nan, "lat_deg": r["start_lat_deg"], "lon_deg": r["start_lon_deg"],
        "wpt_lat_deg": r["wpt_lat_deg"], "wpt_lon_deg": r["wpt_lon_deg"], "water_vx_mps": r["water_vx_mps"],
        "water_vy_mps": r["water_vy_mps"], "avg_speed_mps": ReplayParams().speed_mps, "current_correction": True,
    })
    write_table(st, dep / "steering" / f"{r['mission']}.parquet", STEERING.schema)
    return st


def test_heading_residual_against_the_closed_form(tmp_path, factories):
    """At L the controller steers for A_glider (the firmware form from L): a c_heading equal to
    the bearing L -> A_glider has zero residual; 2 deg more gives a residual of 2 deg."""
    make_segments, write_deployment = factories
    seg = make_segments(1)
    r = seg.iloc[0]
    glat, glon = aim_glider(r["start_lat_deg"], r["start_lon_deg"], r["wpt_lat_deg"], r["wpt_lon_deg"],
                            r["water_vx_mps"], r["water_vy_mps"], speed_mps=ReplayParams().speed_mps)
    brg = float(geo.inverse(r["start_lat_deg"], r["start_lon_deg"], glat, glon)[1][0])
    dep = write_deployment(tmp_path / "h", {"g-2016-253-0": seg})
    _write_steering(dep, seg, c_heading_deg=[brg, (brg + 2.0) % 360.0])
    replay(dep, ocean=OCEAN)
    row = read_table(dep / "replay" / "g-2016-253-0.parquet").iloc[0]
    assert row["heading_residual_n"] == 2
    assert row["heading_residual_max_deg"] == pytest.approx(2.0, abs=1e-6)
    assert row["heading_residual_rms_deg"] == pytest.approx(np.sqrt(2.0), abs=1e-6)
    assert row["heading_offset_deg"] == pytest.approx(0.0, abs=1e-6) and "no_c_heading" not in row["flags"]


def test_missing_inputs_raise(tmp_path, deployment):
    with pytest.raises(ReplayError, match="run the ingest stage"):
        replay(tmp_path / "nothing", ocean=OCEAN)
    with pytest.raises(ReplayError, match="g-2000-001-9"):
        replay(deployment, missions=["g-2000-001-9"], ocean=OCEAN)


def test_cli_replay_and_report(deployment, tmp_path, capsys):
    from pipeline.cli import main
    from pipeline.ocean.generator import write_roms

    seg = read_table(deployment / "segments" / "g-2016-260-1.parquet")
    path = write_roms(tmp_path / "u.nc", UniformCurrent(u_east_mps=0.05, v_north_mps=-0.03),
                      lat_range=(33.9, 34.1), lon_range=(-120.1, -119.9),
                      times=np.array(["2016-09-09T12", "2016-09-11T12"], dtype="datetime64[ns]"),
                      resolution_m=2000.0, bathymetry=200.0)
    assert main(["replay", str(deployment), "--mission", "g-2016-260-1", "--ocean", str(path),
                 "--correction", "off", "--form", "exact"]) == 0
    assert "g-2016-260-1.parquet" in capsys.readouterr().out
    rows = read_table(deployment / "replay" / "g-2016-260-1.parquet")
    assert len(rows) == len(seg) and not rows["current_correction"].any() and rows["ocean_synthetic"].all()
    assert (rows["ocean_miss_m"] < 1.0).all()
    assert main(["report", str(deployment)]) == 0
    assert (deployment / "reports" / "tables.csv").exists()
    with pytest.raises(SystemExit) as exc:  # the folder is checked while the line is parsed
        main(["replay", str(tmp_path / "missing"), "--ocean", str(path)])
    assert exc.value.code == 2 and "run the ingest stage" in capsys.readouterr().err


def test_measured_flight_settings_are_used_when_asked(tmp_path, factories):
    make_segments, write_deployment = factories
    seg = make_segments(3)
    seg["speed_mps"] = [0.3, np.nan, 0.25]
    seg["pitch_dive_deg"] = [-22.0, np.nan, -30.0]
    seg["pitch_climb_deg"] = [24.0, np.nan, np.nan]
    seg["max_depth_m"] = [40.0, np.nan, 20.0]
    dep = write_deployment(tmp_path / "m", {"g-2016-253-0": seg})
    replay(dep, ReplayParams(use_measured_speed=True, use_measured_pitch=True), ocean=OCEAN)
    rows = read_table(dep / "replay" / "g-2016-253-0.parquet")
    np.testing.assert_allclose(rows["speed_used_mps"], [0.3, ReplayParams().speed_mps, 0.25])
    np.testing.assert_allclose(rows["pitch_used_deg"], [23.0, 26.0, 30.0])
    np.testing.assert_allclose(rows["max_depth_used_m"], [40.0, 60.0, 20.0])
    np.testing.assert_allclose(rows["flight_time_ocean_s"], rows["range_ocean_m"] / rows["speed_used_mps"])


def test_missions_without_an_aimable_segment_need_no_ocean(tmp_path, factories):
    make_segments, write_deployment = factories
    far = make_segments(2, mission="g-2016-253-5")
    far.loc[0, ["wpt_lat_deg", "wpt_lon_deg", "range_wpt_m"]] = [0.0, 0.0, 1.3e7]  # a bogus (0, 0) goal
    far.loc[1, ["wpt_lat_deg", "wpt_lon_deg"]] = np.nan
    empty = make_segments(0, mission="g-2016-253-6")
    dep = write_deployment(tmp_path / "f", {"g-2016-253-5": far, "g-2016-253-6": empty})
    replay(dep)  # no ocean given and none fetched: not needed
    rows = read_table(dep / "replay" / "g-2016-253-5.parquet")
    assert problem_flags(rows["flags"]).tolist() == ["wpt_out_of_reach", "no_waypoint"]
    assert rows["ocean_source"].eq("").all() and np.isnan(rows["aim_ocean_lat_deg"]).all()
    assert len(read_table(dep / "replay" / "g-2016-253-6.parquet")) == 0

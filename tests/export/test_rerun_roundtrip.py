"""The .rrd read back with rerun.chunk.RrdReader equals the replay rows it was written from."""

from __future__ import annotations

import numpy as np
import pyarrow as pa
from rerun.chunk import RrdReader

from pipeline.schema import utc_ns


def _latlon(table: pa.Table, column: str) -> np.ndarray:
    return np.array([row[0] for row in table.column(column).to_pylist()])


def _times(table: pa.Table) -> np.ndarray:
    assert pa.types.is_timestamp(table.schema.field("time").type)  # never null / integer time
    assert table.column("time").null_count == 0
    return table.column("time").to_numpy().astype("datetime64[ns]")


def test_one_recording_with_embedded_blueprint(exported):
    dep, mission, *_ , paths = exported
    reader = RrdReader(paths[".rrd"])
    assert [r.application_id for r in reader.recordings()] == ["glider-replay"]
    (bp,) = reader.blueprints()
    views = []
    for chunk in reader.stream(store=bp):
        rb = chunk.to_record_batch()
        if "ViewBlueprint:class_identifier" in rb.schema.names:
            views += [v[0] for v in rb.column("ViewBlueprint:class_identifier").to_pylist()]
    assert sorted(views) == ["3D", "Map", "TextDocument", "TimeSeries", "TimeSeries", "TimeSeries", "TimeSeries"]


def test_one_aim_point_per_segment_per_algorithm(exported, rrd):
    _, mission, inp, _, _ = exported
    root = f"/mission/{mission}"
    r = inp.replay
    for algo in ("glider", "ocean"):
        table = rrd[f"{root}/aim/{algo}"]  # one entity per kind, one row per segment
        assert table.num_rows == len(r)
        np.testing.assert_array_equal(_latlon(table, "GeoPoints:positions"),
                                      r[[f"aim_{algo}_lat_deg", f"aim_{algo}_lon_deg"]].to_numpy())
        np.testing.assert_array_equal(_times(table), utc_ns(r["start_time_utc"]))
        assert table.column("segment").to_pylist() == r["segment_id"].tolist()
    aims = [e for e in rrd if e.endswith("/aim/glider") or e.endswith("/aim/ocean")]
    assert len(aims) == 2


def test_one_fix_per_surfacing_and_time_range(exported, rrd):
    _, mission, inp, _, _ = exported
    gps = rrd[f"/mission/{mission}/gps"]
    s = inp.surfacings
    assert gps.num_rows == len(s) == len(inp.replay) + 1
    np.testing.assert_array_equal(_latlon(gps, "GeoPoints:positions"), s[["gps_lat_deg", "gps_lon_deg"]].to_numpy())
    np.testing.assert_array_equal(_times(gps), utc_ns(s["time_utc"]))
    timed = [_times(t) for t in rrd.values() if "time" in t.column_names]
    lo, hi = min(t.min() for t in timed), max(t.max() for t in timed)
    assert lo == utc_ns(s["time_utc"]).min() and hi == utc_ns(s["time_utc"]).max()


def test_track_series_and_enu_path_equal_tracks(exported, rrd):
    _, mission, inp, geom, _ = exported
    root = f"/mission/{mission}"
    trk = inp.tracks
    depth = rrd[f"{root}/series/track/z_m"]
    assert depth.num_rows == len(trk)
    np.testing.assert_array_equal(np.concatenate(depth.column("Scalars:scalars").to_pylist()), -trk["depth_m"])
    np.testing.assert_array_equal(_times(depth), utc_ns(trk["time_utc"]))
    east = rrd[f"{root}/series/track/current_east_mps"]
    np.testing.assert_array_equal(np.concatenate(east.column("Scalars:scalars").to_pylist()), trk["u_east_mps"])
    glider = rrd[f"{root}/enu/glider"]
    xyz = np.array([p[0] for p in glider.column("Points3D:positions").to_pylist()])
    np.testing.assert_allclose(xyz[:, 2], -trk["depth_m"].to_numpy(), rtol=0, atol=1e-4)  # float32 in Rerun
    np.testing.assert_allclose(xyz, geom.track_enu_m, rtol=1e-6, atol=0.05)
    path = rrd[f"{root}/enu/path"]
    assert path.column("segment").to_pylist() == inp.replay["segment_id"].tolist()
    for seg, strips in zip(inp.replay.itertuples(), path.column("LineStrips3D:strips").to_pylist()):
        assert len(strips) == 1 and len(strips[0]) == int((trk["segment_id"] == seg.segment_id).sum())


def test_ukf_ellipse_polygon_and_ellipsoid(exported, rrd):
    _, mission, inp, geom, _ = exported
    seg = inp.replay.iloc[3]
    root = f"/mission/{mission}"
    assert rrd[f"{root}/ukf/ellipse"].column("segment").to_pylist()[3] == seg.segment_id
    ring = np.array(rrd[f"{root}/ukf/ellipse"].column("GeoLineStrings:line_strings").to_pylist()[3][0])
    np.testing.assert_array_equal(ring[:, 0], geom.ellipse_lat_deg[3])
    np.testing.assert_array_equal(ring[0], ring[-1])
    ell = rrd[f"{root}/enu/ukf"]
    half = np.array(ell.column("Ellipsoids3D:half_sizes").to_pylist()[3][0])
    np.testing.assert_allclose(half, [seg.ukf_semi_major_m, seg.ukf_semi_minor_m, seg.ukf_vertical_m], rtol=1e-6)


def test_per_segment_series_and_provenance(exported, rrd):
    _, mission, inp, geom, _ = exported
    root = f"/mission/{mission}"
    sep = rrd[f"{root}/series/aim/separation_m"]
    np.testing.assert_array_equal(np.concatenate(sep.column("Scalars:scalars").to_pylist()), geom.aim_separation_m)
    err = rrd[f"{root}/series/aim/actual_error_m"]
    np.testing.assert_array_equal(np.concatenate(err.column("Scalars:scalars").to_pylist()), inp.replay["actual_error_m"])
    text = rrd[f"{root}/provenance"].column("TextDocument:text").to_pylist()[0][0]
    assert "demo" in text and mission in text and "synthetic-coastal" in text and "glider-replay" in text

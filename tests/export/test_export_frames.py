"""Geometry shared by both writers: analytic ellipses and covariances, ENU, input checks."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline import geo
from pipeline.errors import ReplayError
from pipeline.export.frames import (
    ARROW_SCALE_S, ARROW_STRIDE, covariance_enu, ellipse_polygon, load_mission, mission_geometry, provenance,
)
from pipeline.testing.export_sample import write_synthetic
from pipeline.io import read_table, write_json, write_table
from pipeline.schema import REPLAY, TRACKS


def test_circle_vertices_lie_at_the_radius():
    lat, lon = ellipse_polygon([33.4], [-118.5], [1000.0], [1000.0], [37.0])
    dist, _ = geo.inverse(33.4, -118.5, lat[0], lon[0])
    np.testing.assert_allclose(dist, 1000.0, rtol=1e-9)
    assert lat[0, 0] == lat[0, -1] and lon[0, 0] == lon[0, -1]  # closed ring


@pytest.mark.parametrize("orientation_deg", [0.0, 30.0, 90.0, 135.0])
def test_ellipse_axes_point_along_the_orientation(orientation_deg):
    lat, lon = ellipse_polygon([10.0], [20.0], [500.0], [100.0], [orientation_deg], n_vertices=4)
    dist, bearing = geo.inverse(10.0, 20.0, lat[0], lon[0])
    np.testing.assert_allclose(dist[:4], [500.0, 100.0, 500.0, 100.0], rtol=1e-9)
    # vertex 0 on the major axis at the orientation, vertex 1 on the minor axis 90 deg clockwise
    np.testing.assert_allclose(geo.wrap180(bearing[:2] - [orientation_deg, orientation_deg + 90.0]), 0.0, atol=1e-6)


def test_covariance_of_a_north_ellipse_is_diagonal():
    cov = covariance_enu([300.0], [60.0], [0.0], [9.0]).reshape(3, 3)
    np.testing.assert_allclose(cov, np.diag([20.0**2, 100.0**2, 3.0**2]), atol=1e-9)


def test_covariance_rotation_keeps_the_eigenvalues():
    cov = covariance_enu([300.0], [60.0], [16.7], [6.0]).reshape(3, 3)
    np.testing.assert_allclose(np.linalg.eigvalsh(cov[:2, :2]), [400.0, 10000.0])
    vec = np.linalg.eigh(cov[:2, :2])[1][:, 1]  # major axis (east, north)
    assert np.isclose(np.mod(np.degrees(np.arctan2(vec[0], vec[1])), 180.0), 16.7)


def test_geometry_of_a_mission(exported):
    _, _, inp, g, _ = exported
    trk = inp.tracks
    np.testing.assert_array_equal(g.track_enu_m[:, 2], -trk["depth_m"].to_numpy())
    assert g.track_bounds[0] == 0 and g.track_bounds[-1] == len(trk)
    for i, sid in enumerate(inp.replay["segment_id"]):
        assert (trk["segment_id"].iloc[g.track_bounds[i]:g.track_bounds[i + 1]] == sid).all()
    # origin = first L; ENU round-trips through geo.offset
    lat, lon = geo.offset(g.origin_lat_deg, g.origin_lon_deg, g.track_enu_m[:, 0], g.track_enu_m[:, 1])
    np.testing.assert_allclose(lat, trk["lat_deg"], atol=1e-9)
    np.testing.assert_allclose(lon, trk["lon_deg"], atol=1e-9)
    local = np.arange(len(trk)) - np.repeat(g.track_bounds[:-1], np.diff(g.track_bounds))
    assert (local[g.arrow_index] % ARROW_STRIDE == 0).all()
    np.testing.assert_allclose(g.arrow_vector_m[:, 0], trk["u_east_mps"].to_numpy()[g.arrow_index] * ARROW_SCALE_S)
    sep, _ = geo.inverse(inp.replay.aim_glider_lat_deg, inp.replay.aim_glider_lon_deg,
                         inp.replay.aim_ocean_lat_deg, inp.replay.aim_ocean_lon_deg)
    np.testing.assert_array_equal(g.aim_separation_m, sep)
    # the ellipsoid's x axis is rotated onto the major-axis bearing
    q = g.ellipsoid_quat_xyzw
    yaw_deg = np.degrees(2 * np.arctan2(q[:, 2], q[:, 3]))
    np.testing.assert_allclose(geo.wrap180(90.0 - yaw_deg - inp.replay.ukf_orientation_deg), 0.0, atol=1e-9)


def test_missing_inputs_name_the_file_and_the_fix(tmp_path):
    with pytest.raises(ReplayError, match=r"replay table not found; run `python -m pipeline replay"):
        load_mission(tmp_path / "dep", "m1")


def test_missing_columns_and_stray_tracks_are_errors(tmp_path):
    dep = tmp_path / "dep"
    mission = write_synthetic(dep, 3)
    rp = dep / "replay" / f"{mission}.parquet"
    trk = read_table(dep / "tracks" / f"{mission}.parquet")
    trk.loc[trk.index[-1], "segment_id"] = 99
    write_table(trk, dep / "tracks" / f"{mission}.parquet", TRACKS.schema)
    with pytest.raises(ReplayError, match=r"samples of segments \[99\]"):
        load_mission(dep, mission)
    rep = read_table(rp).drop(columns=["aim_ocean_lat_deg"])
    rep.to_parquet(rp)
    with pytest.raises(ReplayError, match=r"columns \['aim_ocean_lat_deg'\] missing"):
        load_mission(dep, mission)


def test_provenance_carries_the_fetched_ocean_source(tmp_path):
    dep = tmp_path / "dep"
    mission = write_synthetic(dep, 2)
    assert "ocean_sha256" not in provenance(load_mission(dep, mission))
    write_json({"mission": mission, "sha256": "ad98e8", "request_key": "307a78",
                "source": {"name": "synthetic-coastal", "kind": "roms", "location": "synthetic", "path": ""}},
               dep / "ocean" / f"{mission}.json")
    prov = provenance(load_mission(dep, mission))
    assert prov["ocean_sha256"] == "ad98e8" and prov["ocean_kind"] == "roms" and prov["ocean_location"] == "synthetic"
    assert prov["ocean_source"] == "synthetic-coastal" and prov["ocean_synthetic"] == "true" and "ocean_path" not in prov


def test_enu_origin_skips_a_missing_first_fix(tmp_path):
    dep = tmp_path / "dep"
    mission = write_synthetic(dep, 3)
    path = dep / "replay" / f"{mission}.parquet"
    rep = read_table(path)
    rep.loc[0, ["start_lat_deg", "start_lon_deg"]] = np.nan  # flag no_start_fix
    write_table(rep, path, REPLAY.schema)
    g = mission_geometry(load_mission(dep, mission))
    assert (g.origin_lat_deg, g.origin_lon_deg) == (rep.start_lat_deg[1], rep.start_lon_deg[1])
    assert np.isfinite(g.track_enu_m).all()

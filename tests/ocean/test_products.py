"""Depth-level and CF current products through the same reader; depth averages; the
ocean-sample command."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
import xarray as xr

from pipeline.cli import main as cli_main
from pipeline.ocean import depth_averaged, open_reader, zoo
from pipeline.ocean.base import BELOW_BOTTOM, LAND, OK, OUTSIDE_SPACE
from tests.conftest import ROMS

T0 = np.datetime64("2009-04-22T00:00", "ns")
DEPTHS = np.array([0.0, 10.0, 25.0, 50.0, 100.0])


def _linear(t_h, lat, lon360, depth):
    """A field that bilinear / linear interpolation reproduces exactly."""
    u = 0.1 + 0.2 * (lon360 - 241.0) - 0.001 * depth + 0.01 * t_h
    v = -0.05 + 0.3 * (lat - 33.5) + 0.0005 * depth
    return u, v


@pytest.fixture(scope="module")
def depth_level(tmp_path_factory):
    lat = np.linspace(33.0, 34.0, 11)
    lon = np.linspace(240.5, 241.5, 11)  # 0-360 longitudes
    t_h = np.arange(3.0)
    T, D, LA, LO = np.meshgrid(t_h, DEPTHS, lat, lon, indexing="ij")
    u, v = _linear(T, LA, LO, D)
    land = (LA > 33.85) & (LO > 241.35)
    shallow = (LA < 33.15) & (D > 20)  # the bottom lies between 10 and 25 m there
    for a in (u, v):
        a[land | shallow] = -9999.0
    ds = xr.Dataset({"u": (("time", "depth", "lat", "lon"), u), "v": (("time", "depth", "lat", "lon"), v)},
                    coords={"time": ("time", t_h, {"units": "hours since 2009-04-22 00:00:00"}),
                            "depth": ("depth", DEPTHS, {"positive": "down"}), "lat": lat, "lon": lon})
    path = tmp_path_factory.mktemp("dl") / "ca3km_like.nc"
    ds.to_netcdf(path)
    return path


def test_depth_level_product_samples_exactly_with_either_longitude_convention(depth_level):
    r = open_reader(depth_level)
    assert r.attrs["kind"] == "depth_level"
    rng = np.random.default_rng(0)
    n = 2000
    lat, lon360, depth = rng.uniform(33.2, 33.8, n), rng.uniform(240.6, 241.3, n), rng.uniform(0, 100, n)
    t_h = rng.uniform(0, 2, n)
    times = T0 + (t_h * 3600e9).astype("timedelta64[ns]")
    want_u, want_v = _linear(t_h, lat, lon360, depth)
    for lon in (lon360, lon360 - 360.0):
        s = r.sample(times, lat, lon, depth)
        assert np.all(s.reason == OK)
        np.testing.assert_allclose(s.u_east_mps, want_u, atol=1e-9)
        np.testing.assert_allclose(s.v_north_mps, want_v, atol=1e-9)


def test_depth_level_land_bottom_and_outside(depth_level):
    r = open_reader(depth_level)
    s = r.sample(T0, [33.95, 33.05, 33.05, 33.5, 33.5, 35.0], [-118.55, -119.0, -119.0, -119.0, -119.0, -119.0],
                 [5.0, 5.0, 40.0, 100.0, 150.0, 5.0])
    assert list(s.reason) == [LAND, OK, BELOW_BOTTOM, OK, BELOW_BOTTOM, OUTSIDE_SPACE]
    assert r.coverage().max_depth_m == 100.0


def test_cf_product_found_by_standard_names(tmp_path):
    lat, lon = np.linspace(44.0, 45.0, 6), np.linspace(-125.0, -124.0, 6)
    LA, LO = np.meshgrid(lat, lon, indexing="ij")
    east = np.broadcast_to(0.1 * (LO + 124.5), (2, 6, 6)).copy()
    north = np.broadcast_to(0.2 * (LA - 44.5), (2, 6, 6)).copy()
    ds = xr.Dataset(
        {"sea_e": (("t", "y", "x"), east, {"standard_name": "surface_eastward_sea_water_velocity"}),
         "sea_n": (("t", "y", "x"), north, {"standard_name": "surface_northward_sea_water_velocity"})},
        coords={"t": ("t", [0.0, 60.0], {"standard_name": "time", "units": "minutes since 2024-10-17 01:00"}),
                "nav_lat": (("y", "x"), LA, {"standard_name": "latitude"}),
                "nav_lon": (("y", "x"), LO, {"standard_name": "longitude"})})
    path = tmp_path / "hfr_like.nc"
    ds.to_netcdf(path)
    r = open_reader(path)
    assert r.attrs["kind"] == "cf" and r.attrs["variables"] == ["sea_e", "sea_n"]
    s = r.sample(np.datetime64("2024-10-17T01:30", "ns"), 44.3, -124.2, 30.0)
    assert s.reason == OK
    assert s.u_east_mps == pytest.approx(0.1 * 0.3) and s.v_north_mps == pytest.approx(0.2 * -0.2)


def test_depth_average_of_a_linear_shear_is_its_mid_depth_value(depth_level):
    f = zoo.ShearedCurrent(u_surface_mps=0.3, v_surface_mps=-0.1, u_shear_per_s=-0.002, v_shear_per_s=0.001)
    s = depth_averaged(f, T0, [33.5, 33.6], [-119.0, -119.0], [60.0, 20.0])
    np.testing.assert_allclose(s.u_east_mps, [0.3 - 0.002 * 30, 0.3 - 0.002 * 10])
    np.testing.assert_allclose(s.v_north_mps, [-0.1 + 0.001 * 30, -0.1 + 0.001 * 10])
    r = open_reader(depth_level)
    d = depth_averaged(r, T0, [33.5, 33.05], [-119.0, -119.0], 60.0, n_depths=60)
    assert list(d.reason) == [OK, BELOW_BOTTOM]
    assert d.u_east_mps[0] == pytest.approx(_linear(0.0, 33.5, 241.0, 30.0)[0], abs=1e-9)


def test_ocean_sample_command(tmp_path, capsys):
    r = open_reader(ROMS / "txla_subset_61x61.nc")
    pts = pd.DataFrame({"time_utc": ["2009-11-19T13:00:00Z", "2009-11-19T14:30:00Z", "2010-01-01T00:00:00Z"],
                        "lat_deg": [r.grid.lat[20, 30]] * 3, "lon_deg": [r.grid.lon[20, 30] + 0.001] * 3,
                        "depth_m": [3.0, 20.0, 3.0], "note": ["a", "b", "c"]})
    src, out = tmp_path / "pts.csv", tmp_path / "out.csv"
    pts.to_csv(src, index=False)
    assert cli_main(["ocean-sample", str(ROMS / "txla_subset_61x61.nc"), str(src), str(out)]) == 0
    got = pd.read_csv(out)
    assert list(got.columns) == [*pts.columns, "u_east_mps", "v_north_mps", "reason"]
    want = r.sample(pd.to_datetime(pts.time_utc).dt.tz_localize(None).to_numpy("datetime64[ns]"),
                    pts.lat_deg.to_numpy(), pts.lon_deg.to_numpy(), pts.depth_m.to_numpy())
    np.testing.assert_allclose(got.u_east_mps, want.u_east_mps, equal_nan=True)
    assert list(got.reason) == ["ok", "ok", "outside_time"]
    pts.drop(columns="depth_m").to_csv(src, index=False)
    assert cli_main(["ocean-sample", str(ROMS / "txla_subset_61x61.nc"), str(src), str(out)]) == 2
    assert "missing column(s) ['depth_m']" in capsys.readouterr().err


@pytest.mark.parametrize("text, words", [
    ("time_utc,lat_deg,lon_deg,depth_m\n2009-11-19T13:00Z,north,-93.0,3\n", "must be numbers"),
    ('time_utc,lat_deg\n"2009-11-19,28.5\n', "not a readable CSV"),
])
def test_ocean_sample_bad_points_are_clear_errors(tmp_path, capsys, text, words):
    src = tmp_path / "pts.csv"
    src.write_text(text)
    assert cli_main(["ocean-sample", str(ROMS / "txla_subset_61x61.nc"), str(src), str(tmp_path / "o.csv")]) == 2
    err = capsys.readouterr().err
    assert words in err and str(src) in err and "Traceback" not in err
    assert not (tmp_path / "o.csv").exists()

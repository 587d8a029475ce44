"""Analytic fields written by the generator (angle != 0 and varying, Vtransform 1 and 2) and read
back: sampled currents equal the analytic ones to 1e-3 m/s inside the domain."""

from __future__ import annotations

import netCDF4
import numpy as np
import pytest

from pipeline import geo
from pipeline.ocean import open_reader, write_roms, zoo
from pipeline.ocean.base import LAND, OK, OUTSIDE_SPACE, OUTSIDE_TIME

EPOCH = np.datetime64("2009-04-01T00:00", "ns")
TIMES = EPOCH + np.arange(4) * np.timedelta64(1, "h")
BOX = dict(lat_range=(33.2, 33.8), lon_range=(-118.8, -118.2))
FIELDS = {
    "uniform": zoo.UniformCurrent(u_east_mps=0.3, v_north_mps=-0.2, epoch=EPOCH),
    "sheared": zoo.ShearedCurrent(u_surface_mps=0.3, v_surface_mps=0.1, u_shear_per_s=-0.002,
                                  v_shear_per_s=0.001, epoch=EPOCH),
    "eddy": zoo.RotatingEddy(center_lat_deg=33.5, center_lon_deg=-118.5, radius_m=20_000, max_speed_mps=0.3,
                             epoch=EPOCH),
    "tidal": zoo.TidalEllipse(mean_u_mps=0.1, mean_v_mps=0.05, semi_major_mps=0.1, semi_minor_mps=0.03,
                              inclination_deg=30, elevation_amplitude_m=1.0, epoch=EPOCH),
}


def _points(n=4000, seed=1):
    rng = np.random.default_rng(seed)
    lat, lon = rng.uniform(33.25, 33.75, n), rng.uniform(-118.75, -118.25, n)
    return lat, lon, rng


@pytest.fixture(scope="module", params=[(1, 1), (2, 4)], ids=["Vtransform1", "Vtransform2"])
def generated(request, tmp_path_factory):
    vt, vs = request.param
    d = tmp_path_factory.mktemp(f"vt{vt}")
    return vt, {k: write_roms(d / f"{k}.nc", f, times=TIMES, vtransform=vt, vstretching=vs, n_levels=20,
                              resolution_m=1000, angle_deg=35, bathymetry=200.0, hc_m=10.0, **BOX)
                for k, f in FIELDS.items()}


def test_file_is_roms_shaped_with_rotated_grid(generated):
    vt, paths = generated
    with netCDF4.Dataset(paths["uniform"]) as nc:
        assert int(nc["Vtransform"][:]) == vt and "synthetic" in nc.ncattrs()
        ny, nx = nc["lat_rho"].shape
        assert nc["u"].shape[2:] == (ny, nx - 1) and nc["v"].shape[2:] == (ny - 1, nx)
        angle, lat, lon = nc["angle"][:], nc["lat_rho"][:], nc["lon_rho"][:]
        assert nc["ocean_time"].units.startswith("seconds since")
    assert np.ptp(angle) > np.deg2rad(5) and abs(np.rad2deg(angle.mean()) - 35) < 2
    _, bearing = geo.inverse(lat[:, :-1], lon[:, :-1], lat[:, 1:], lon[:, 1:])
    geometric = np.deg2rad(geo.wrap180(90 - bearing))
    assert np.abs(geometric - 0.5 * (angle[:, 1:] + angle[:, :-1])).max() < 1e-3
    r = open_reader(paths["uniform"])
    assert r.synthetic and r.attrs["vtransform"] == vt
    np.testing.assert_array_equal(r.times, TIMES)


@pytest.mark.parametrize("name", ["uniform", "eddy", "tidal"])
def test_sampled_equals_analytic_at_snapshot_times(generated, name):
    _, paths = generated
    lat, lon, rng = _points()
    depth = rng.uniform(0, 150, lat.size)
    t = TIMES[rng.integers(0, TIMES.size, lat.size)]
    got, want = open_reader(paths[name]).sample(t, lat, lon, depth), FIELDS[name].sample(t, lat, lon, depth)
    assert np.all(got.reason == OK)
    err = np.hypot(got.u_east_mps - want.u_east_mps, got.v_north_mps - want.v_north_mps)
    assert err.max() < 1e-3


def test_sheared_current_linear_in_depth_between_levels(generated):
    _, paths = generated
    lat, lon, rng = _points()
    reader = open_reader(paths["sheared"])
    ny, nx = reader.grid.shape
    z = reader.column_z_m(0, ny // 2, nx // 2)  # flat bottom, no zeta: the same levels everywhere
    depth = rng.uniform(-z[-1], -z[0], lat.size)  # between the top and the bottom rho levels
    t = TIMES[0] + rng.uniform(0, 3 * 3600, lat.size).astype("timedelta64[s]")
    got, want = reader.sample(t, lat, lon, depth), FIELDS["sheared"].sample(t, lat, lon, depth)
    assert np.all(got.reason == OK)
    assert np.abs(got.u_east_mps - want.u_east_mps).max() < 1e-3
    assert np.abs(got.v_north_mps - want.v_north_mps).max() < 1e-3


def test_time_interpolation_is_linear_between_snapshots(generated):
    _, paths = generated
    lat, lon, rng = _points(1000)
    frac = rng.uniform(0, 1, lat.size)
    t = TIMES[1] + (frac * 3600e9).astype("timedelta64[ns]")
    f = FIELDS["tidal"]
    a, b = f.sample(TIMES[1], lat, lon, 5.0), f.sample(TIMES[2], lat, lon, 5.0)
    got = open_reader(paths["tidal"]).sample(t, lat, lon, 5.0)
    np.testing.assert_allclose(got.u_east_mps, a.u_east_mps + frac * (b.u_east_mps - a.u_east_mps), atol=1e-3)
    np.testing.assert_allclose(got.v_north_mps, a.v_north_mps + frac * (b.v_north_mps - a.v_north_mps), atol=1e-3)


def test_outside_coverage_land_and_bottom_are_nan_with_reasons(tmp_path):
    coast = zoo.StraightCoast(33.1, -118.3, 33.9, -118.6)  # land to the right: east
    f = FIELDS["uniform"]
    p = write_roms(tmp_path / "coast.nc", f, times=TIMES, n_levels=6, resolution_m=2000, coast=coast, **BOX)
    r = open_reader(p)
    t0 = TIMES[0]
    s = r.sample([t0 - np.timedelta64(1, "s"), TIMES[-1] + np.timedelta64(1, "s"), t0, t0, t0],
                 [33.5, 33.5, 35.0, 33.4, 33.5], [-118.7, -118.7, -118.5, -118.3, -118.7], [5, 5, 5, 5, 5])
    assert list(s.reason) == [OUTSIDE_TIME, OUTSIDE_TIME, OUTSIDE_SPACE, LAND, OK]
    assert np.isnan(s.u_east_mps[:4]).all() and s.u_east_mps[4] == pytest.approx(0.3, abs=1e-4)
    deep = r.sample(t0, 33.5, -118.75, 1e4)
    assert deep.reason == 4 and np.isnan(deep.u_east_mps)  # below the bottom: never clamped


def test_correlated_error_field_statistics_and_determinism():
    e = zoo.CorrelatedError(rms_mps=0.05, length_scale_m=10_000, time_scale_s=86_400, seed=3, n_modes=512)
    rng = np.random.default_rng(0)
    lat, lon = rng.uniform(32, 35, 4000), rng.uniform(-121, -116, 4000)
    s = e.sample(EPOCH, lat, lon, 0.0)
    assert np.std(s.u_east_mps) == pytest.approx(0.05, rel=0.15)
    assert abs(np.mean(s.v_north_mps)) < 0.01
    again = zoo.CorrelatedError(rms_mps=0.05, length_scale_m=10_000, time_scale_s=86_400, seed=3, n_modes=512)
    np.testing.assert_array_equal(again.sample(EPOCH, lat, lon, 0.0).u_east_mps, s.u_east_mps)
    near = e.sample(EPOCH, lat + 0.001, lon, 0.0)  # ~110 m apart: strongly correlated
    assert np.corrcoef(s.u_east_mps, near.u_east_mps)[0, 1] > 0.99


def test_a_gap_between_snapshots_is_not_interpolated(tmp_path):
    hours = EPOCH + np.array([0, 1, 2, 4, 5]) * np.timedelta64(1, "h")  # the 03:00 snapshot is missing
    r = open_reader(write_roms(tmp_path / "gap.nc", FIELDS["uniform"], times=hours, n_levels=4, **BOX))
    t = [hours[0] + np.timedelta64(30, "m"), hours[2] + np.timedelta64(1, "h"), hours[2], hours[3]]
    assert list(r.sample(t, 33.5, -118.5, 5.0).reason) == [OK, OUTSIDE_TIME, OK, OK]


@pytest.mark.parametrize("vstretching", [1, 2, 3, 4])
def test_stretching_curves_and_levels_from_parameters(tmp_path, vstretching):
    from pipeline.ocean.vertical import s_levels, stretching

    c = stretching(s_levels(20, w=True), vstretching, 5.0, 0.4)
    assert c[0] == pytest.approx(-1.0, abs=1e-6) and c[-1] == pytest.approx(0.0, abs=1e-6)
    assert np.all(np.diff(c) > 0)
    p = write_roms(tmp_path / "vs.nc", FIELDS["uniform"], times=TIMES[:2], vstretching=vstretching, n_levels=8,
                   resolution_m=3000, bathymetry=lambda lat, lon: 100 + 2000 * (lat - 33.2), **BOX)
    import xarray as xr

    with_cs = open_reader(p)
    from_params = open_reader(xr.open_dataset(p, decode_times=False).drop_vars("Cs_r"))
    assert from_params.attrs["assumed"] == {}  # Vstretching, theta_s, theta_b are in the file
    j, i = (s // 2 for s in with_cs.grid.shape)
    np.testing.assert_allclose(from_params.column_z_m(0, j, i), with_cs.column_z_m(0, j, i), atol=1e-9)

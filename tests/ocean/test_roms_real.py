"""The ROMS reader on the real files of ../shared/data/roms (TXLA Vtransform 1, WCOFS surface)."""

from __future__ import annotations

import netCDF4
import numpy as np
import pytest
import xarray as xr

from pipeline import geo
from pipeline.ocean import open_reader
from pipeline.ocean.base import LAND, OK
from tests.conftest import ROMS

TXLA = ROMS / "txla_subset_61x61.nc"
WCOFS = ROMS / "wcofs_subset.nc"


@pytest.fixture(scope="module")
def txla():
    with netCDF4.Dataset(TXLA) as nc:
        nc.set_auto_mask(False)
        raw = {k: nc[k][:] for k in ("u", "v", "zeta", "h", "angle", "mask_rho", "mask_u", "mask_v", "Cs_r",
                                     "s_rho", "hc", "Vtransform", "lat_rho", "lon_rho")}
    return open_reader(TXLA), raw


def test_times_decode_to_documented_dates(txla):
    reader, _ = txla
    assert list(reader.times) == [np.datetime64("2009-11-19T12:00", "ns"), np.datetime64("2009-11-19T16:00", "ns")]
    w = open_reader(WCOFS)
    assert w.times[0] == np.datetime64("2024-10-17T01:00", "ns")  # 277520400 s since 2016-01-01
    assert np.all(np.diff(w.times) == np.timedelta64(1, "h"))


def test_column_depths_match_vtransform1_formula(txla):
    reader, raw = txla
    assert int(raw["Vtransform"]) == 1 and reader.vertical.vtransform == 1
    j, i = np.argwhere(raw["mask_rho"] > 0)[100]
    h, zeta, hc = raw["h"][j, i], raw["zeta"][1, j, i], float(raw["hc"])
    z0 = hc * raw["s_rho"] + (h - hc) * raw["Cs_r"]          # ROMS Vtransform 1
    expected = z0 + zeta * (1.0 + z0 / h)
    np.testing.assert_allclose(reader.column_z_m(1, j, i), expected, rtol=0, atol=1e-9)
    assert expected[0] > -h and expected[-1] < zeta


def test_angle_agrees_with_grid_geometry(txla):
    _, raw = txla
    lat, lon = raw["lat_rho"], raw["lon_rho"]
    _, bearing = geo.inverse(lat[:, :-1], lon[:, :-1], lat[:, 1:], lon[:, 1:])
    geometric = np.deg2rad(geo.wrap180(90.0 - bearing))
    file_angle = 0.5 * (raw["angle"][:, :-1] + raw["angle"][:, 1:])
    assert np.abs(file_angle).max() > 0.3  # a strongly rotated grid
    # the grid was built in a map projection: its angle and the WGS84 geodesics agree to < 1 deg
    assert np.abs(geo.wrap180(np.rad2deg(geometric - file_angle))).max() < 1.0
    assert np.abs(geo.wrap180(np.rad2deg(geometric - file_angle))).mean() < 0.5


def test_current_at_a_rho_point_is_destaggered_and_rotated(txla):
    reader, raw = txla
    m = raw["mask_rho"] > 0
    full = m[2:-2, 2:-2] & m[1:-3, 2:-2] & m[3:-1, 2:-2] & m[2:-2, 1:-3] & m[2:-2, 3:-1]
    jj, ii = np.argwhere(full)[[5, 500, 1500]].T + 2
    k, lev = 0, 25
    for j, i in zip(jj, ii):
        u_rho = 0.5 * (raw["u"][k, lev, j, i - 1] + raw["u"][k, lev, j, i])
        v_rho = 0.5 * (raw["v"][k, lev, j - 1, i] + raw["v"][k, lev, j, i])
        a = raw["angle"][j, i]
        z = reader.column_z_m(k, j, i)[lev]
        s = reader.sample(reader.times[k], raw["lat_rho"][j, i], raw["lon_rho"][j, i], raw["zeta"][k, j, i] - z)
        assert s.reason == OK
        assert s.u_east_mps == pytest.approx(u_rho * np.cos(a) - v_rho * np.sin(a), abs=1e-5)
        assert s.v_north_mps == pytest.approx(u_rho * np.sin(a) + v_rho * np.cos(a), abs=1e-5)


def test_current_inside_a_cell_between_levels_matches_a_per_point_reference(txla):
    """Bilinear at constant s in the cell, linear in z between the two levels around the point,
    with the levels' z from the point's own h and zeta: recomputed point by point here with
    np.interp, against the sampler's compiled bracket and interpolation."""
    reader, raw = txla
    m, lat, lon = raw["mask_rho"] > 0, raw["lat_rho"], raw["lon_rho"]
    hc, k = float(raw["hc"]), 1
    rng = np.random.default_rng(11)
    cells = np.argwhere(m[1:-2, 1:-2] & m[1:-2, 2:-1] & m[2:-1, 1:-2] & m[2:-1, 2:-1]) + 1
    checked = 0
    for j, i in cells[rng.choice(len(cells), 40, replace=False)]:
        fy, fx = rng.uniform(0.05, 0.95, 2)
        w = np.array([(1 - fy) * (1 - fx), (1 - fy) * fx, fy * (1 - fx), fy * fx])
        corners = [(j, i), (j, i + 1), (j + 1, i), (j + 1, i + 1)]

        def bil(a):
            return sum(wc * a[..., cj, ci] for wc, (cj, ci) in zip(w, corners))

        def east_north(cj, ci):  # land faces count as 0 (their file values are fill values)
            u = np.where(raw["mask_u"][cj, [ci - 1, ci]] > 0, raw["u"][k, :, cj, [ci - 1, ci]].T, 0.0)
            v = np.where(raw["mask_v"][[cj - 1, cj], ci] > 0, raw["v"][k, :, [cj - 1, cj], ci].T, 0.0)
            u_rho, v_rho = u.mean(axis=1), v.mean(axis=1)
            a = raw["angle"][cj, ci]
            return u_rho * np.cos(a) - v_rho * np.sin(a), u_rho * np.sin(a) + v_rho * np.cos(a)

        cols = [east_north(cj, ci) for cj, ci in corners]
        u_lev = sum(wc * c[0] for wc, c in zip(w, cols))
        v_lev = sum(wc * c[1] for wc, c in zip(w, cols))
        h, zeta = bil(raw["h"]), bil(raw["zeta"][k])
        z0 = hc * raw["s_rho"] + (h - hc) * raw["Cs_r"]  # Vtransform 1, bottom first
        z = z0 + zeta * (1.0 + z0 / h)
        depth = zeta - rng.uniform(z[0], z[-1])
        s = reader.sample(reader.times[k], bil(lat), bil(lon), depth)
        assert s.reason == OK
        assert s.u_east_mps == pytest.approx(np.interp(zeta - depth, z, u_lev), abs=2e-6)
        assert s.v_north_mps == pytest.approx(np.interp(zeta - depth, z, v_lev), abs=2e-6)
        checked += 1
    assert checked == 40


def test_land_is_nan_even_when_the_file_has_finite_values_there(txla):
    reader, raw = txla
    land = np.argwhere(raw["mask_rho"] == 0)[::50]
    lat, lon = raw["lat_rho"][tuple(land.T)], raw["lon_rho"][tuple(land.T)]
    s = reader.sample(reader.times[0], lat, lon, 1.0)
    assert np.all(s.reason == LAND) and np.all(np.isnan(s.u_east_mps))
    ds = xr.open_dataset(TXLA, decode_times=False)
    poisoned = ds.assign(u=ds.u.fillna(5.0), v=ds.v.fillna(5.0))  # land decoded as a finite current
    s2 = open_reader(poisoned).sample(reader.times[0], lat, lon, 1.0)
    assert np.all(s2.reason == LAND)
    water = np.argwhere(raw["mask_rho"] > 0)[::97]
    args = (reader.times[0], raw["lat_rho"][tuple(water.T)] + 1e-4, raw["lon_rho"][tuple(water.T)], 2.0)
    a, b = reader.sample(*args), open_reader(poisoned).sample(*args)
    np.testing.assert_array_equal(a.reason, b.reason)
    np.testing.assert_allclose(a.u_east_mps, b.u_east_mps, equal_nan=True)


def test_wcofs_surface_currents_rotated_and_masked():
    w = open_reader(WCOFS)
    with netCDF4.Dataset(WCOFS) as nc:
        nc.set_auto_mask(False)
        u, v, a = nc["u_sur"][2], nc["v_sur"][2], nc["angle"][:]
        lat, lon, mask = nc["lat_rho"][:], nc["lon_rho"][:], nc["mask_rho"][:]
    j, i = 30, 18
    assert mask[j - 1:j + 2, i - 1:i + 2].all()
    ur, vr = 0.5 * (u[j, i - 1] + u[j, i]), 0.5 * (v[j - 1, i] + v[j, i])
    s = w.sample(w.times[2], lat[j, i], lon[j, i], [0.0, 50.0])
    np.testing.assert_allclose(s.u_east_mps, ur * np.cos(a[j, i]) - vr * np.sin(a[j, i]), atol=1e-6)
    np.testing.assert_allclose(s.v_north_mps, ur * np.sin(a[j, i]) + vr * np.cos(a[j, i]), atol=1e-6)
    assert "depth" in w.attrs["assumed"]  # surface currents used at all depths: said so
    jl, il = np.argwhere(mask[2:-2, 2:-2] == 0)[0] + 2
    assert w.sample(w.times[0], lat[jl, il], lon[jl, il], 0.0).reason == LAND


def test_missing_parameters_are_assumed_and_said_or_refused(caplog):
    from pipeline.errors import ConfigError

    ds = xr.open_dataset(TXLA, decode_times=False)
    with caplog.at_level("WARNING"):
        r = open_reader(ds.drop_vars("Vtransform"))
    assert r.attrs["assumed"]["Vtransform"] == 1 and "Vtransform missing" in caplog.text
    r2 = open_reader(ds.drop_vars("Vtransform"), options={"Vtransform": 1})
    assert r2.attrs["assumed"] == {"Vtransform": 1}
    with pytest.raises(ConfigError, match="'theta_s' is missing"):
        open_reader(ds.drop_vars("Cs_r"))
    with pytest.raises(ConfigError, match="no 'units'"):
        open_reader(ds.assign(ocean_time=ds.ocean_time.assign_attrs(units="")))

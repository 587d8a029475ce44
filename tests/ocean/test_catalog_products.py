"""Every real ocean product of ``catalog/ocean/`` read through its own entry with only the location
swapped to a small local file the test writes with that product's layout (variable and dimension
names, attributes, packing, fill values, time units, longitude convention, vertical coordinate).
The fields written are known in closed form (uniform or linear in depth), so the sampled currents
are checked against the values put in, not against the reader."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import netCDF4
import numpy as np
import pandas as pd
import pytest
import xarray as xr

from pipeline import io
from pipeline.ocean import fetch, open_fetched
from pipeline.ocean.base import OK
from pipeline.ocean.generator import write_roms
from pipeline.ocean.spec import spec_from_argument
from pipeline.ocean.zoo import UniformCurrent
from pipeline.run.catalog import ROOT
from pipeline.schema import SEGMENTS
from tests.ocean.test_fetch import _segments

CATALOG = ROOT / "catalog" / "ocean"
MISSION = "g-2020-001-0"


def _linear_u(depth_m):
    """The depth-level look-alikes' current: u grows linearly with depth (exact between levels)."""
    return 0.20 + 0.002 * np.asarray(depth_m, float), -0.10 + 0.001 * np.asarray(depth_m, float)


def _through_entry(tmp_path: Path, entry: str, location: str, path: Path | str, t0: pd.Timestamp,
                   a: tuple[float, float], b: tuple[float, float], **replace):
    """Fetch one 2 h segment a -> b through ``entry`` with location/path swapped; the reader back."""
    spec = spec_from_argument(str(CATALOG / entry))
    local = dataclasses.replace(spec, location=location, path=str(path), **replace)
    assert (local.name, local.kind, local.margin_deg) == (spec.name, spec.kind, spec.margin_deg)
    dep = tmp_path / "dep"
    io.write_table(_segments(MISSION, [(t0, 2.0, a, b)]), dep / "segments" / f"{MISSION}.parquet", SEGMENTS.schema)
    fetch(dep, local, tmp_path / "cache")
    record = io.read_json(dep / "ocean" / f"{MISSION}.json")
    assert [s["error"] for s in record["segments"]] == [""], record["segments"]
    return open_fetched(dep, MISSION), record


def _depth_level_file(path: Path, *, lat, lon, depth, times_num, time_units, names, packed, fill,
                      lon_convention_360: bool, attrs=None, land=None):
    """A (time, depth, lat, lon) product with u/v from :func:`_linear_u`; ``land``: (j, i) cells NaN."""
    u, v = _linear_u(depth)
    shape = (len(times_num), len(depth), len(lat), len(lon))
    uu = np.broadcast_to(u[None, :, None, None], shape).copy()
    vv = np.broadcast_to(v[None, :, None, None], shape).copy()
    if land is not None:
        uu[:, :, land[0], land[1]] = np.nan
        vv[:, :, land[0], land[1]] = np.nan
    with netCDF4.Dataset(path, "w") as ds:
        for n, k in (("time", None), (names["depth"], len(depth)), (names["lat"], len(lat)), (names["lon"], len(lon))):
            ds.createDimension(n, k)
        t = ds.createVariable("time", "f8", ("time",))
        t.units, t.calendar, t.standard_name = time_units, "gregorian", "time"
        t[:] = times_num
        d = ds.createVariable(names["depth"], "f8", (names["depth"],))
        d.units, d.positive, d.standard_name = "m", "down", "depth"
        d[:] = depth
        la = ds.createVariable(names["lat"], "f8", (names["lat"],))
        la.units, la.standard_name = "degrees_north", "latitude"
        la[:] = lat
        lo = ds.createVariable(names["lon"], "f8", (names["lon"],))
        lo.units, lo.standard_name = "degrees_east", "longitude"
        lo[:] = np.mod(lon, 360.0) if lon_convention_360 else lon
        dims = ("time", names["depth"], names["lat"], names["lon"])
        for name, std, data in ((names["u"], "eastward_sea_water_velocity", uu),
                                (names["v"], "northward_sea_water_velocity", vv)):
            if packed:
                var = ds.createVariable(name, "i2", dims, fill_value=np.int16(fill))
                var.scale_factor, var.add_offset = np.float32(packed), np.float32(0.0)
                var.missing_value = np.int16(fill)
            else:
                var = ds.createVariable(name, "f4", dims, fill_value=np.float32(fill))
            var.units, var.standard_name = "m/s", std
            var[:] = np.ma.masked_array(np.nan_to_num(data), mask=np.isnan(data))
        for k, val in (attrs or {}).items():
            ds.setncattr(k, val)
    return path


def _assert_linear(reader, t, lat, lon, depths, tol):
    s = reader.sample(np.full(len(depths), np.datetime64(t.tz_localize(None), "ns")), np.full(len(depths), lat),
                      np.full(len(depths), lon), np.asarray(depths, float))
    u, v = _linear_u(depths)
    assert (s.reason == OK).all(), s.reason_names()
    np.testing.assert_allclose(s.u_east_mps, u, atol=tol)
    np.testing.assert_allclose(s.v_north_mps, v, atol=tol)


def test_hycom_gofs31_packed_shorts_0_360_hours_since_2000(tmp_path):
    # GLBy0.08: lon 0..359.92 every 0.08 deg, lat every 0.04 deg, z-levels, water_u/v shorts
    lat = 32.0 + 0.04 * np.arange(16)
    lon = 241.6 + 0.08 * np.arange(12)                       # 118.4 W .. 117.52 W, as 0-360
    depth = np.array([0.0, 2, 4, 6, 8, 10, 12, 15, 20, 25, 30, 35, 40, 45, 50, 60, 70, 80, 90, 100])
    t0 = pd.Timestamp("2021-03-01T00:00", tz="UTC")
    hours = (t0 - pd.Timestamp("2000-01-01", tz="UTC")) / pd.Timedelta(hours=1) + 3.0 * np.arange(-1, 4)
    path = _depth_level_file(tmp_path / "uv3z.nc", lat=lat, lon=lon, depth=depth, times_num=hours,
                             time_units="hours since 2000-01-01 00:00:00",
                             names={"depth": "depth", "lat": "lat", "lon": "lon", "u": "water_u", "v": "water_v"},
                             packed=0.001, fill=-30000, lon_convention_360=True, land=(slice(0, 2), slice(0, 2)),
                             attrs={"Conventions": "CF-1.4", "institution": "Naval Oceanographic Office",
                                    "source": "HYCOM archive file"})
    raw = xr.open_dataset(path, mask_and_scale=False)
    assert raw["water_u"].dtype == np.int16 and raw["water_u"].attrs["scale_factor"] == np.float32(0.001)
    a, b = (32.25, -118.10), (32.35, -118.00)
    reader, record = _through_entry(tmp_path, "hycom-gofs31.toml", "file", path, t0, a, b)
    assert pd.Timestamp(record["time_coverage"][0]) == t0.tz_localize(None)  # hours since 2000 decoded
    _assert_linear(reader, t0 + pd.Timedelta(hours=1), 32.3, -118.05, [0.0, 5.0, 37.5, 60.0], tol=1.5e-3)
    land = reader.sample(np.array([np.datetime64("2021-03-01T01:00", "ns")]), [32.01], [-118.39], [5.0])
    assert land.reason[0] != OK and np.isnan(land.u_east_mps[0])


def test_copernicus_global_physics_float_nan_fill_minus180(tmp_path):
    # cmems_mod_glo_phy-cur_anfc_0.083deg_PT6H-i: uo/vo float32, latitude/longitude, 1/12 deg, 6-hourly
    lat = 43.0 + np.arange(14) / 12.0
    lon = -9.5 + np.arange(14) / 12.0
    depth = np.array([0.494025, 1.541375, 2.645669, 3.819495, 5.078224, 6.440614, 7.92956, 9.572997,
                      11.405, 13.46714, 15.81007, 18.49556, 21.59882, 25.21141, 29.44473, 34.43415, 40.34405])
    t0 = pd.Timestamp("2024-06-10T06:00", tz="UTC")
    secs = (t0 - pd.Timestamp("1970-01-01", tz="UTC")) / pd.Timedelta(seconds=1) + 21600.0 * np.arange(-1, 3)
    path = _depth_level_file(tmp_path / "cmems.nc", lat=lat, lon=lon, depth=depth, times_num=secs,
                             time_units="seconds since 1970-01-01 00:00:00",
                             names={"depth": "depth", "lat": "latitude", "lon": "longitude", "u": "uo", "v": "vo"},
                             packed=None, fill=np.nan, lon_convention_360=False, land=(slice(12, 14), slice(12, 14)),
                             attrs={"Conventions": "CF-1.8", "source": "MOI GLO12", "institution": "Mercator Ocean"})
    a, b = (43.40, -9.10), (43.50, -9.00)
    reader, _ = _through_entry(tmp_path, "copernicus-glo-phy.toml", "file", path, t0, a, b)
    _assert_linear(reader, t0 + pd.Timedelta(hours=1), 43.45, -9.05, [0.494025, 3.0, 20.0, 35.0], tol=1e-5)


def test_copernicus_entry_says_how_to_get_the_toolbox():
    try:
        import copernicusmarine  # noqa: F401
    except ImportError:
        from pipeline.errors import ConfigError
        from pipeline.ocean.open import open_copernicus

        with pytest.raises(ConfigError, match=r"glider-replay\[copernicus\]"):
            open_copernicus(spec_from_argument(str(CATALOG / "copernicus-glo-phy.toml")).path)
    else:
        pytest.skip("the toolbox is installed: the entry needs network and credentials")


def test_jpl_scb_daily_forecasts_overlapping_0_360_through_the_template(tmp_path):
    # las/scb_fcst_YYYYMMDD03.nc: one 72 h forecast a day, u/v on (time, depth, lat, lon), lon 0-360
    lat = 33.3 + 0.03 * np.arange(14)
    lon = 241.4 + 0.036 * np.arange(14)
    depth = np.array([0.0, 5, 10, 15, 20, 30, 40, 50, 75, 100])
    days = [pd.Timestamp("2009-04-21", tz="UTC"), pd.Timestamp("2009-04-22", tz="UTC")]
    for day in days:
        origin = day + pd.Timedelta(hours=13)
        _depth_level_file(tmp_path / f"scb_fcst_{day:%Y%m%d}03.nc", lat=lat, lon=lon, depth=depth,
                          times_num=np.arange(-10.0, 62.0), time_units=f"hour since {origin:%Y-%m-%d} 13:00:00",
                          names={"depth": "depth", "lat": "lat", "lon": "lon", "u": "u", "v": "v"},
                          packed=None, fill=-9999.0, lon_convention_360=True)
    t0 = pd.Timestamp("2009-04-22T01:00", tz="UTC")
    a, b = (33.50, -118.40), (33.56, -118.30)
    reader, record = _through_entry(tmp_path, "jpl-scb-roms.toml", "template",
                                    tmp_path / "scb_fcst_{time:%Y%m%d}03.nc", t0, a, b)
    assert len(record["paths"]) == 2  # both days' files were opened, their overlap kept once
    _assert_linear(reader, t0 + pd.Timedelta(minutes=30), 33.53, -118.35, [0.0, 12.5, 45.0], tol=1e-5)


def _ofs_roms(path: Path, *, t0, times_units: str, n_levels: int, theta_s: float, theta_b: float, hc: float,
              lat_range, lon_range, field: UniformCurrent, step_h: float = 1.0):
    """A ROMS look-alike of an OFS / DOPPIO history file: native C-grid with Vtransform 2 /
    Vstretching 4, float32 u/v with a 1e37 _FillValue on land, ocean_time in the product's units."""
    times = np.array([np.datetime64((t0 + pd.Timedelta(hours=step_h * k)).tz_localize(None), "ns")
                      for k in range(-1, 5)])
    gen = tmp = path.with_suffix(".gen.nc")
    write_roms(gen, field, lat_range=lat_range, lon_range=lon_range, times=times, vtransform=2, vstretching=4,
               n_levels=n_levels, theta_s=theta_s, theta_b=theta_b, hc_m=hc, resolution_m=1500,
               coast=lambda la, lo: la > lat_range[0] + 0.85 * (lat_range[1] - lat_range[0]))
    ds = xr.open_dataset(gen, decode_times=False)
    base = pd.Timestamp(times_units.split(" since ")[1], tz="UTC")
    unit_s = {"seconds": 1.0, "hours": 3600.0}[times_units.split(" ")[0]]
    secs = (times - np.datetime64(base.tz_localize(None), "ns")) / np.timedelta64(1, "s")
    ds = ds.assign_coords(ocean_time=("ocean_time", secs / unit_s,
                                      {"long_name": "time since initialization", "units": times_units,
                                       "calendar": "gregorian", "field": "time, scalar, series"}))
    enc = {}
    for name, mask in (("u", "mask_u"), ("v", "mask_v")):
        ds[name] = ds[name].where(ds[mask] > 0)
        enc[name] = {"dtype": "float32", "_FillValue": np.float32(1e37)}
    ds.to_netcdf(path, encoding=enc)
    ds.close()
    tmp.unlink()
    return path


@pytest.mark.parametrize("entry, units, n, theta, hc, lat_range, lon_range", [
    # CBOFS: 20 levels, theta_s 8, theta_b 4, hc 5 m; ocean_time seconds since 2016-01-01
    ("noaa-cbofs.toml", "seconds since 2016-01-01 00:00:00", 20, (8.0, 4.0), 5.0, (37.0, 37.25), (-76.2, -75.9)),
    # WCOFS: 40 levels, theta_s 8, theta_b 3, hc 25 m
    ("noaa-wcofs.toml", "seconds since 2016-01-01 00:00:00", 40, (8.0, 3.0), 25.0, (44.0, 44.3), (-124.6, -124.25)),
    # DOPPIO: 40 levels, theta_s 7, theta_b 2, hc 250 m; ocean_time hours since 2017-11-01
    ("rutgers-doppio.toml", "hours since 2017-11-01 00:00:00", 40, (7.0, 2.0), 250.0, (39.0, 39.3), (-73.0, -72.6)),
])
def test_roms_products_native_grid_through_their_entry(tmp_path, entry, units, n, theta, hc, lat_range, lon_range):
    field = UniformCurrent(name="u", u_east_mps=0.12, v_north_mps=-0.07)
    t0 = pd.Timestamp("2024-10-17T01:00", tz="UTC")
    path = _ofs_roms(tmp_path / "fields.nc", t0=t0, times_units=units, n_levels=n, theta_s=theta[0],
                     theta_b=theta[1], hc=hc, lat_range=lat_range, lon_range=lon_range, field=field)
    with netCDF4.Dataset(path) as raw:
        assert raw["ocean_time"].units == units and raw["u"].dtype == np.float32
        assert np.isclose(raw["u"]._FillValue, 1e37) and int(raw["Vtransform"][...]) == 2
    la = lat_range[0] + 0.3 * (lat_range[1] - lat_range[0])
    lo0, lo1 = lon_range[0] + 0.3 * (lon_range[1] - lon_range[0]), lon_range[0] + 0.6 * (lon_range[1] - lon_range[0])
    reader, _ = _through_entry(tmp_path, entry, "file", path, t0, (la, lo0), (la + 0.02, lo1))
    s = reader.sample(np.full(3, np.datetime64(t0.tz_localize(None) + np.timedelta64(30, "m"), "ns")),
                      np.full(3, la + 0.01), np.full(3, 0.5 * (lo0 + lo1)), np.array([1.0, 5.0, 9.0]))
    assert (s.reason == OK).all(), s.reason_names()
    np.testing.assert_allclose(s.u_east_mps, 0.12, atol=2e-4)   # the generator quantises to 1e-4
    np.testing.assert_allclose(s.v_north_mps, -0.07, atol=2e-4)
    land = reader.sample(np.array([np.datetime64(t0.tz_localize(None), "ns")]), [lat_range[1] - 0.01],
                         [0.5 * (lo0 + lo1)], [1.0])
    assert land.reason[0] != OK


def test_every_remote_entry_of_the_catalog_has_its_look_alike_here():
    tested = {"hycom-gofs31.toml", "copernicus-glo-phy.toml", "jpl-scb-roms.toml", "noaa-cbofs.toml",
              "noaa-wcofs.toml", "rutgers-doppio.toml"}
    remote = {p.name for p in CATALOG.glob("*.toml")
              if spec_from_argument(str(p)).location in ("opendap", "template", "copernicusmarine")}
    assert remote == tested

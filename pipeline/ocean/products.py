"""Depth-level products (regridded model output: 1-D ``time, depth, lat, lon`` with ``u``/``v``,
longitudes 0-360 or -180-180, land as -9999 or NaN) and CF current products (variables found by
``standard_name``), read through the same :class:`pipeline.ocean.gridded.GriddedReader`."""

from __future__ import annotations

import numpy as np
import xarray as xr

from pipeline.errors import OceanDataError
from pipeline.ocean.base import LEVELS_CUT_ATTR
from pipeline.ocean.gridded import GriddedReader, Levels, Snapshot
from pipeline.ocean.roms import decode_times, velocity_scale, where_of
from pipeline.ocean.sampler import CurvilinearGrid

#: values at or beyond this magnitude (m/s) are fill values (-9999, 1e37, ...)
_FILL_ABOVE_MPS = 100.0

_NAMES = {
    "time": (("time", "ocean_time", "t"), ("time",)),
    "depth": (("depth", "z", "lev", "level", "depth_m"), ("depth",)),
    "lat": (("lat", "latitude", "nav_lat", "y"), ("latitude",)),
    "lon": (("lon", "longitude", "nav_lon", "x"), ("longitude",)),
    "u": (("u", "water_u", "uo", "u_east", "eastward_velocity"),
          ("eastward_sea_water_velocity", "surface_eastward_sea_water_velocity",
           "eastward_sea_water_velocity_assuming_no_tide")),
    "v": (("v", "water_v", "vo", "v_north", "northward_velocity"),
          ("northward_sea_water_velocity", "surface_northward_sea_water_velocity",
           "northward_sea_water_velocity_assuming_no_tide")),
}


def _find(ds: xr.Dataset, what: str, kind: str, options: dict, required: bool = True) -> str | None:
    if what in options:
        return options[what]
    names, std = _NAMES[what]
    by_std = [str(v) for v in ds.variables if ds[v].attrs.get("standard_name") in std]
    by_name = [n for n in names if n in ds.variables]
    order = by_std + by_name if kind == "cf" else by_name + by_std
    if order:
        return order[0]
    if required:
        raise OceanDataError(f"{ds.encoding.get('source', 'dataset')}: no {what} variable (names {names}, "
                          f"standard_name {std}); pass options {what}=NAME")
    return None


def open_product(ds: xr.Dataset, name: str, kind: str = "depth_level", options: dict | None = None) -> GriddedReader:
    """A reader over a depth-level or CF current product."""
    options = dict(options or {})
    where = where_of(ds, name)
    tn, latn, lonn = (_find(ds, w, kind, options) for w in ("time", "lat", "lon"))
    un, vn = _find(ds, "u", kind, options), _find(ds, "v", kind, options)
    dn = _find(ds, "depth", kind, options, required=False)
    u_var, v_var = ds[un], ds[vn]
    lat, lon = np.asarray(ds[latn].values, float), np.asarray(ds[lonn].values, float)
    if lat.ndim == 1:
        lon, lat = np.meshgrid(lon, lat)
    spatial = tuple(d for d in u_var.dims if d not in (ds[tn].dims + ((ds[dn].dims[0],) if dn else ())))
    tdim = ds[tn].dims[0]
    ddim = ds[dn].dims[0] if dn is not None and ds[dn].dims and ds[dn].dims[0] in u_var.dims else None
    order = (tdim,) + ((ddim,) if ddim else ()) + spatial
    if set(order) != set(u_var.dims) or len(spatial) != 2:
        raise OceanDataError(f"{where}: {un} has dims {u_var.dims}; expected (time, [depth,] y, x)")
    assumed: dict = {}
    scale = {var.name: velocity_scale(var, where, assumed) for var in (u_var, v_var)}
    vertical = None
    flip = False
    if ddim is not None and ds.sizes[ddim] > 1:
        depths = np.asarray(ds[dn].values, float)
        if ds[dn].attrs.get("positive", "down") == "up" or np.nanmax(depths) <= 0:
            depths = -depths
        flip = bool(depths[0] > depths[-1])
        depths = depths[::-1] if flip else depths
        if np.any(np.diff(depths) <= 0):
            raise OceanDataError(f"{where}: depth levels {dn} must be strictly monotonic")
        vertical = Levels(depths, cut_bottom=int(ds.attrs.get(LEVELS_CUT_ATTR, 0)) > 0)
    else:
        assumed["depth"] = f"{un}/{vn} have one or no level: the same current is used at every depth"

    def load(k0: int, k1: int) -> list[Snapshot]:
        out = []
        for var in (u_var, v_var):
            a = np.asarray(var.isel({tdim: slice(k0, k1)}).transpose(*order).values, float)
            a = a[:, ::-1] if flip else a
            if ddim is not None and vertical is None:
                a = a[:, 0]
            a = a * scale[var.name]
            out.append(np.where(np.abs(a) < _FILL_ABOVE_MPS, a, np.nan))
        return [Snapshot(out[0][n], out[1][n], np.zeros(lat.shape)) for n in range(k1 - k0)]

    first = load(0, 1)[0]
    surface = first.u_east[0] if vertical is not None else first.u_east
    surface_v = first.v_north[0] if vertical is not None else first.v_north
    water = np.isfinite(surface) & np.isfinite(surface_v)
    times = decode_times(ds[tn], where)
    if np.any(np.diff(times) <= np.timedelta64(0)):
        raise OceanDataError(f"{where}: {tn} must be strictly increasing")
    attrs = {"source": name, "kind": kind, "variables": [un, vn], "assumed": assumed,
             "synthetic": str(ds.attrs.get("synthetic", "")), "coords": [tn, dn, latn, lonn],
             "dims": {"time": tdim, "depth": ddim, "y": spatial[0], "x": spatial[1]},
             "levels_cut": int(ds.attrs.get(LEVELS_CUT_ATTR, 0))}
    return GriddedReader(name=name, grid=CurvilinearGrid(lat, lon), times=times, load=load, water=water,
                         interior=np.ones(lat.shape, bool), vertical=vertical, synthetic=bool(attrs["synthetic"]),
                         attrs=attrs, close=ds.close)

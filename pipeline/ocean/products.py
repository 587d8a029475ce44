"""Depth-level products (regridded model output: 1-D ``time, depth, lat, lon`` with ``u``/``v``,
longitudes 0-360 or -180-180, land as -9999 or NaN) and CF current products (variables found by
``standard_name``), read through the same :class:`pipeline.ocean.gridded.GriddedReader`: the
products ``depth_level`` (the catch-all) and ``cf``, registered here."""

from __future__ import annotations

import numpy as np
import xarray as xr

from pipeline.errors import OceanDataError
from pipeline.ocean.base import LEVELS_CUT_ATTR
from pipeline.ocean.gridded import GriddedReader, Snapshot
from pipeline.ocean.product import Box, OceanProduct, ProductMetadata
from pipeline.ocean.roms import decode_times, velocity_scale, where_of
from pipeline.ocean.sampler import CurvilinearGrid
from pipeline.ocean.vertical import Depthless, Levels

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
    vertical: Levels | Depthless = Depthless()
    flip = False
    three_d = ddim is not None and ds.sizes[ddim] > 1
    if three_d:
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
            if ddim is not None and not three_d:  # one level: dropped
                a = a[:, 0]
            a = a * scale[var.name]
            out.append(np.where(np.abs(a) < _FILL_ABOVE_MPS, a, np.nan))
        return [Snapshot(out[0][n], out[1][n], np.zeros(lat.shape)) for n in range(k1 - k0)]

    first = load(0, 1)[0]
    surface = first.u_east[0] if three_d else first.u_east
    surface_v = first.v_north[0] if three_d else first.v_north
    water = np.isfinite(surface) & np.isfinite(surface_v)
    times = decode_times(ds[tn], where)
    if np.any(np.diff(times) <= np.timedelta64(0)):
        raise OceanDataError(f"{where}: {tn} must be strictly increasing")
    attrs = {"assumed": assumed, "synthetic": str(ds.attrs.get("synthetic", ""))}
    meta = ProductMetadata(kind=kind, variables=(un, vn), time_dim=tdim, y_dim=spatial[0], x_dim=spatial[1],
                           depth_dim=ddim, coords=tuple(c for c in (tn, dn, latn, lonn) if c is not None),
                           vertical=vertical.kind, levels_cut=int(ds.attrs.get(LEVELS_CUT_ATTR, 0)))

    def cut(box: Box, times: slice, max_depth_m: float) -> xr.Dataset:
        return _subset(ds, meta, vertical, water, box, times, max_depth_m, dn)

    return GriddedReader(name=name, grid=CurvilinearGrid(lat, lon), times=times, load=load, water=water,
                         interior=np.ones(lat.shape, bool), vertical=vertical, meta=meta, cut=cut,
                         synthetic=bool(attrs["synthetic"]), attrs=attrs, close=ds.close)


def _subset(ds: xr.Dataset, meta: ProductMetadata, vertical: Levels | Depthless, water: np.ndarray, box: Box,
            times: slice, max_depth_m: float, depth_name: str | None) -> xr.Dataset:
    """The currents and coordinates over ``box``, the snapshots ``times`` and the levels from the
    surface down to the first at or below ``max_depth_m`` (:meth:`Levels.levels_cut`), whichever
    way the file orders them."""
    j0, j1, i0, i1 = box
    sl = {meta.time_dim: times, meta.y_dim: slice(j0, j1 + 1), meta.x_dim: slice(i0, i1 + 1)}
    cut = vertical.levels_cut(max_depth_m, box, water, lambda: 0.0)  # fixed levels: no free surface
    if cut and meta.depth_dim is not None and depth_name is not None:
        values = np.abs(np.asarray(ds[depth_name].values, float))
        n_keep = values.size - cut
        sl[meta.depth_dim] = slice(0, n_keep) if values[0] <= values[-1] else slice(cut, None)
    sub = ds[list(dict.fromkeys((*meta.variables, *meta.coords)))].isel(sl)
    if meta.depth_dim in sl:
        sub.attrs[LEVELS_CUT_ATTR] = cut
    return sub


class DepthLevelProduct(OceanProduct):
    """Regridded model output on 1-D or 2-D lat/lon with fixed depth levels (the catch-all)."""

    name = "depth_level"
    description = "regridded model output on depth levels (u/v, water_u/water_v, uo/vo, ...)"
    catch_all = True

    def guess_can_open(self, ds: xr.Dataset) -> bool:
        return True

    def open(self, ds: xr.Dataset, name: str, options: dict | None = None) -> GriddedReader:
        return open_product(ds, name, self.name, options)


class CfProduct(DepthLevelProduct):
    """Currents found by their CF ``standard_name`` first."""

    name = "cf"
    description = "CF currents found by standard_name (eastward_sea_water_velocity, ...)"
    catch_all = False

    def guess_can_open(self, ds: xr.Dataset) -> bool:
        return any(ds[v].attrs.get("standard_name", "").startswith(("eastward_sea_water", "surface_eastward_sea_water"))
                   for v in ds.data_vars)


#: the products of this module (registered by pipeline.ocean.product on first use)
PRODUCTS = (DepthLevelProduct(), CfProduct())

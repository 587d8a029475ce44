"""Native ROMS output (history / averages / surface files, local or OPeNDAP) as a reader.

* s-coordinates to depth with ``Vtransform`` 1 or 2 from ``Cs_r`` (or ``Vstretching`` 1-4 with
  ``theta_s``/``theta_b`` when ``Cs_r`` is missing), ``hc``, ``h`` and ``zeta``;
* u/v moved from the C-grid (``xi_u``, ``eta_v``) to rho points (mean of the two faces; land
  faces count as 0 velocity, as in ROMS) and rotated to east/north by ``angle``
  (east = u cos a - v sin a, north = u sin a + v cos a);
* land from ``mask_rho``/``mask_u``/``mask_v`` (fill values are never trusted);
* times from the ``ocean_time`` units and calendar.

Anything that had to be assumed is logged and recorded in ``reader.attrs["assumed"]``.
The product ``roms`` (:class:`RomsProduct`, registered here) opens such files and cuts their
subsets on the C-grid (staggered dimensions cut together, the deepest s-levels left out where
no dive reaches them).
"""

from __future__ import annotations

from typing import Any

import cftime
import numpy as np
import xarray as xr
from numba import njit

from pipeline import geo
from pipeline.errors import OceanDataError
from pipeline.log import get_logger
from pipeline.ocean.base import LEVELS_CUT_ATTR
from pipeline.ocean.gridded import GriddedReader, Snapshot
from pipeline.ocean.product import Box, OceanProduct, ProductMetadata
from pipeline.ocean.sampler import CurvilinearGrid
from pipeline.ocean.vertical import Depthless, Sigma, s_levels, stretching

log = get_logger(__name__)

#: (u, v) variable pairs tried in order: 3-D currents, surface currents, depth-averaged currents
_UV_NAMES = (("u", "v"), ("u_sur", "v_sur"), ("u_surface", "v_surface"), ("ubar", "vbar"))
#: variables kept in ROMS subsets (those present)
_SUBSET_VARS = ("u", "v", "u_sur", "v_sur", "ubar", "vbar", "zeta", "h", "angle", "mask_rho", "mask_u", "mask_v",
                "lat_rho", "lon_rho", "lat_u", "lon_u", "lat_v", "lon_v", "s_rho", "s_w", "Cs_r", "Cs_w", "hc",
                "Vtransform", "Vstretching", "theta_s", "theta_b", "ocean_time")


#: the time units a CF time variable may count in
_TIME_STEPS = ("microseconds", "milliseconds", "seconds", "second", "secs", "sec", "s", "minutes", "minute",
               "mins", "min", "hours", "hour", "hrs", "hr", "h", "days", "day", "d")
#: decoded model times must lie in this range (UTC)
_TIME_RANGE = (np.datetime64("1900-01-01", "ns"), np.datetime64("2200-01-01", "ns"))
#: u/v ``units`` attribute (lower case, spaces collapsed) -> factor to m/s
VELOCITY_UNITS = {
    **dict.fromkeys(("m s-1", "m/s", "m s^-1", "m.s-1", "m s**-1", "meter second-1", "meters second-1",
                     "meter/second", "meters/second", "metre second-1", "metres second-1", "meter s-1",
                     "meters per second", "metres per second"), 1.0),
    **dict.fromkeys(("cm s-1", "cm/s", "cm s^-1", "cm.s-1", "centimeter second-1", "centimeters second-1",
                     "centimeters/second", "centimetre second-1", "centimeters per second"), 0.01),
    **dict.fromkeys(("knots", "knot", "kt", "kts", "kn"), 1852.0 / 3600.0),
}


def where_of(ds: xr.Dataset, name: str) -> str:
    """How error messages name a dataset: the source's name and the file it was opened from."""
    src = ds.encoding.get("source")
    return f"{name} ({src})" if src and str(src) != name else name


def velocity_scale(var: xr.DataArray, where: str, assumed: dict) -> float:
    """Factor taking a current variable to m/s, from its ``units`` attribute (m/s, cm/s, knots).

    A variable without ``units`` is taken as m/s and says so in ``assumed``; units that are not
    a speed this reader knows raise OceanDataError (nothing is guessed silently).
    """
    raw = var.attrs.get("units")
    if raw is None:
        assumed[f"{var.name}_units"] = "m s-1 (no units attribute in the file)"
        return 1.0
    key = " ".join(str(raw).lower().split())
    if key not in VELOCITY_UNITS:
        raise OceanDataError(f"{where}: {var.name} has units {raw!r}, not a speed this reader knows (m s-1, cm s-1, "
                          "knots); fix the file's attribute")
    return VELOCITY_UNITS[key]


def decode_times(var: xr.DataArray, where: str) -> np.ndarray:
    """Decode a CF time variable (numbers + ``units`` + ``calendar``) to datetime64[ns] UTC.

    Raises OceanDataError naming the file and the variable for units that are not ``<step> since
    <date>``, values that are not finite, and times that do not decode or lie outside 1900..2200.
    """
    if np.issubdtype(var.dtype, np.datetime64):
        return var.values.astype("datetime64[ns]")
    units = var.attrs.get("units") or var.encoding.get("units")
    if not units or " since " not in units:
        raise OceanDataError(f"{where}: time variable {var.name!r} has no 'units' like 'seconds since 1970-01-01'; "
                          "fix the file's attributes")
    step = str(units).split(" since ", 1)[0].strip().lower()
    if step not in _TIME_STEPS:
        raise OceanDataError(f"{where}: time variable {var.name!r} counts in {step!r} ({units!r}); expected seconds, "
                          "minutes, hours or days since a date")
    calendar = var.attrs.get("calendar") or var.encoding.get("calendar") or "standard"
    values = np.asarray(var.values, float)
    if not np.isfinite(values).all():
        raise OceanDataError(f"{where}: time variable {var.name!r} holds values that are not finite")
    try:
        dates = cftime.num2date(values, units, calendar, only_use_cftime_datetimes=False,
                                only_use_python_datetimes=True)
        out = np.array([np.datetime64(d.replace(tzinfo=None), "ns") for d in np.atleast_1d(dates)])
    except (ValueError, OverflowError, TypeError, AttributeError) as exc:
        raise OceanDataError(f"{where}: time variable {var.name!r} ({units!r}, calendar {calendar!r}) does not decode "
                          f"to dates ({type(exc).__name__}: {exc})") from None
    if out.size and (out.min() < _TIME_RANGE[0] or out.max() >= _TIME_RANGE[1]):
        raise OceanDataError(f"{where}: time variable {var.name!r} ({units!r}) decodes to {out.min()}..{out.max()}, "
                          "outside 1900..2200; fix its values or units")
    return out


def grid_angle_rad(lat_deg: np.ndarray, lon_deg: np.ndarray) -> np.ndarray:
    """Angle (rad, counter-clockwise from east) of the XI direction of a grid, from the geodesic
    bearing between neighbouring points (central differences, one-sided at the edges)."""
    ip = np.r_[1:lat_deg.shape[1], lat_deg.shape[1] - 1]
    im = np.r_[0, 0:lat_deg.shape[1] - 1]
    _, bearing = geo.inverse(lat_deg[:, im], lon_deg[:, im], lat_deg[:, ip], lon_deg[:, ip])
    return np.deg2rad(geo.wrap180(90.0 - bearing))


def _scalar(ds: xr.Dataset, name: str, options: dict, assumed: dict, default: Any = None, where: str = ""):
    if name in options:
        assumed[name] = options[name]
        return options[name]
    if name in ds.variables:
        return ds[name].values.item() if ds[name].size == 1 else ds[name].values
    if name in ds.attrs:
        return ds.attrs[name]
    if default is None:
        raise OceanDataError(f"{where}: ROMS parameter {name!r} is missing; pass it in the source options "
                          f"(e.g. options={{'{name}': ...}})")
    assumed[name] = default
    log.warning("%s: ROMS parameter %s missing, assumed %r", where, name, default)
    return default


def _vertical(ds: xr.Dataset, h: np.ndarray, options: dict, assumed: dict, where: str) -> Sigma:
    n = ds.sizes["s_rho"]
    vt = int(_scalar(ds, "Vtransform", options, assumed, 1, where))
    s = np.asarray(ds["s_rho"].values, float) if "s_rho" in ds.variables else s_levels(n)
    if "Cs_r" in ds.variables and "Cs_r" not in options:
        cs = np.asarray(ds["Cs_r"].values, float)
    else:
        vs = int(_scalar(ds, "Vstretching", options, assumed, 1, where))
        cs = stretching(s, vs, float(_scalar(ds, "theta_s", options, assumed, where=where)),
                        float(_scalar(ds, "theta_b", options, assumed, where=where)))
    hc = float(_scalar(ds, "hc", options, assumed, where=where))
    try:
        return Sigma(s, cs, h, hc, vt, cut_bottom=int(ds.attrs.get(LEVELS_CUT_ATTR, 0)) > 0)
    except OceanDataError as exc:
        raise OceanDataError(f"{where}: {exc}") from None


def _mask(ds: xr.Dataset, name: str, fallback: np.ndarray) -> np.ndarray:
    if name in ds.variables:
        m = np.asarray(ds[name].values, float)
        return np.isfinite(m) & (m > 0.5)
    return fallback


@njit(cache=True, nogil=True)
def _rho_currents(u, v, u_scale, v_scale, mask_u, mask_v, cos_a, sin_a, east, north):
    """One pass over the layers (leading axis) of the C-grid faces u (ny, nx-1) and v (ny-1, nx):
    scaled, land faces 0, averaged to the rho points inside the outer ring (NaN on it) and
    rotated by the grid angle into ``east``/``north`` (ny, nx); float32 throughout, the same
    operations in the same order as the whole-array numpy form, so the same bits."""
    half = np.float32(0.5)
    zero = np.float32(0.0)
    nan = np.float32(np.nan)
    n_layers, ny, nx = east.shape
    for layer in range(n_layers):
        for j in range(ny):
            for i in range(nx):
                if i == 0 or i == nx - 1:
                    ur = nan
                else:
                    a = u[layer, j, i - 1] * u_scale if mask_u[j, i - 1] else zero
                    b = u[layer, j, i] * u_scale if mask_u[j, i] else zero
                    ur = half * (a + b)
                if j == 0 or j == ny - 1:
                    vr = nan
                else:
                    a = v[layer, j - 1, i] * v_scale if mask_v[j - 1, i] else zero
                    b = v[layer, j, i] * v_scale if mask_v[j, i] else zero
                    vr = half * (a + b)
                east[layer, j, i] = ur * cos_a[j, i] - vr * sin_a[j, i]
                north[layer, j, i] = ur * sin_a[j, i] + vr * cos_a[j, i]


def _east_north(u, v, u_scale, v_scale, mask_u, mask_v, cos_a, sin_a) -> tuple[np.ndarray, np.ndarray]:
    """East/north currents (m/s, float32) at the rho points from u (..., ny, nx-1) and v
    (..., ny-1, nx) on the C-grid (:func:`_rho_currents` over every leading index)."""
    ny, nx = cos_a.shape
    lead = u.shape[:-2]
    east, north = np.empty(lead + (ny, nx), np.float32), np.empty(lead + (ny, nx), np.float32)
    _rho_currents(np.ascontiguousarray(u).reshape(-1, ny, nx - 1), np.ascontiguousarray(v).reshape(-1, ny - 1, nx),
                  np.float32(u_scale), np.float32(v_scale), mask_u, mask_v, cos_a, sin_a,
                  east.reshape(-1, ny, nx), north.reshape(-1, ny, nx))
    return east, north


def open_roms(ds: xr.Dataset, name: str, options: dict | None = None) -> GriddedReader:
    """A reader over a native ROMS dataset (opened with ``decode_times=False`` or not).

    ``options`` override or supply parameters: ``Vtransform``, ``Vstretching``, ``theta_s``,
    ``theta_b``, ``hc``, ``u``/``v`` variable names.
    """
    options = dict(options or {})
    assumed: dict[str, Any] = {}
    where = where_of(ds, name)
    for req in ("lat_rho", "lon_rho", "ocean_time"):
        if req not in ds.variables:
            raise OceanDataError(f"{where}: not a ROMS file (no {req!r}); give kind='depth_level' or 'cf' if it is gridded")
    lat = np.asarray(ds["lat_rho"].values, float)
    lon = np.asarray(ds["lon_rho"].values, float)
    if np.nanmax(np.abs(lat)) > 90 or np.nanmax(np.abs(lon)) > 360:
        raise OceanDataError(f"{where}: lat_rho/lon_rho are not degrees (|lat| <= 90, |lon| <= 360)")
    ny, nx = lat.shape
    uname, vname = options.pop("u", None), options.pop("v", None)
    if uname is None:
        pair = next((p for p in _UV_NAMES if p[0] in ds.variables and p[1] in ds.variables), None)
        if pair is None:
            raise OceanDataError(f"{where}: no u/v currents found (tried {_UV_NAMES}); pass options u=..., v=...")
        uname, vname = pair
    u_var, v_var = ds[uname], ds[vname]
    u_scale, v_scale = (np.float32(velocity_scale(x, where, assumed)) for x in (u_var, v_var))
    if u_var.shape[-2:] != (ny, nx - 1) or v_var.shape[-2:] != (ny - 1, nx):
        raise OceanDataError(f"{where}: {uname}{u_var.shape} / {vname}{v_var.shape} are not on the C-grid of "
                          f"rho {lat.shape} (u: eta_rho x xi_rho-1, v: eta_rho-1 x xi_rho)")
    water = _mask(ds, "mask_rho", np.ones(lat.shape, bool))
    if "mask_rho" not in ds.variables:
        assumed["mask_rho"] = "all water (no mask in the file)"
    mask_u = _mask(ds, "mask_u", water[:, :-1] & water[:, 1:])
    mask_v = _mask(ds, "mask_v", water[:-1] & water[1:])
    for mask, shape in ((water, (ny, nx)), (mask_u, (ny, nx - 1)), (mask_v, (ny - 1, nx))):
        if mask.shape != shape:
            raise OceanDataError(f"{where}: a land mask of shape {mask.shape} does not fit the C-grid of rho {lat.shape} "
                                 f"(mask_rho {(ny, nx)}, mask_u {(ny, nx - 1)}, mask_v {(ny - 1, nx)})")
    if "angle" in ds.variables:
        angle = np.asarray(ds["angle"].values, float)
        if str(ds["angle"].attrs.get("units", "radians")).startswith("deg"):
            angle = np.deg2rad(angle)
    else:
        angle = grid_angle_rad(lat, lon)
        assumed["angle"] = "computed from the grid geometry (no angle in the file)"
    if angle.shape != (ny, nx):
        raise OceanDataError(f"{where}: angle{angle.shape} is not on the rho grid {lat.shape}")
    cos_a, sin_a = np.cos(angle).astype(np.float32), np.sin(angle).astype(np.float32)
    three_d = "s_rho" in u_var.dims
    vertical: Sigma | Depthless = Depthless()
    if three_d:
        h = np.asarray(ds["h"].values, float) if "h" in ds.variables else None
        if h is None:
            raise OceanDataError(f"{where}: 3-D currents need the bathymetry 'h'; add the grid file's h")
        vertical = _vertical(ds, h, options, assumed, where)
    else:
        assumed["depth"] = f"{uname}/{vname} have no levels: the same current is used at every depth"
        log.warning("%s: %s", where, assumed["depth"])
    has_zeta = "zeta" in ds.variables and three_d
    if three_d and not has_zeta:
        assumed["zeta"] = "0 (no zeta in the file)"
    time_dim = "ocean_time"

    def load(k0: int, k1: int) -> list[Snapshot]:
        sl = {time_dim: slice(k0, k1)}
        # float32 (the files' precision) keeps the cache and the reads small
        u = np.asarray(u_var.isel(sl).values, np.float32)
        v = np.asarray(v_var.isel(sl).values, np.float32)
        east, north = _east_north(u, v, u_scale, v_scale, mask_u, mask_v, cos_a, sin_a)
        zeta = (np.nan_to_num(np.asarray(ds["zeta"].isel(sl).values, float)) * water
                if has_zeta else np.zeros((k1 - k0, ny, nx)))
        return [Snapshot(east[n], north[n], zeta[n]) for n in range(k1 - k0)]

    interior = np.zeros((ny, nx), bool)
    interior[1:-1, 1:-1] = True
    times = decode_times(ds["ocean_time"], where)
    order = np.argsort(times, kind="stable")
    if np.any(order != np.arange(times.size)) or np.any(np.diff(times[order]) == np.timedelta64(0)):
        raise OceanDataError(f"{where}: ocean_time must be strictly increasing")
    synthetic_attr = str(ds.attrs.get("synthetic", ""))
    attrs = {"assumed": assumed, "vtransform": getattr(vertical, "vtransform", None), "synthetic": synthetic_attr}
    if assumed:
        log.info("%s: assumed %s", where, assumed)
    meta = ProductMetadata(kind="roms", variables=(uname, vname), time_dim=time_dim, y_dim="eta_rho", x_dim="xi_rho",
                           depth_dim="s_rho" if three_d else None, coords=("ocean_time", "lat_rho", "lon_rho"),
                           vertical=vertical.kind, levels_cut=int(ds.attrs.get(LEVELS_CUT_ATTR, 0)))

    def cut(box: Box, times: slice, max_depth_m: float) -> xr.Dataset:
        return _subset(ds, vertical, water, uname, box, times, max_depth_m)

    return GriddedReader(name=name, grid=CurvilinearGrid(lat, lon), times=times, load=load, water=water,
                         interior=interior, vertical=vertical, meta=meta, cut=cut, synthetic=bool(synthetic_attr),
                         attrs=attrs, close=ds.close)


def _subset(ds: xr.Dataset, vertical: Sigma | Depthless, water: np.ndarray, uname: str, box: Box, times: slice,
            max_depth_m: float) -> xr.Dataset:
    """The ROMS variables of ``_SUBSET_VARS`` over ``box`` of the rho grid (the u and v faces
    inside it), the snapshots ``times`` and the s-levels the dives to ``max_depth_m`` need
    (:meth:`Sigma.levels_cut`; all where the file lacks ``s_rho``/``Cs_r``: the subset must carry
    its levels)."""
    j0, j1, i0, i1 = box
    sl = {"ocean_time": times, "eta_rho": slice(j0, j1 + 1), "xi_rho": slice(i0, i1 + 1),
          "eta_u": slice(j0, j1 + 1), "xi_u": slice(i0, i1), "eta_v": slice(j0, j1), "xi_v": slice(i0, i1 + 1)}
    keep = [v for v in _SUBSET_VARS if v in ds.variables]
    sub = ds[keep].isel({d: s for d, s in sl.items() if d in ds.dims})
    if "s_rho" not in sub.variables or "Cs_r" not in sub.variables or "s_rho" not in sub[uname].dims:
        return sub
    # loaded in place: the subset's own read then reuses it (one remote read of zeta, not two)
    cut = vertical.levels_cut(max_depth_m, box, water, lambda: (
        np.nan_to_num(sub["zeta"].load().min("ocean_time").values) if "zeta" in sub.variables else 0.0))
    if cut:
        sub = sub.isel({d: slice(cut, None) for d in ("s_rho", "s_w") if d in sub.dims})
        sub.attrs[LEVELS_CUT_ATTR] = cut
    return sub


class RomsProduct(OceanProduct):
    """Native ROMS output: ``lat_rho`` / ``xi_rho`` in the file."""

    name = "roms"
    description = "native ROMS output (C-grid, s-coordinates)"

    def guess_can_open(self, ds: xr.Dataset) -> bool:
        return "lat_rho" in ds.variables or "xi_rho" in ds.dims

    def open(self, ds: xr.Dataset, name: str, options: dict | None = None) -> GriddedReader:
        return open_roms(ds, name, options)


#: the products of this module (registered by pipeline.ocean.product on first use)
PRODUCTS = (RomsProduct(),)

"""Write real ROMS-format NetCDF files filled with analytic currents.

The grid is an orthogonal curvilinear C-grid: a polar (annular-sector) grid rotated by
``angle_deg``, so that the ``angle`` between the XI axis and east varies across the domain by
``angle_spread_deg``; it covers the requested lat/lon box. ``u``/``v`` are the XI/ETA components
at u/v points, computed from the field's east/north velocity with the local grid angle; the
levels are ROMS s-coordinates (``Vtransform`` 1 or 2, ``Vstretching`` 1-4) over a bathymetry,
with ``zeta`` from the field's ``elevation`` when it has one. Land (from ``coast``) is masked in
``mask_rho/u/v/psi``; u/v are written as 0 there (as some real files do), so readers must use
the masks. The file says it is synthetic (global attribute ``synthetic``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

import netCDF4
import numpy as np

from pipeline import geo
from pipeline.errors import ConfigError
from pipeline.io import NETCDF_LOCK, atomic_path
from pipeline.log import get_logger
from pipeline.ocean.base import AnalyticField
from pipeline.ocean.vertical import s_levels, stretching, z_levels

log = get_logger(__name__)

TIME_UNITS = "seconds since 1970-01-01 00:00:00"
_TIME_CHUNK = 24  # snapshots evaluated per call of the field


class _PolarGrid:
    """Maps grid coordinates (xi_m, eta_m) to lat/lon: an annular sector of radius
    ``r0_m`` (straight when the spread is 0) rotated by ``theta0`` about the domain centre."""

    def __init__(self, lat_c: float, lon_c: float, theta0_rad: float, r0_m: float):
        self.lat_c, self.lon_c, self.theta0, self.r0 = lat_c, lon_c, theta0_rad, r0_m

    def latlon(self, xi_m: np.ndarray, eta_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if np.isinf(self.r0):
            xp, yp = xi_m, eta_m
        else:
            phi = xi_m / self.r0
            r = self.r0 + eta_m
            xp, yp = r * np.sin(phi), r * np.cos(phi) - self.r0
        c, s = np.cos(self.theta0), np.sin(self.theta0)
        return geo.offset(self.lat_c, self.lon_c, xp * c - yp * s, xp * s + yp * c)

    def metrics(self, xi_m, eta_m, d_m: float, along_xi: bool) -> tuple[np.ndarray, np.ndarray]:
        """Direction of the grid line (angle of XI from east, rad, for ``along_xi``; ETA's
        bearing otherwise) and the length (m) of a step ``d_m`` along it, from the geodesic
        between the points half a step either side."""
        dxi, deta = (d_m / 2, 0.0) if along_xi else (0.0, d_m / 2)
        lat1, lon1 = self.latlon(xi_m - dxi, eta_m - deta)
        lat2, lon2 = self.latlon(xi_m + dxi, eta_m + deta)
        dist, bearing = geo.inverse(lat1, lon1, lat2, lon2)
        return np.deg2rad(geo.wrap180(90.0 - bearing)), dist


def _grid_axes(lat_range, lon_range, resolution_m, angle_deg, spread_deg):
    """Grid geometry covering the box: (mapping, xi_rho_m (L,), eta_rho_m (M,))."""
    lat_c, lon_c = 0.5 * (lat_range[0] + lat_range[1]), 0.5 * (lon_range[0] + lon_range[1])
    e, n = geo.enu(lat_c, lon_c, np.array([lat_range[0], lat_range[0], lat_range[1], lat_range[1]]),
                   np.array([lon_range[0], lon_range[1], lon_range[0], lon_range[1]]))
    half_w, half_h = np.abs(e).max(), np.abs(n).max()
    th = np.deg2rad(angle_deg)
    wx = half_w * abs(np.cos(th)) + half_h * abs(np.sin(th))
    hy = half_w * abs(np.sin(th)) + half_h * abs(np.cos(th))
    spread = np.deg2rad(spread_deg)
    r0 = np.inf if spread == 0 else 2.0 * wx / spread
    if np.isfinite(r0):
        if r0 <= 2 * hy:
            raise ConfigError(f"angle_spread_deg={spread_deg} is too large for this box; use a smaller spread")
        wx, hy = wx * r0 / (r0 - hy), hy + wx * wx / (2 * r0) * 1.2
    pad = 2.0 * resolution_m
    nxi = int(np.ceil(2 * (wx + pad) / resolution_m)) + 1
    neta = int(np.ceil(2 * (hy + pad) / resolution_m)) + 1
    xi = (np.arange(nxi) - (nxi - 1) / 2) * resolution_m
    eta = (np.arange(neta) - (neta - 1) / 2) * resolution_m
    return _PolarGrid(lat_c, lon_c, th, r0), xi, eta


def _bathymetry(lat, lon, bathymetry, coast, h_min_m) -> np.ndarray:
    if callable(bathymetry):
        h = np.asarray(bathymetry(lat, lon), float)
    elif bathymetry is not None:
        h = np.full(lat.shape, float(bathymetry))
    elif coast is not None and hasattr(coast, "distance_m"):
        d = np.maximum(coast.distance_m(lat, lon), 0.0)
        h = 50.0 + 1950.0 * np.tanh(d / 40_000.0)  # shelf of 50 m at the coast to 2000 m offshore
    else:
        h = np.full(lat.shape, 1000.0)
    return np.maximum(np.broadcast_to(h, lat.shape), h_min_m)


def _var(nc, name, dims, data=None, dtype="f8", **attrs):
    kw = {"zlib": True, "complevel": 1} if len(dims) > 1 else {}
    if "lsd" in attrs:
        kw["least_significant_digit"] = attrs.pop("lsd")
    if "chunks" in attrs:
        kw["chunksizes"] = attrs.pop("chunks")
    var = nc.createVariable(name, dtype, dims, **kw)
    var.setncatts(attrs)
    if data is not None:
        var[:] = data
    return var


def write_roms(
    path: str | Path,
    field: AnalyticField,
    *,
    lat_range: tuple[float, float],
    lon_range: tuple[float, float],
    times: Sequence[np.datetime64] | np.ndarray,
    vtransform: int = 2,
    vstretching: int = 4,
    n_levels: int = 10,
    angle_deg: float = 30.0,
    angle_spread_deg: float = 10.0,
    resolution_m: float = 2000.0,
    coast: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
    bathymetry: float | Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
    theta_s: float = 5.0,
    theta_b: float = 0.4,
    hc_m: float = 20.0,
    h_min_m: float = 10.0,
    velocity_digits: int = 4,
    synthetic: str = "",
) -> Path:
    """Write ``field`` as a ROMS history file and return ``path``.

    Parameters
    ----------
    path : output NetCDF (written atomically).
    field : the analytic currents (east/north m/s); ``elevation(t_s, lat, lon)`` (m) if present.
    lat_range, lon_range : box (deg) the grid must cover (it covers more: it is rotated).
    times : snapshot times (UTC datetime64), written as ``ocean_time`` (s since 1970-01-01).
    vtransform, vstretching, n_levels, theta_s, theta_b, hc_m : ROMS vertical coordinate.
    angle_deg : mean angle of the XI axis counter-clockwise from east (deg).
    angle_spread_deg : variation of ``angle`` across the grid (deg; 0: a straight grid).
    resolution_m : grid spacing (m).
    coast : ``coast(lat, lon) -> bool`` (True on land), e.g. :class:`pipeline.ocean.zoo.StraightCoast`.
    bathymetry : depth h (m) as a constant or ``f(lat, lon)``; default a shelf from ``coast``.
    h_min_m : minimum depth (m), also used under land.
    velocity_digits : decimal digits kept of u/v (NetCDF quantisation, for small files).
    synthetic : text of the ``synthetic`` global attribute (default: names the field).
    """
    times = np.asarray(times, dtype="datetime64[ns]")
    if times.ndim != 1 or times.size == 0 or np.any(np.diff(times) <= np.timedelta64(0)):
        raise ConfigError(f"write_roms {path}: times must be a non-empty increasing 1-D array")
    if not (lat_range[0] < lat_range[1] and lon_range[0] < lon_range[1]):
        raise ConfigError(f"write_roms {path}: lat_range / lon_range must be (min, max), got {lat_range}, {lon_range}")
    mapping, xi, eta = _grid_axes(lat_range, lon_range, resolution_m, angle_deg, angle_spread_deg)
    pts = {  # grid coordinates of the staggered points
        "rho": np.meshgrid(xi, eta),
        "u": np.meshgrid(0.5 * (xi[:-1] + xi[1:]), eta),
        "v": np.meshgrid(xi, 0.5 * (eta[:-1] + eta[1:])),
        "psi": np.meshgrid(0.5 * (xi[:-1] + xi[1:]), 0.5 * (eta[:-1] + eta[1:])),
    }
    ll = {k: mapping.latlon(x, y) for k, (x, y) in pts.items()}
    angle = {k: mapping.metrics(*pts[k], resolution_m, True)[0] for k in ("rho", "u", "v")}
    pm = 1.0 / mapping.metrics(*pts["rho"], resolution_m, True)[1]
    pn = 1.0 / mapping.metrics(*pts["rho"], resolution_m, False)[1]

    lat_r, lon_r = ll["rho"]
    land = np.zeros(lat_r.shape, bool) if coast is None else np.asarray(coast(lat_r, lon_r), bool)
    mask_rho = (~land).astype(float)
    mask_u, mask_v = mask_rho[:, :-1] * mask_rho[:, 1:], mask_rho[:-1] * mask_rho[1:]
    mask_psi = mask_u[:-1] * mask_u[1:]
    h = _bathymetry(lat_r, lon_r, bathymetry, coast, h_min_m)
    h_u, h_v = 0.5 * (h[:, :-1] + h[:, 1:]), 0.5 * (h[:-1] + h[1:])
    s_r, s_w = s_levels(n_levels), s_levels(n_levels, w=True)
    cs_r, cs_w = (stretching(s, vstretching, theta_s, theta_b) for s in (s_r, s_w))
    n_eta, n_xi = lat_r.shape
    label = synthetic or f"generated by glider-replay pipeline.ocean.generator from {type(field).__name__}: not real model output"

    # the field on the u and v points (what does not change with time computed once)
    on_grid = {key: field.on_grid(*ll[key]) for key in ("u", "v")}
    path = Path(path)
    lock = NETCDF_LOCK  # for the netCDF4 calls only: other threads' NetCDF work goes on while the field is evaluated
    with atomic_path(path) as tmp:
        with lock:
            nc = netCDF4.Dataset(tmp, "w", format="NETCDF4")
        try:
            with lock:
                nc.setncatts({
                    "type": "ROMS/TOMS history file", "title": f"synthetic ROMS currents ({field.name})",
                    "synthetic": label, "field": repr(field)[:2000], "Conventions": "CF-1.4",
                    "history": "glider-replay pipeline.ocean.generator.write_roms",
                })
                for dim, size in (("xi_rho", n_xi), ("eta_rho", n_eta), ("xi_u", n_xi - 1), ("eta_u", n_eta),
                                  ("xi_v", n_xi), ("eta_v", n_eta - 1), ("xi_psi", n_xi - 1), ("eta_psi", n_eta - 1),
                                  ("s_rho", n_levels), ("s_w", n_levels + 1), ("ocean_time", None)):
                    nc.createDimension(dim, size)
                _var(nc, "Vtransform", (), vtransform, "i4", long_name="vertical terrain-following transformation equation")
                _var(nc, "Vstretching", (), vstretching, "i4", long_name="vertical terrain-following stretching function")
                for name, val in (("theta_s", theta_s), ("theta_b", theta_b), ("hc", hc_m), ("Tcline", hc_m)):
                    _var(nc, name, (), val, long_name=f"S-coordinate parameter {name}")
                _var(nc, "s_rho", ("s_rho",), s_r, long_name="S-coordinate at RHO-points", positive="up")
                _var(nc, "s_w", ("s_w",), s_w, long_name="S-coordinate at W-points", positive="up")
                _var(nc, "Cs_r", ("s_rho",), cs_r, long_name="S-coordinate stretching curves at RHO-points")
                _var(nc, "Cs_w", ("s_w",), cs_w, long_name="S-coordinate stretching curves at W-points")
                for k, suffix in (("rho", "rho"), ("u", "u"), ("v", "v"), ("psi", "psi")):
                    dims = (f"eta_{suffix}", f"xi_{suffix}")
                    _var(nc, f"lat_{k}", dims, ll[k][0], long_name=f"latitude of {k.upper()}-points", units="degree_north")
                    _var(nc, f"lon_{k}", dims, ll[k][1], long_name=f"longitude of {k.upper()}-points", units="degree_east")
                _var(nc, "angle", ("eta_rho", "xi_rho"), angle["rho"], long_name="angle between XI-axis and EAST",
                     units="radians")
                _var(nc, "h", ("eta_rho", "xi_rho"), h, long_name="bathymetry at RHO-points", units="meter")
                _var(nc, "pm", ("eta_rho", "xi_rho"), pm, long_name="curvilinear coordinate metric in XI", units="meter-1")
                _var(nc, "pn", ("eta_rho", "xi_rho"), pn, long_name="curvilinear coordinate metric in ETA", units="meter-1")
                _var(nc, "f", ("eta_rho", "xi_rho"), 2 * 7.2921e-5 * np.sin(np.deg2rad(lat_r)),
                     long_name="Coriolis parameter", units="second-1")
                for name, m, dims in (("mask_rho", mask_rho, ("eta_rho", "xi_rho")), ("mask_u", mask_u, ("eta_u", "xi_u")),
                                      ("mask_v", mask_v, ("eta_v", "xi_v")), ("mask_psi", mask_psi, ("eta_psi", "xi_psi"))):
                    _var(nc, name, dims, m, long_name=f"mask on {name[5:].upper()}-points", flag_values=np.array([0.0, 1.0]),
                         flag_meanings="land water")
                t_var = _var(nc, "ocean_time", ("ocean_time",), None, long_name="time since initialization",
                             units=TIME_UNITS, calendar="proleptic_gregorian")
                z_var = _var(nc, "zeta", ("ocean_time", "eta_rho", "xi_rho"), None, "f4", lsd=4, chunks=(1, n_eta, n_xi),
                             long_name="free-surface", units="meter")
                vel = {}
                for name, dims, long in (("u", ("ocean_time", "s_rho", "eta_u", "xi_u"), "u-momentum component"),
                                         ("v", ("ocean_time", "s_rho", "eta_v", "xi_v"), "v-momentum component")):
                    shape = (1, n_levels, nc.dimensions[dims[2]].size, nc.dimensions[dims[3]].size)
                    vel[name] = _var(nc, name, dims, None, "f4", lsd=velocity_digits, chunks=shape, long_name=long,
                                     units="meter second-1")
            for start in range(0, times.size, _TIME_CHUNK):
                tt = times[start:start + _TIME_CHUNK]
                t_s = ((tt - field.epoch) / np.timedelta64(1, "s")).astype(float)[:, None, None]
                zeta = np.zeros((tt.size, n_eta, n_xi))
                if hasattr(field, "elevation"):
                    zeta = zeta + field.elevation(t_s, lat_r, lon_r)
                zeta = np.round(zeta, 4)  # the value the reader will see (quantised like the file)
                with lock:
                    t_var[start:start + tt.size] = (tt - np.datetime64("1970-01-01", "ns")) / np.timedelta64(1, "s")
                    z_var[start:start + tt.size] = zeta
                zu, zv = 0.5 * (zeta[:, :, :-1] + zeta[:, :, 1:]), 0.5 * (zeta[:, :-1] + zeta[:, 1:])
                for name, hh, zz, key, mask in (("u", h_u, zu, "u", mask_u), ("v", h_v, zv, "v", mask_v)):
                    z = np.moveaxis(z_levels(s_r, cs_r, hh, zz, hc_m, vtransform), -1, 1)  # (T, N, eta, xi)
                    depth = zz[:, None] - z
                    ue, vn = on_grid[key](t_s[..., None], depth)
                    ue, vn = np.broadcast_to(ue, depth.shape), np.broadcast_to(vn, depth.shape)
                    a = angle[key]
                    comp = ue * np.cos(a) + vn * np.sin(a) if name == "u" else -ue * np.sin(a) + vn * np.cos(a)
                    np.copyto(comp, 0.0, where=mask <= 0)  # land (in place: np.where costs 2 passes)
                    with lock:
                        vel[name][start:start + tt.size] = comp
        finally:
            with lock:
                nc.close()
    log.info("wrote synthetic ROMS file %s (%d x %d rho points, %d levels, %d snapshots)", path, n_eta, n_xi,
             n_levels, times.size)
    return path

"""Ocean sampling: 100,000 along-path samples on txla_full_grid.nc (300 x 191 rho points, 30
levels, two snapshots): ours (compiled cell walk + local bilinear inverse, s-levels per column), after open,
against two baselines on the same points in the same run. Both start the straightforward way:
destagger, rotate and compute every level's depth with xarray on the whole grid. Then

* per-point (the issue's baseline): for each point, the nearest rho point, ``isel`` its column,
  ``interp`` in time, ``np.interp`` in depth; timed on the first N_PER_POINT points and scaled
  to all (it is linear in the number of points; the full run would take minutes);
* Delaunay (a strong vectorised baseline): scipy LinearNDInterpolator of every level's u, v and
  z at all points at once, then linear in depth and time.

BLAS is held to one thread (OpenBLAS threads fighting over 2 busy cores made the Delaunay step
5x slower)."""

from __future__ import annotations

import ctypes
import time
from pathlib import Path

import numpy as np
import xarray as xr
from scipy.interpolate import LinearNDInterpolator

from pipeline import geo
from pipeline.ocean import open_reader
from pipeline.ocean.base import OK

FILE = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "roms" / "txla_full_grid.nc"
N_SAMPLES = 100_000
N_PATHS = 20
N_PER_POINT = 300


def single_thread_blas() -> list[str]:
    """Set every loaded OpenBLAS (numpy's and scipy's) to one thread; returns the libraries."""
    done = []
    for line in Path("/proc/self/maps").read_text().splitlines():
        path = line.split()[-1]
        if "openblas" in path and path not in done:
            lib = ctypes.CDLL(path)
            for fn in ("scipy_openblas_set_num_threads64_", "scipy_openblas_set_num_threads", "openblas_set_num_threads"):
                if hasattr(lib, fn):
                    getattr(lib, fn)(1)
                    done.append(path)
                    break
    return done


def along_paths(reader, n: int = N_SAMPLES, n_paths: int = N_PATHS, seed: int = 0):
    """Glider-like tracks: straight 0.25 m/s paths from random sea points deeper than 100 m,
    2 s samples, a 0-60 m sawtooth at 0.1 m/s vertical speed, over the file's time span."""
    rng = np.random.default_rng(seed)
    sea = np.argwhere((reader.water & (reader.vertical.h_m > 100.0))[5:-5, 5:-5]) + 5
    starts = sea[rng.integers(0, len(sea), n_paths)]
    per = n // n_paths
    elapsed = np.arange(per) * 2.0
    lat0, lon0 = reader.grid.lat[tuple(starts.T)], reader.grid.lon[tuple(starts.T)]
    heading = rng.uniform(0, 360, n_paths)
    lat, lon = geo.forward(lat0[:, None], lon0[:, None], heading[:, None], 0.25 * elapsed[None, :])
    depth = 60.0 - np.abs((0.1 * elapsed) % 120.0 - 60.0)
    span = (reader.times[-1] - reader.times[0]) / np.timedelta64(1, "s")
    times = reader.times[0] + (elapsed / elapsed[-1] * span * 0.999).astype("timedelta64[s]")
    shape = (n_paths, per)
    return (np.broadcast_to(times, shape).ravel(), lat.ravel(), lon.ravel(), np.broadcast_to(depth, shape).ravel())


def rho_fields(path: Path) -> xr.Dataset:
    """East/north currents and level heights z at rho points with xarray (the straightforward way)."""
    ds = xr.open_dataset(path)
    u = ds.u.where(ds.mask_u > 0, 0.0).rename(xi_u="xi_rho").drop_vars(["lon_u", "lat_u"])
    v = ds.v.where(ds.mask_v > 0, 0.0).rename(eta_v="eta_rho").drop_vars(["lon_v", "lat_v"])
    u = u.rename(eta_u="eta_rho")
    v = v.rename(xi_v="xi_rho")
    u_rho = (0.5 * (u.shift(xi_rho=1) + u)).pad(xi_rho=(0, 1))  # rho i = mean of u faces i-1 and i
    v_rho = (0.5 * (v.shift(eta_rho=1) + v)).pad(eta_rho=(0, 1))
    ang = ds.angle.drop_vars(["lon_rho", "lat_rho"])
    z0 = ds.hc * ds.s_rho + (ds.h - ds.hc) * ds.Cs_r
    z = (z0 + ds.zeta * (1 + z0 / ds.h)).drop_vars(["lon_rho", "lat_rho"])  # Vtransform 1
    out = xr.Dataset({"east": u_rho * np.cos(ang) - v_rho * np.sin(ang), "north": u_rho * np.sin(ang) + v_rho * np.cos(ang),
                      "z": z.transpose("ocean_time", "s_rho", "eta_rho", "xi_rho"),
                      "zeta": ds.zeta.drop_vars(["lon_rho", "lat_rho"])})
    return out.assign(lat=ds.lat_rho.drop_vars(["lon_rho", "lat_rho"]), lon=ds.lon_rho.drop_vars(["lon_rho", "lat_rho"]),
                      water=ds.mask_rho.drop_vars(["lon_rho", "lat_rho"]) > 0).load()


def baseline_per_point(grid: xr.Dataset, times, lat, lon, depth):
    """Nearest rho point, its column with isel, interp in time, np.interp in depth; one point at a time."""
    glat, glon = grid.lat.values, grid.lon.values
    u, v = np.full(lat.size, np.nan), np.full(lat.size, np.nan)
    for n in range(lat.size):
        d2 = (glat - lat[n]) ** 2 + ((glon - lon[n]) * np.cos(np.deg2rad(lat[n]))) ** 2
        j, i = np.unravel_index(np.argmin(d2), d2.shape)
        col = grid[["east", "north", "z", "zeta"]].isel(eta_rho=j, xi_rho=i).interp(ocean_time=times[n])
        target = float(col.zeta) - depth[n]
        u[n] = np.interp(target, col.z.values, col.east.values)
        v[n] = np.interp(target, col.z.values, col.north.values)
    return u, v


def baseline_delaunay(grid: xr.Dataset, times, lat, lon, depth):
    """Delaunay interpolation of every level at all points at once, then depth and time."""
    water = grid.water.values
    nt, nz = grid.sizes["ocean_time"], grid.sizes["s_rho"]
    stack = np.concatenate([grid.east.values, grid.north.values, grid.z.values, grid.zeta.values[:, None]], axis=1)
    values = stack.reshape(nt * (3 * nz + 1), -1).T[water.ravel()]
    interp = LinearNDInterpolator(np.c_[grid.lon.values[water], grid.lat.values[water]], values)
    cols = interp(np.c_[lon, lat]).reshape(-1, nt, 3 * nz + 1)
    t_grid = grid.ocean_time.values
    w = (times - t_grid[0]) / (t_grid[1] - t_grid[0])
    out = []
    for comp in range(2):
        per_t = []
        for k in range(nt):
            zc, val = cols[:, k, 2 * nz:3 * nz], cols[:, k, comp * nz:(comp + 1) * nz]
            target = cols[:, k, 3 * nz] - depth
            idx = np.clip((zc < target[:, None]).sum(1), 1, nz - 1)
            r = np.arange(len(idx))
            wz = np.clip((target - zc[r, idx - 1]) / (zc[r, idx] - zc[r, idx - 1]), 0, 1)
            per_t.append(val[r, idx - 1] + wz * (val[r, idx] - val[r, idx - 1]))
        out.append(per_t[0] + w * (per_t[1] - per_t[0]))
    return out[0], out[1]


def main() -> None:
    blas = single_thread_blas()
    reader = open_reader(FILE)
    pts = along_paths(reader)
    n = pts[1].size
    xr.open_dataset(FILE).u.isel(ocean_time=0).values  # warm xarray's lazy imports for every side
    t0 = time.perf_counter()
    grid = rho_fields(FILE)
    t_prep = time.perf_counter() - t0
    t0 = time.perf_counter()
    up, vp = baseline_per_point(grid, *(a[:N_PER_POINT] for a in pts))
    t_point = (time.perf_counter() - t0) * n / N_PER_POINT + t_prep
    t0 = time.perf_counter()
    ud, vd = baseline_delaunay(grid, *pts)
    t_delaunay = time.perf_counter() - t0 + t_prep
    reader = open_reader(FILE)  # fresh: its snapshots are read inside the timed call
    t0 = time.perf_counter()
    s = reader.sample(*pts)
    t_ours = time.perf_counter() - t0
    t0 = time.perf_counter()
    reader.sample(*pts)
    t_warm = time.perf_counter() - t0
    ok = s.reason == OK
    both = ok & np.isfinite(ud)
    diff = np.hypot(s.u_east_mps[both] - ud[both], s.v_north_mps[both] - vd[both])
    near = np.hypot(s.u_east_mps[:N_PER_POINT] - up, s.v_north_mps[:N_PER_POINT] - vp)
    print(f"BLAS held to 1 thread in {len(blas)} OpenBLAS libraries")
    print(f"points: {n} along {N_PATHS} paths on {FILE.name}; valid {ok.mean():.1%}")
    print(f"xarray destagger/rotate/z on the whole grid (in both baselines): {t_prep:.3f} s")
    print(f"baseline per-point (nearest + isel + interp), {N_PER_POINT} points timed, scaled to {n}: {t_point:.1f} s")
    print(f"baseline Delaunay (vectorised):               {t_delaunay:.3f} s")
    print(f"ours (after open, snapshots read in the call): {t_ours:.3f} s  (again, snapshots cached: {t_warm:.3f} s)")
    print(f"speed-up vs per-point: {t_point / t_ours:.0f}x (target >= 20x and < 1 s); vs Delaunay: {t_delaunay / t_ours:.1f}x")
    print(f"ours vs Delaunay where both valid: median {np.median(diff):.1e}, 99% {np.percentile(diff, 99):.1e} m/s; "
          f"vs nearest point: median {np.nanmedian(near):.1e} m/s")

"""A real ROMS file as the simulator's truth ocean, and its smoothed, biased copy as the model
(``[ocean] field = "roms"``, ``[model_error] kind = "smoothed"``; ``docs/simulator.md``).

A real model archive covers hours (``txla_full_grid.nc``: two snapshots 4 h apart), a glider
mission days; the file is extended in time by blending its first and last snapshot on a
periodic cycle, ``(1 - w) S_first + w S_last`` with ``w = (1 - cos(2 pi t / cycle)) / 2``
(``cycle_h``, the M2 period by default): the real spatial structure and the file's own change
between its snapshots, recurring like a tide, continuous in time (no jump where a loop would
restart). It is read through the project's ROMS reader (:func:`pipeline.ocean.roms.open_roms`):
sampling at the file time ``t_first + w (t_last - t_first)`` is that blend (the reader
interpolates linearly in time).

The model is a low-pass of the same file: u and v Gaussian-filtered on their C-grid in every
snapshot and level, with a standard deviation of ``smooth_km`` (in cells of the grid's median
spacing, land excluded by normalising the filter by the filtered mask), plus a constant bias of
``bias_mps`` on both components.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pipeline import PROJECT_ROOT
from pipeline.errors import ConfigError
from pipeline.io import netcdf_locked
from pipeline.ocean.base import AnalyticField, Coverage, Sample
from pipeline.ocean.gridded import GriddedReader

#: M2 period (h): the default blending cycle of the two snapshots
M2_H = 12.4206012
#: the truth and model cover the scenario's region widened by this (deg, about 17 km)
MARGIN_DEG = 0.15
#: a relative ``path`` is looked up here (the checkout's shared data)
SHARED_DATA = PROJECT_ROOT.parent / "shared" / "data"


def resolve(path: str) -> Path:
    """``path`` as given when absolute, else relative to :data:`SHARED_DATA`."""
    p = Path(path)
    p = p if p.is_absolute() else SHARED_DATA / p
    if not p.is_file():
        raise ConfigError(f"[ocean.options] path: ROMS file {p} not found; give an absolute path or one relative "
                          f"to {SHARED_DATA}")
    return p


@netcdf_locked
def median_cell_m(path: str) -> float:
    """Median grid spacing of the file's water points (m, from its ``pm``/``pn``)."""
    import xarray as xr

    with xr.open_dataset(resolve(path)) as ds:
        water = np.asarray(ds["mask_rho"].values) > 0.5
        return float(np.median(np.sqrt(1.0 / (ds["pm"].values * ds["pn"].values))[water]))


def _low_pass(ds, sigma_cells: float):
    """``ds`` with u and v Gaussian-filtered over eta and xi (``sigma_cells``), land masked out."""
    from scipy.ndimage import gaussian_filter

    out = ds.copy(deep=True)
    for name, mask_name in (("u", "mask_u"), ("v", "mask_v")):
        a = np.asarray(ds[name].values, float)
        water = np.asarray(ds[mask_name].values, float) > 0.5
        sig = (0.0,) * (a.ndim - 2) + (sigma_cells, sigma_cells)
        num = gaussian_filter(np.where(water, np.nan_to_num(a), 0.0), sig, mode="nearest")
        den = gaussian_filter(water.astype(float), (sigma_cells, sigma_cells), mode="nearest")
        out[name].values[...] = np.where(water, num / np.maximum(den, 1e-12), a).astype(out[name].dtype)
    return out


@functools.lru_cache(maxsize=8)
@netcdf_locked
def reader(path: str, smooth_km: float, lat_deg: tuple[float, float], lon_deg: tuple[float, float]) -> GriddedReader:
    """The ROMS reader of ``path`` (``smooth_km`` > 0: of its low-pass, filtered on the whole
    grid) cut to the box ``lat_deg`` x ``lon_deg`` widened by :data:`MARGIN_DEG` (the reader
    stacks whole snapshots per call: a cut grid samples many times faster), cached per process."""
    import xarray as xr

    from pipeline.ocean.plan import index_box
    from pipeline.ocean.roms import open_roms

    p = resolve(path)
    ds = xr.open_dataset(p).load()
    if smooth_km > 0:
        ds = _low_pass(ds, smooth_km * 1e3 / median_cell_m(path))
    name = p.stem if smooth_km <= 0 else f"{p.stem}-lowpass-{smooth_km:g}km"
    whole = open_roms(ds, name)
    box = index_box(whole, np.asarray(lat_deg, float), np.asarray(lon_deg, float), MARGIN_DEG)
    return open_roms(whole.subset(box, slice(None), float("inf")).load(), name)


@dataclass
class RomsCycle(AnalyticField):
    """A real ROMS file extended in time (its first and last snapshot blended on ``cycle_h``),
    optionally low-passed over ``smooth_km`` and biased by ``bias_mps`` (both components), over
    the box of ``lat_range_deg`` x ``lon_range_deg``; NaN with the reader's reason on land,
    below the bottom and outside the box."""

    path: str = ""
    cycle_h: float = M2_H
    smooth_km: float = 0.0
    bias_mps: float = 0.0
    #: the box it covers (deg; the scenario's region, :data:`MARGIN_DEG` added)
    lat_range_deg: tuple[float, float] = (-90.0, 90.0)
    lon_range_deg: tuple[float, float] = (-180.0, 180.0)

    def __post_init__(self) -> None:
        if self.cycle_h <= 0:
            raise ConfigError(f"[ocean.options] cycle_h must be > 0 h, got {self.cycle_h!r}")
        self._reader = reader(self.path, float(self.smooth_km), tuple(self.lat_range_deg), tuple(self.lon_range_deg))
        self.attrs = {"source": str(resolve(self.path)), "cycle_h": self.cycle_h, "smooth_km": self.smooth_km,
                      "bias_mps": self.bias_mps}

    def coverage(self) -> Coverage:
        c = self._reader.coverage()
        return Coverage(np.datetime64("1900-01-01", "ns"), np.datetime64("2200-01-01", "ns"), c.lat_min_deg,
                        c.lat_max_deg, c.lon_min_deg, c.lon_max_deg, c.max_depth_m)

    def bathymetry_m(self, lat, lon) -> np.ndarray:
        """The file's bottom depth ``h`` (m) at the points (bilinear in the cell; NaN outside the
        box): the model hindcast's bathymetry (:func:`pipeline.sim.fields.write_hindcast`)."""
        lat, lon = np.broadcast_arrays(np.asarray(lat, float), np.asarray(lon, float))
        h = self._reader.vertical.h_m
        j, i, fy, fx, inside = self._reader.grid.locate(lat, lon)
        j, i = np.clip(j, 0, h.shape[0] - 2), np.clip(i, 0, h.shape[1] - 2)
        out = ((1 - fy) * ((1 - fx) * h[j, i] + fx * h[j, i + 1]) + fy * ((1 - fx) * h[j + 1, i] + fx * h[j + 1, i + 1]))
        return np.where(inside, out, np.nan).reshape(lat.shape)

    def _file_times(self, times: np.ndarray) -> np.ndarray:
        t_s = (times - self.epoch).astype("timedelta64[ns]").astype(np.int64) / 1e9
        w = 0.5 * (1.0 - np.cos(2.0 * np.pi * t_s / (self.cycle_h * 3600.0)))
        t0, t1 = self._reader.times[0], self._reader.times[-1]
        return t0 + np.rint(w * (t1 - t0).astype(np.int64)).astype("timedelta64[ns]")

    def sample(self, times, lats, lons, depths) -> Sample:
        times, lats, lons, depths = np.broadcast_arrays(np.asarray(times, "datetime64[ns]"), np.asarray(lats, float),
                                                        np.asarray(lons, float), np.asarray(depths, float))
        s = self._reader.sample(self._file_times(times), lats, lons, depths)
        return Sample(s.u_east_mps + self.bias_mps, s.v_north_mps + self.bias_mps, s.reason)

    def velocity(self, t_s, lat, lon, depth):
        times = self.epoch + np.rint(np.asarray(t_s, float) * 1e9).astype("timedelta64[ns]")
        s = self.sample(times, lat, lon, depth)
        return s.u_east_mps, s.v_north_mps


__all__ = ["M2_H", "RomsCycle", "median_cell_m", "reader", "resolve"]

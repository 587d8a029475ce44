"""A toy ocean product, the whole of what a new product needs: one module with an
:class:`~pipeline.ocean.product.OceanProduct` subclass (``PRODUCT``); registering it
(:func:`pipeline.ocean.product.register`) is the only other step.

Its files: NetCDF with the global attribute ``toy_product = 1``, currents ``east`` / ``north``
(m/s) on ``(hour, row, col)``, 1-D ``lat(row)`` / ``lon(col)`` (deg) and ``hour`` (hours since a
date); no levels. :func:`write` makes one with a known current, so that what fetch caches and
the reader samples can be checked against it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import xarray as xr

from pipeline.ocean.gridded import GriddedReader, Snapshot
from pipeline.ocean.product import Box, OceanProduct, ProductMetadata
from pipeline.ocean.roms import decode_times
from pipeline.ocean.sampler import CurvilinearGrid
from pipeline.ocean.vertical import Depthless


class ToyProduct(OceanProduct):
    name = "toy"
    description = "toy currents on (hour, row, col), for the registry's test"

    def guess_can_open(self, ds: xr.Dataset) -> bool:
        return int(ds.attrs.get("toy_product", 0)) == 1

    def open(self, ds: xr.Dataset, name: str, options: dict | None = None) -> GriddedReader:
        lon, lat = np.meshgrid(np.asarray(ds["lon"].values, float), np.asarray(ds["lat"].values, float))

        def load(k0: int, k1: int) -> list[Snapshot]:
            east, north = (np.asarray(ds[v].isel(hour=slice(k0, k1)).values, float) for v in ("east", "north"))
            return [Snapshot(east[n], north[n], np.zeros(lat.shape)) for n in range(k1 - k0)]

        def cut(box: Box, times: slice, max_depth_m: float) -> xr.Dataset:
            j0, j1, i0, i1 = box
            return ds[["east", "north", "lat", "lon", "hour"]].isel(hour=times, row=slice(j0, j1 + 1),
                                                                    col=slice(i0, i1 + 1))

        meta = ProductMetadata(kind=self.name, variables=("east", "north"), time_dim="hour", y_dim="row", x_dim="col",
                               depth_dim=None, coords=("hour", "lat", "lon"), vertical="none")
        sea = np.ones(lat.shape, bool)
        return GriddedReader(name=name, grid=CurvilinearGrid(lat, lon), times=decode_times(ds["hour"], name),
                             load=load, water=sea, interior=sea, vertical=Depthless(), meta=meta, cut=cut,
                             attrs={"assumed": {}}, close=ds.close)


PRODUCT = ToyProduct()


def write(path: Path, *, east_mps: float, north_mps: float, lat_deg=(28.0, 29.0), lon_deg=(-90.0, -89.0),
          start: str = "2009-11-19T00:00", hours: int = 48) -> Path:
    """A toy file: a uniform current (``east_mps``, ``north_mps``) over the box, hourly."""
    lat = np.linspace(*lat_deg, 41)
    lon = np.linspace(*lon_deg, 41)
    shape = (hours, lat.size, lon.size)
    ds = xr.Dataset({"east": (("hour", "row", "col"), np.full(shape, east_mps), {"units": "m s-1"}),
                     "north": (("hour", "row", "col"), np.full(shape, north_mps), {"units": "m s-1"}),
                     "lat": ("row", lat), "lon": ("col", lon),
                     "hour": ("hour", np.arange(hours, dtype=float), {"units": f"hours since {start}"})},
                    attrs={"toy_product": 1})
    ds.to_netcdf(path)
    return path

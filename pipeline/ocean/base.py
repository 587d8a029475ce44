"""The one small interface every ocean reader implements (xarray-backend style):
open (a product's :meth:`~pipeline.ocean.product.OceanProduct.open`, through
:func:`pipeline.ocean.open_reader`), ``coverage()``, ``sample()``, ``close()``.

Analytic fields of :mod:`pipeline.ocean.zoo` implement the same interface, so the replay and the
simulator take any of them.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

from pipeline.types import SAMPLE_REASONS

#: reason codes of :class:`Sample` (index into ``SAMPLE_REASONS``)
OK, LAND, OUTSIDE_TIME, OUTSIDE_SPACE, BELOW_BOTTOM, OUTSIDE_DEPTH = range(len(SAMPLE_REASONS))
#: attribute of a fetched subset: how many of the source's deepest levels it leaves out (0: none)
LEVELS_CUT_ATTR = "glider_replay_levels_cut"


@dataclass(frozen=True)
class Coverage:
    """What an ocean source covers: times (UTC, numpy datetime64[ns]), a lat/lon box (deg),
    and the deepest level (m, positive down; inf for depth-independent fields)."""

    time_start: np.datetime64
    time_end: np.datetime64
    lat_min_deg: float
    lat_max_deg: float
    lon_min_deg: float
    lon_max_deg: float
    max_depth_m: float = float("inf")


@dataclass(frozen=True)
class Sample:
    """Currents at sample points. ``u_east_mps`` / ``v_north_mps`` are NaN where ``reason`` != OK;
    ``reason`` holds codes OK, LAND, OUTSIDE_TIME, OUTSIDE_SPACE, BELOW_BOTTOM, OUTSIDE_DEPTH."""

    u_east_mps: np.ndarray
    v_north_mps: np.ndarray
    reason: np.ndarray

    @property
    def ok(self) -> np.ndarray:
        return self.reason == OK

    def reason_names(self) -> np.ndarray:
        return np.asarray(SAMPLE_REASONS, dtype=object)[self.reason]


@runtime_checkable
class OceanReader(Protocol):
    """An ocean source opened for sampling."""

    name: str
    #: True when the currents come from the project's synthetic generator (said in all outputs)
    synthetic: bool
    #: provenance and assumed parameters (written into outputs)
    attrs: dict[str, Any]

    def coverage(self) -> Coverage: ...

    def sample(self, times: np.ndarray, lats: np.ndarray, lons: np.ndarray, depths: np.ndarray) -> Sample:
        """Currents at points. ``times``: datetime64[ns] (UTC); ``lats``/``lons``: deg;
        ``depths``: m, positive down. All broadcast to one shape; vectorised."""
        ...

    def close(self) -> None:
        """Release the files behind the reader (nothing for analytic fields)."""
        ...


#: a field fixed on positions (:meth:`AnalyticField.on_grid`): ``(t_s, depth_m) -> (u_east_mps,
#: v_north_mps)``, t_s and depth broadcasting against the positions' shape
GridVelocity = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]


@dataclass
class AnalyticField:
    """Base of analytic fields: subclasses define ``velocity(t_s, lat, lon, depth)`` with
    t_s = seconds since ``epoch``; coverage is unbounded unless set."""

    name: str = "analytic"
    epoch: np.datetime64 = field(default_factory=lambda: np.datetime64("2009-01-01T00:00:00", "ns"))
    synthetic: bool = True
    attrs: dict[str, Any] = field(default_factory=dict)

    def coverage(self) -> Coverage:
        return Coverage(np.datetime64("1900-01-01", "ns"), np.datetime64("2200-01-01", "ns"), -90, 90, -180, 180)

    def velocity(self, t_s, lat, lon, depth) -> tuple[np.ndarray, np.ndarray]:
        raise NotImplementedError

    def on_grid(self, lat: np.ndarray, lon: np.ndarray) -> GridVelocity:
        """``velocity`` on fixed positions (deg), for a model grid evaluated at many times:
        fields override it to compute once what does not change with time and to fuse their
        terms. It equals ``velocity`` to rounding (``tests/ocean/test_zoo_grid.py``)."""
        return lambda t_s, depth: self.velocity(t_s, lat, lon, depth)

    def sample(self, times, lats, lons, depths) -> Sample:
        times, lats, lons, depths = np.broadcast_arrays(
            np.asarray(times, dtype="datetime64[ns]"), np.asarray(lats, float), np.asarray(lons, float),
            np.asarray(depths, float))
        t_s = (times - self.epoch).astype("timedelta64[ns]").astype(np.int64) / 1e9
        u, v = self.velocity(t_s, lats, lons, depths)
        u = np.broadcast_to(np.asarray(u, float), lats.shape).copy()
        v = np.broadcast_to(np.asarray(v, float), lats.shape).copy()
        return Sample(u, v, np.zeros(lats.shape, dtype=np.int8))

    def close(self) -> None:
        """Nothing to release."""

"""The one sampler behind every file reader: currents on a 2-D (curvilinear or rectilinear) grid
of rho points, in snapshots, with s-coordinate levels (ROMS), fixed depth levels, or none.

Sampling is vectorised: a compiled cell walk + local bilinear inverse horizontally (at constant s
or at a fixed level), linear in depth within the column at the point, linear in time between the
two snapshots around each time. Points on land, outside the grid, outside the time span or below the
bottom get NaN and a reason code; nothing is clamped or extrapolated. Above the shallowest level
(and, in ROMS, between the deepest rho level and the bottom) the current of the nearest level is
used: those half-cells are inside the model and that is the model's value there. A fetched subset
that left out the source's deepest levels (``cut_bottom``) gives ``outside_depth`` below its
deepest level instead. Times inside
a gap of the snapshots longer than 1.5 median steps (a missing file) are ``outside_time``.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numba import njit

import xarray as xr

from pipeline.io import netcdf_locked
from pipeline.ocean.base import BELOW_BOTTOM, LAND, OK, OUTSIDE_DEPTH, OUTSIDE_SPACE, OUTSIDE_TIME, Coverage, Sample
from pipeline.ocean.product import Box, ProductMetadata
from pipeline.ocean.sampler import CurvilinearGrid, corners_all
from pipeline.ocean.vertical import VerticalCoordinate

#: memory for cached snapshots (bytes); at least two are always kept
CACHE_BYTES = 512 * 2**20
#: points interpolated per vectorised pass (their temporaries take about 0.5 kB a point)
SAMPLE_CHUNK = 65_536
#: a source whose snapshots all fit in this (bytes; a fetched subset of a mission, typically
#: 1-80 MB) is read in one go at its first sample and kept stacked: the flights sample it
#: hundreds of times per mission, and reading and stacking the snapshots each time cost more than
#: the interpolation (while they are stacked, twice this at most is held)
WHOLE_BYTES = 256 * 2**20


@dataclass
class Snapshot:
    """One time's currents on the rho grid: east/north (N, ny, nx) (or (ny, nx) without levels),
    and the free surface (ny, nx; zeros when the product has none)."""

    u_east: np.ndarray
    v_north: np.ndarray
    zeta: np.ndarray


@dataclass
class GriddedReader:
    """An :class:`pipeline.ocean.base.OceanReader` over gridded snapshots, the reader of every
    product (:class:`pipeline.ocean.product.SubsettableReader`).

    ``load(k0, k1)`` returns the :class:`Snapshot` s at ``times[k0:k1]`` (one read); ``water`` marks sea points,
    ``interior`` the points where currents exist (ROMS: all but the outer ring after
    destaggering); ``vertical`` is a :class:`pipeline.ocean.vertical.VerticalCoordinate`;
    ``meta`` says what the product is (its ``kind`` and ``variables`` are in ``attrs`` too, the
    provenance written into outputs); ``cut(box, times, max_depth_m)`` is the product's
    :meth:`subset`; ``close`` releases the files.
    """

    name: str
    grid: CurvilinearGrid
    times: np.ndarray
    load: Callable[[int, int], list[Snapshot]]
    water: np.ndarray
    interior: np.ndarray
    vertical: VerticalCoordinate
    meta: ProductMetadata
    cut: Callable[[Box, slice, float], xr.Dataset]
    synthetic: bool = False
    attrs: dict[str, Any] = field(default_factory=dict)
    close: Callable[[], None] = lambda: None

    def __post_init__(self) -> None:
        self.times = np.asarray(self.times, "datetime64[ns]")
        self._cache: OrderedDict[int, Snapshot] = OrderedDict()
        self.attrs = {"source": self.name, "kind": self.meta.kind, "variables": list(self.meta.variables),
                      "levels_cut": self.meta.levels_cut, **self.attrs}
        self._whole: tuple[np.ndarray, np.ndarray, np.ndarray] | None | bool = None
        self.load, self.close = netcdf_locked(self.load), netcdf_locked(self.close)  # they read the files

    def subset(self, box: Box, times: slice, max_depth_m: float) -> xr.Dataset:
        """The source over the index ``box`` (j0, j1, i0, i1, inclusive), the snapshots ``times``
        and the levels down to below ``max_depth_m`` (m; inf: all), lazily (see
        :class:`pipeline.ocean.product.SubsettableReader`)."""
        return self.cut(box, times, max_depth_m)

    def _stacked_all(self) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """Every snapshot stacked (east, north, zeta with a leading time axis), read once, when
        they fit in :data:`WHOLE_BYTES`; None otherwise (then they are read through the cache)."""
        if self._whole is None:
            first = self.snapshot(0)
            size = sum(a.nbytes for a in (first.u_east, first.v_north, first.zeta))
            self._whole = False
            if self.times.size * size <= WHOLE_BYTES:
                snaps = self.load(0, self.times.size)
                self._whole = tuple(np.stack([getattr(sn, a) for sn in snaps]) for a in ("u_east", "v_north", "zeta"))
        return self._whole or None

    def snapshot(self, k: int) -> Snapshot:
        """The snapshot at ``times[k]`` (cached, least recently used dropped)."""
        if k not in self._cache:
            self._store(int(k), self.load(int(k), int(k) + 1))
        self._cache.move_to_end(k)
        return self._cache[k]

    def _store(self, k0: int, snaps: list[Snapshot]) -> None:
        for n, snap in enumerate(snaps):
            self._cache[k0 + n] = snap
            self._cache.move_to_end(k0 + n)
        size = sum(a.nbytes for a in (snaps[0].u_east, snaps[0].v_north, snaps[0].zeta))
        while len(self._cache) > max(2, CACHE_BYTES // size):
            self._cache.popitem(last=False)

    def _prefetch(self, ks: np.ndarray) -> None:
        """Read the missing snapshots among ``ks`` in runs of consecutive indices (one read per
        run) when they fit in the cache; otherwise they are read one by one as needed."""
        missing = np.array(sorted(set(ks.tolist()) - set(self._cache)), dtype=int)
        if missing.size < 2:
            return
        first = self.load(int(missing[0]), int(missing[0]) + 1)
        size = sum(a.nbytes for a in (first[0].u_east, first[0].v_north, first[0].zeta))
        if (len(self._cache) + missing.size) * size > CACHE_BYTES:
            return
        self._store(int(missing[0]), first)
        rest = missing[1:]
        for run in np.split(rest, np.flatnonzero(np.diff(rest) != 1) + 1):
            if run.size:
                self._store(int(run[0]), self.load(int(run[0]), int(run[-1]) + 1))

    def column_z_m(self, k: int, j: int, i: int) -> np.ndarray:
        """Heights z (m, positive up, bottom first) of the levels of rho column (j, i) at
        ``times[k]`` (s-coordinates with that snapshot's zeta; fixed levels: minus their depths)."""
        try:
            return self.vertical.column_z_m(j, i, lambda: self.snapshot(k).zeta[j, i])
        except ValueError as exc:
            raise ValueError(f"{self.name}: {exc}") from None

    def coverage(self) -> Coverage:
        max_depth = self.vertical.max_depth_m(self.water)
        lon = self.grid.lon
        return Coverage(self.times[0], self.times[-1], float(self.grid.lat.min()), float(self.grid.lat.max()),
                        float(lon.min()), float(lon.max()), max_depth)

    def sample(self, times, lats, lons, depths) -> Sample:
        """Currents (east, north; m/s) at the points; see the module docstring."""
        times, lats, lons, depths = np.broadcast_arrays(
            np.asarray(times, "datetime64[ns]"), np.asarray(lats, float), np.asarray(lons, float),
            np.asarray(depths, float))
        shape = lats.shape
        t = times.ravel().astype(np.int64)
        nat = np.isnat(times.ravel())
        tk = self.times.astype(np.int64)
        reason = np.full(t.size, OK, np.int8)
        if tk.size == 1:
            k = np.zeros(t.size, np.intp)
            w = np.zeros(t.size)
            reason[(t != tk[0]) | nat] = OUTSIDE_TIME
        else:
            k = np.clip(np.searchsorted(tk, t, side="right") - 1, 0, tk.size - 2)
            step = np.diff(tk)
            w = (t - tk[k]) / step[k].astype(float)
            # a gap in the snapshots (a missing file) is not interpolated across
            gap = step[k] > 1.5 * np.median(step)
            reason[(t < tk[0]) | (t > tk[-1]) | nat | (gap & (t != tk[k]) & (t != tk[k + 1]))] = OUTSIDE_TIME
        j, i, fy, fx, inside = self.grid.locate(lats.ravel(), lons.ravel())
        free = reason == OK
        reason[free & ~(inside & corners_all(self.interior, j, i))] = OUTSIDE_SPACE
        free = reason == OK
        reason[free & ~corners_all(self.water, j, i)] = LAND
        depth = np.maximum(depths.ravel(), 0.0)  # a few decimetres above the surface read as the surface
        reason[(reason == OK) & ~np.isfinite(depth)] = OUTSIDE_SPACE
        u = np.full(t.size, np.nan)
        v = np.full(t.size, np.nan)
        ok = reason == OK
        needed = np.unique(k[ok])
        for ks, stacked, sel in self._groups(needed, ok, k):
            for c in range(0, sel.size, SAMPLE_CHUNK):
                part = sel[c:c + SAMPLE_CHUNK]
                args = (j[part], i[part], fy[part], fx[part], depth[part])
                u0, v0, why0 = self._at(stacked, np.searchsorted(ks, k[part]), *args)
                if tk.size > 1:
                    u1, v1, why1 = self._at(stacked, np.searchsorted(ks, k[part] + 1), *args)
                    ww = w[part]
                    u0, v0, why0 = u0 + ww * (u1 - u0), v0 + ww * (v1 - v0), np.maximum(why0, why1)
                u[part], v[part] = u0, v0
                reason[part] = why0
        bad = ~(np.isfinite(u) & np.isfinite(v))
        reason[(reason == OK) & bad] = self.vertical.nan_reason
        u[reason != OK] = np.nan
        v[reason != OK] = np.nan
        return Sample(u.reshape(shape), v.reshape(shape), reason.reshape(shape))

    def _groups(self, needed: np.ndarray, ok: np.ndarray, k: np.ndarray):
        """(ks, stacked, sel) per group of the snapshot intervals ``needed``: the snapshot indices
        ``ks``, their stacked (east, north, zeta) and the points ``sel`` (of ``ok``, interval
        ``k``) they serve. One group over the whole source when it is kept stacked
        (:meth:`_stacked_all`); else groups whose snapshots fit in the cache."""
        if not needed.size:
            return
        whole = self._stacked_all()
        if whole is not None:
            yield np.arange(self.times.size), whole, np.flatnonzero(ok)
            return
        snap = self.snapshot(int(needed[0]))
        size = sum(a.nbytes for a in (snap.u_east, snap.v_north, snap.zeta))
        per_group = max(1, CACHE_BYTES // size // 2 - 1)  # intervals whose snapshots fit in memory
        for group in np.array_split(needed, -(-needed.size // per_group)):
            sel = np.flatnonzero(ok & (k >= group[0]) & (k <= group[-1]))
            ks = np.union1d(group, group + 1) if self.times.size > 1 else group
            self._prefetch(ks)
            snaps = [self.snapshot(int(q)) for q in ks]
            yield ks, tuple(np.stack([getattr(sn, a) for sn in snaps]) for a in ("u_east", "v_north", "zeta")), sel

    def _at(self, stacked, q, j, i, fy, fx, depth):
        """Currents at located points from stacked snapshots (``stacked`` = east, north, zeta
        with a leading snapshot axis; ``q`` = each point's snapshot): (u, v, reason) with reason
        OK, BELOW_BOTTOM or OUTSIDE_DEPTH (below the deepest level of a ``cut_bottom`` subset)."""
        wts = ((1 - fy) * (1 - fx), (1 - fy) * fx, fy * (1 - fx), fy * fx)
        east, north, zeta_all = stacked
        ny, nx = self.grid.shape
        cell = j * nx + i
        corners = (cell, cell + 1, cell + nx, cell + nx + 1)  # flat indices in one 2-D field
        in_snap = q * (ny * nx)

        def horiz(a2):
            flat = a2.ravel()
            return sum(flat.take(c) * wc for c, wc in zip(corners, wts))

        def horiz_q(a3):
            flat = a3.ravel()
            return sum(flat.take(in_snap + c) * wc for c, wc in zip(corners, wts))

        found = self.vertical.bracket(depth, horiz, lambda: horiz_q(zeta_all))
        if found is None:
            return horiz_q(east), horiz_q(north), np.full(j.size, OK, np.int8)
        lo, hi, wz, below, cut = found
        u, v = np.empty(j.size), np.empty(j.size)
        _between_levels(east, north, q, lo, hi, wz, j, i, *wts, u, v)
        why = np.where(below, BELOW_BOTTOM, np.where(cut, OUTSIDE_DEPTH, OK)).astype(np.int8)
        return u, v, why


@njit(cache=True, nogil=True)
def _corners(a4, q, lev, j, i, w00, w01, w10, w11):
    """Bilinear value of the (snapshot, level, eta, xi) array ``a4`` in cell (j, i)."""
    acc = 0.0
    acc += a4[q, lev, j, i] * w00
    acc += a4[q, lev, j, i + 1] * w01
    acc += a4[q, lev, j + 1, i] * w10
    acc += a4[q, lev, j + 1, i + 1] * w11
    return acc


@njit(cache=True, nogil=True)
def _between_levels(east, north, q, lo, hi, wz, j, i, w00, w01, w10, w11, u, v):
    """East/north currents at the points: bilinear (corner weights ``w00`` .. ``w11``) in their
    cells at the levels ``lo`` and ``hi`` of their snapshots ``q``, linear between the two with
    the weight ``wz`` of ``hi`` (written into ``u``/``v``)."""
    for p in range(q.size):
        w = (w00[p], w01[p], w10[p], w11[p])
        a_lo = _corners(east, q[p], lo[p], j[p], i[p], *w)
        a_hi = _corners(east, q[p], hi[p], j[p], i[p], *w)
        u[p] = a_lo + wz[p] * (a_hi - a_lo)
        a_lo = _corners(north, q[p], lo[p], j[p], i[p], *w)
        a_hi = _corners(north, q[p], hi[p], j[p], i[p], *w)
        v[p] = a_lo + wz[p] * (a_hi - a_lo)

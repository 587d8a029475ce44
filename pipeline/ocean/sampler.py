"""Horizontal lookup on curvilinear grids: a compiled walk over the cells plus a local inverse of
the bilinear cell mapping (exact for the bilinear interpolant, no triangulation).

``CurvilinearGrid.locate`` finds, for every query point, the grid cell (j, i)-(j+1, i+1) that
contains it and the fractional position (fy, fx) in [0, 1]^2 inside it (the bilinear weights
of its corners). Points outside every cell are reported, never clamped.

How. Each point starts in the cell of its pixel in a lookup raster over the grid's bounding box
(the cell of the grid node nearest the pixel's centre, from a k-d tree, built once per grid; a
call with fewer points than the grid has nodes, before the raster exists, starts each point at its
own nearest node instead). The bilinear map of that cell is inverted by Newton's method; while the
point falls outside the cell, the walk steps towards it (by the cells the inverse overshoots) and
inverts again. A cell holds a point only where the inverse has converged inside it (a cell far
from the point can send an unconverged Newton iterate into [0, 1]^2). A point on the shared edge of
two cells goes to the lower one. A point the walk cannot place within :data:`_WALK_STEPS` cells
(it reached the grid's edge, or a cell so skewed that the walk circles) is tried in the cells
around its nearest grid node, as a last resort; a point no cell holds is outside.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from scipy.spatial import cKDTree

from pipeline import geo

#: Newton steps always taken, at most, and the step in (s, t) below which the inverse has converged
_NEWTON_STEPS = 5
_NEWTON_MAX = 30
_CONVERGED = 1e-12
_EPS = 1e-9
#: cells a point may walk from its raster cell before the nearest-node fallback takes it
_WALK_STEPS = 64
#: the lookup raster has as many pixels along each axis of the bounding box as the grid has nodes
#: (a coarser start costs the walk a step or two, a finer raster its k-d tree queries when a reader
#: opens), at most this many in all
_RASTER_MAX = 1_000_000


def _unit_xyz(lat_deg: np.ndarray, lon_deg: np.ndarray) -> np.ndarray:
    la, lo = np.deg2rad(lat_deg), np.deg2rad(lon_deg)
    return np.stack([np.cos(la) * np.cos(lo), np.cos(la) * np.sin(lo), np.sin(la)], axis=-1)


@njit(cache=True, nogil=True)
def _invert_cell(flat_lat, flat_lon, nx, cj, ci, qlat, qlon, coslat):
    """Newton inverse (s, t, converged) of the bilinear map of cell (cj, ci) at one point, in a
    local plane (east = dlon * cos(lat), north = dlat, in degrees) centred on the point; s, t kept
    in [-2, 3]. :data:`_NEWTON_STEPS` steps always (a well-shaped cell has converged by then), up
    to :data:`_NEWTON_MAX` until a step moves (s, t) by less than :data:`_CONVERGED`."""
    k = cj * nx + ci
    x00, y00 = (flat_lon[k] - qlon) * coslat, flat_lat[k] - qlat
    x10, y10 = (flat_lon[k + 1] - qlon) * coslat, flat_lat[k + 1] - qlat
    x01, y01 = (flat_lon[k + nx] - qlon) * coslat, flat_lat[k + nx] - qlat
    x11, y11 = (flat_lon[k + nx + 1] - qlon) * coslat, flat_lat[k + nx + 1] - qlat
    s = 0.5
    t = 0.5
    step = np.inf
    for n in range(_NEWTON_MAX):
        if n >= _NEWTON_STEPS and step <= _CONVERGED:
            break
        a, b = 1 - s, 1 - t
        fx_ = b * (a * x00 + s * x10) + t * (a * x01 + s * x11)
        fy_ = b * (a * y00 + s * y10) + t * (a * y01 + s * y11)
        dxs = b * (x10 - x00) + t * (x11 - x01)
        dys = b * (y10 - y00) + t * (y11 - y01)
        dxt = a * (x01 - x00) + s * (x11 - x10)
        dyt = a * (y01 - y00) + s * (y11 - y10)
        det = dxs * dyt - dxt * dys
        if not abs(det) > 1e-30:
            det = 1e-30
        s_new = s - (dyt * fx_ - dxt * fy_) / det
        t_new = t - (-dys * fx_ + dxs * fy_) / det
        s_new = -2.0 if s_new < -2.0 else (3.0 if s_new > 3.0 else s_new)
        t_new = -2.0 if t_new < -2.0 else (3.0 if t_new > 3.0 else t_new)
        step = max(abs(s_new - s), abs(t_new - t))
        s, t = s_new, t_new
    return s, t, step <= _CONVERGED


@njit(cache=True, nogil=True)
def _inside(x):
    return x >= -_EPS and x <= 1 + _EPS


@njit(cache=True, nogil=True)
def _clip01(x):
    return min(max(x, 0.0), 1.0)


@njit(cache=True, nogil=True)
def _holds(flat_lat, flat_lon, nx, cj, ci, qlat, qlon, coslat):
    """(s, t, contains): the inverse in cell (cj, ci) and whether it converged inside the cell."""
    s, t, ok = _invert_cell(flat_lat, flat_lon, nx, cj, ci, qlat, qlon, coslat)
    return s, t, ok and _inside(s) and _inside(t)


@njit(cache=True, nogil=True)
def _place(p, cj, ci, s, t, flat_lat, flat_lon, nx, qlat, qlon, coslat, j, i, fy, fx, found):
    """Write point p as found in cell (cj, ci) at (s, t). A point on the lower edge of its cell
    (within _EPS; a grid node, say) goes to the cell below it when that cell holds it too: ties
    go to the lower index, whichever cell was tried first."""
    if s < _EPS and ci > 0:
        s2, t2, ok = _holds(flat_lat, flat_lon, nx, cj, ci - 1, qlat, qlon, coslat)
        if ok:
            ci, s, t = ci - 1, s2, t2
    if t < _EPS and cj > 0:
        s2, t2, ok = _holds(flat_lat, flat_lon, nx, cj - 1, ci, qlat, qlon, coslat)
        if ok:
            cj, s, t = cj - 1, s2, t2
    j[p], i[p], fx[p], fy[p], found[p] = cj, ci, _clip01(s), _clip01(t), True


@njit(cache=True, nogil=True)
def _raster_cells(qlat, qlon, raster, lat0, lon0, dlat, dlon, out):
    """The raster's cell (flat index over the (ny-1, nx-1) cells) under each point."""
    nyr, nxr = raster.shape
    for p in range(qlat.size):
        py = min(max(int((qlat[p] - lat0) / dlat), 0), nyr - 1)
        px = min(max(int((qlon[p] - lon0) / dlon), 0), nxr - 1)
        out[p] = raster[py, px]


@njit(cache=True, nogil=True)
def _walk(qlat, qlon, coslat, flat_lat, flat_lon, ny, nx, start, j, i, fy, fx, found):
    """Locate every point by walking from its ``start`` cell (outputs written in place; points
    not found are left for :func:`_around_node`)."""
    for p in range(qlat.size):
        cj, ci = start[p] // (nx - 1), start[p] % (nx - 1)
        for _ in range(_WALK_STEPS):
            s, t, converged = _invert_cell(flat_lat, flat_lon, nx, cj, ci, qlat[p], qlon[p], coslat[p])
            if not (s == s and t == t):
                break
            if _inside(s) and _inside(t):
                if converged:
                    _place(p, cj, ci, s, t, flat_lat, flat_lon, nx, qlat[p], qlon[p], coslat[p], j, i, fy, fx, found)
                break  # unconverged inside the cell: the fallback decides
            di = int(np.floor(s)) if not _inside(s) else 0
            dj = int(np.floor(t)) if not _inside(t) else 0
            nj, ni = min(max(cj + dj, 0), ny - 2), min(max(ci + di, 0), nx - 2)
            if nj == cj and ni == ci:
                break  # against the grid's edge
            cj, ci = nj, ni


@njit(cache=True, nogil=True)
def _around_node(qlat, qlon, coslat, flat_lat, flat_lon, ny, nx, node, j, i, fy, fx, found):
    """The last resort for the points the walk left: the first of the four cells around each
    point's nearest node (``node``) that holds it; a point none holds keeps the node's own cell
    (and its inverse there, clipped to [0, 1]) with ``found`` False."""
    for p in range(qlat.size):
        jn, in_ = node[p] // nx, node[p] % nx
        for n, (dj, di) in enumerate(((0, 0), (0, -1), (-1, 0), (-1, -1))):
            cj, ci = min(max(jn + dj, 0), ny - 2), min(max(in_ + di, 0), nx - 2)
            s, t, ok = _holds(flat_lat, flat_lon, nx, cj, ci, qlat[p], qlon[p], coslat[p])
            if ok:
                _place(p, cj, ci, s, t, flat_lat, flat_lon, nx, qlat[p], qlon[p], coslat[p], j, i, fy, fx, found)
                break
            if n == 0:
                j[p], i[p], fx[p], fy[p] = cj, ci, _clip01(s), _clip01(t)


class CurvilinearGrid:
    """A 2-D grid of points ``lat_deg``/``lon_deg`` (shape (ny, nx), any longitude convention;
    the grid may not span more than 180 degrees of longitude).

    Parameters
    ----------
    lat_deg, lon_deg : rho-point coordinates (deg).
    """

    def __init__(self, lat_deg: np.ndarray, lon_deg: np.ndarray):
        self.lat = np.asarray(lat_deg, float)
        self.lon = np.asarray(lon_deg, float)
        if self.lat.ndim != 2 or self.lat.shape != self.lon.shape or min(self.lat.shape) < 2:
            raise ValueError(f"grid lat/lon must be 2-D arrays of the same shape (>= 2x2), got {self.lat.shape}")
        self.shape = self.lat.shape
        self._tree = cKDTree(_unit_xyz(self.lat, self.lon).reshape(-1, 3))
        # longitudes made continuous around a reference (grids spanning < 180 deg of longitude):
        # queries are brought to the same branch once, then differences need no wrapping
        self._lon_ref = float(self.lon.flat[self.lon.size // 2])
        self._flat_lat = self.lat.ravel()
        self._flat_lon = (self._lon_ref + geo.wrap180(self.lon - self._lon_ref)).ravel()
        self._raster: tuple | None = None  # the lookup raster, built when first worth it

    def _node_cells(self, near: np.ndarray) -> np.ndarray:
        """The cell (flat index over the (ny-1, nx-1) cells) whose lower-left corner is each
        grid node ``near`` (flat index), clipped into the grid."""
        ny, nx = self.shape
        jn, in_ = np.divmod(near, nx)
        return (np.minimum(jn, ny - 2) * (nx - 1) + np.minimum(in_, nx - 2)).astype(np.int64)

    def _nearest_node(self, qlat: np.ndarray, qlon: np.ndarray) -> np.ndarray:
        return self._tree.query(_unit_xyz(qlat, qlon), k=1, workers=1)[1].astype(np.int64)

    def _start_cells(self, qlat: np.ndarray, qlon: np.ndarray) -> np.ndarray:
        """Each point's first cell: its pixel's in the lookup raster, built at the first call
        with at least as many points as the grid has nodes (each pixel holds the cell of the node
        nearest its centre); the cell of the point's own nearest node before that (a few points
        on a large grid, as a fetch plan asks, need no raster)."""
        if self._raster is None and qlat.size < self.lat.size:
            return self._node_cells(self._nearest_node(qlat, qlon))
        if self._raster is None:
            ny, nx = self.shape
            lat0, lon0 = self._flat_lat.min(), self._flat_lon.min()
            span_lat = max(self._flat_lat.max() - lat0, 1e-9)
            span_lon = max(self._flat_lon.max() - lon0, 1e-9)
            shrink = max(1.0, np.sqrt(ny * nx / _RASTER_MAX))
            nyr, nxr = max(int(ny / shrink), 1), max(int(nx / shrink), 1)
            dlat, dlon = span_lat / nyr, span_lon / nxr
            clat, clon = np.meshgrid(lat0 + (np.arange(nyr) + 0.5) * dlat, lon0 + (np.arange(nxr) + 0.5) * dlon,
                                     indexing="ij")
            cells = self._node_cells(self._nearest_node(clat.ravel(), clon.ravel()))
            self._raster = (cells.reshape(nyr, nxr).astype(np.int32), float(lat0), float(lon0), float(dlat),
                            float(dlon))
        out = np.empty(qlat.size, np.int64)
        _raster_cells(qlat, qlon, *self._raster, out)
        return out

    def locate(self, lat_deg: np.ndarray, lon_deg: np.ndarray):
        """Cells containing the points.

        Returns
        -------
        j, i : int arrays, lower-left corner of the cell (valid where ``inside``; outside, the
            cell of the nearest grid node).
        fy, fx : float arrays in [0, 1], position in the cell along eta / xi.
        inside : bool array, False for points outside the grid.
        """
        lat = np.asarray(lat_deg, float).ravel()
        lon = np.asarray(lon_deg, float).ravel()
        n = lat.size
        ny, nx = self.shape
        j = np.zeros(n, np.intp)
        i = np.zeros(n, np.intp)
        fy = np.zeros(n)
        fx = np.zeros(n)
        inside = np.zeros(n, bool)
        finite = np.isfinite(lat) & np.isfinite(lon)
        if not finite.any():
            return j, i, fy, fx, inside
        idx = np.flatnonzero(finite)
        qlat, qlon = lat[idx], self._lon_ref + geo.wrap180(lon[idx] - self._lon_ref)
        coslat = np.cos(np.deg2rad(qlat))
        found = [np.zeros(idx.size, np.intp), np.zeros(idx.size, np.intp), np.zeros(idx.size), np.zeros(idx.size),
                 np.zeros(idx.size, bool)]  # j, i, fy, fx, inside
        grid = (self._flat_lat, self._flat_lon, ny, nx)
        _walk(qlat, qlon, coslat, *grid, self._start_cells(qlat, qlon), *found)
        left = np.flatnonzero(~found[4])
        if left.size:
            rest = [np.zeros(left.size, a.dtype) for a in found]
            _around_node(qlat[left], qlon[left], coslat[left], *grid, self._nearest_node(qlat[left], qlon[left]),
                         *rest)
            for out, part in zip(found, rest):
                out[left] = part
        for out, part in zip((j, i, fy, fx, inside), found):
            out[idx] = part
        return j, i, fy, fx, inside


def corners_all(mask: np.ndarray, j, i) -> np.ndarray:
    """True where all four corners of cells (j, i) are True in the 2-D ``mask``."""
    return mask[j, i] & mask[j, i + 1] & mask[j + 1, i] & mask[j + 1, i + 1]

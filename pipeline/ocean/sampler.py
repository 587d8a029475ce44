"""Horizontal lookup on curvilinear grids: a k-d tree on the rho points plus a local inverse of
the bilinear cell mapping (exact for the bilinear interpolant, no triangulation).

``CurvilinearGrid.locate`` finds, for every query point, the grid cell (j, i)-(j+1, i+1) that
contains it and the fractional position (fy, fx) in [0, 1]^2 inside it (the bilinear weights
of its corners). Points outside every cell are reported, never clamped.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from pipeline import geo

_NEWTON_STEPS = 5
_EPS = 1e-9


def _unit_xyz(lat_deg: np.ndarray, lon_deg: np.ndarray) -> np.ndarray:
    la, lo = np.deg2rad(lat_deg), np.deg2rad(lon_deg)
    return np.stack([np.cos(la) * np.cos(lo), np.cos(la) * np.sin(lo), np.sin(la)], axis=-1)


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

    def locate(self, lat_deg: np.ndarray, lon_deg: np.ndarray):
        """Cells containing the points.

        Returns
        -------
        j, i : int arrays, lower-left corner of the cell (valid where ``inside``).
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
        _, near = self._tree.query(_unit_xyz(qlat, qlon), k=1, workers=1)
        jn, in_ = np.divmod(near, nx)
        # first guess: the cell on the side of the nearest node the point lies (projection on
        # the grid lines through the node); the four cells around the node for the rest
        cj, ci = self._guess_cell(jn, in_, qlat, qlon)
        s, t, ok = self._invert(cj[:, None], ci[:, None], qlat[:, None], qlon[:, None])
        s, t, ok = s[:, 0], t[:, 0], ok[:, 0]
        redo = np.flatnonzero(~ok)
        if redo.size:
            rj = np.clip(jn[redo, None] + np.array([0, 0, -1, -1]), 0, ny - 2)
            ri = np.clip(in_[redo, None] + np.array([0, -1, 0, -1]), 0, nx - 2)
            rs, rt, rok = self._invert(rj, ri, qlat[redo, None], qlon[redo, None])
            first = np.argmax(rok, axis=1)
            rows = np.arange(redo.size)
            cj[redo], ci[redo] = rj[rows, first], ri[rows, first]
            s[redo], t[redo], ok[redo] = rs[rows, first], rt[rows, first], rok[rows, first]
        j[idx], i[idx] = cj, ci
        fx[idx], fy[idx] = np.clip(s, 0, 1), np.clip(t, 0, 1)
        inside[idx] = ok
        return j, i, fy, fx, inside

    def _guess_cell(self, jn, in_, qlat, qlon):
        ny, nx = self.shape
        coslat = np.cos(np.deg2rad(qlat))
        node = jn * nx + in_
        lat_n, lon_n = self._flat_lat.take(node), self._flat_lon.take(node)
        dx = (qlon - lon_n) * coslat
        dy = qlat - lat_n

        def side(jo, io):  # is the point on the side of neighbour (jo, io)?
            other = jo * nx + io
            ex = (self._flat_lon.take(other) - lon_n) * coslat
            ey = self._flat_lat.take(other) - lat_n
            return dx * ex + dy * ey > 0

        ip = np.minimum(in_ + 1, nx - 1)
        jp = np.minimum(jn + 1, ny - 1)
        ci = np.where(side(jn, ip) | (in_ == 0), in_, in_ - 1)
        cj = np.where(side(jp, in_) | (jn == 0), jn, jn - 1)
        return np.clip(cj, 0, ny - 2), np.clip(ci, 0, nx - 2)

    def _invert(self, cj, ci, qlat, qlon):
        """Newton inverse of the bilinear map of cells (cj, ci) at the query points, in a local
        plane (east = dlon * cos(lat), north = dlat, in degrees) centred on each point."""
        coslat = np.cos(np.deg2rad(qlat))
        nx = self.shape[1]
        base = cj * nx + ci

        def corner(dj, di):
            k = base + (dj * nx + di)
            return (self._flat_lon.take(k) - qlon) * coslat, self._flat_lat.take(k) - qlat

        (x00, y00), (x10, y10), (x01, y01), (x11, y11) = corner(0, 0), corner(0, 1), corner(1, 0), corner(1, 1)
        s = np.full(cj.shape, 0.5)
        t = np.full(cj.shape, 0.5)
        for _ in range(_NEWTON_STEPS):
            a, b = 1 - s, 1 - t
            fx_ = b * (a * x00 + s * x10) + t * (a * x01 + s * x11)
            fy_ = b * (a * y00 + s * y10) + t * (a * y01 + s * y11)
            dxs = b * (x10 - x00) + t * (x11 - x01)
            dys = b * (y10 - y00) + t * (y11 - y01)
            dxt = a * (x01 - x00) + s * (x11 - x10)
            dyt = a * (y01 - y00) + s * (y11 - y10)
            det = dxs * dyt - dxt * dys
            det = np.where(np.abs(det) > 1e-30, det, 1e-30)
            s = s - (dyt * fx_ - dxt * fy_) / det
            t = t - (-dys * fx_ + dxs * fy_) / det
            s, t = np.clip(s, -2, 3), np.clip(t, -2, 3)
        ok = (s >= -_EPS) & (s <= 1 + _EPS) & (t >= -_EPS) & (t <= 1 + _EPS)
        return s, t, ok


def corners_all(mask: np.ndarray, j, i) -> np.ndarray:
    """True where all four corners of cells (j, i) are True in the 2-D ``mask``."""
    return mask[j, i] & mask[j, i + 1] & mask[j + 1, i] & mask[j + 1, i + 1]

"""ROMS terrain-following (s) coordinates: stretching curves and depths of levels.

Formulas from the ROMS documentation (wikiroms "Vertical S-coordinate"): ``s`` in [-1, 0]
(bottom to surface), stretching ``C(s)`` by ``Vstretching`` 1-4, and the transform to ``z``
(m, positive up, relative to mean sea level) by ``Vtransform`` 1 or 2 with the free surface
``zeta`` (m) and the bathymetry ``h`` (m, positive down).

The vertical coordinates of the gridded readers (:class:`Sigma`, :class:`Levels`,
:class:`Depthless`) carry what the sampler, the coverage and fetch's level cut need of them.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numba import njit

from pipeline.errors import OceanDataError
from pipeline.ocean.base import BELOW_BOTTOM, LAND
from pipeline.types import VerticalKind


def s_levels(n_levels: int, *, w: bool = False) -> np.ndarray:
    """s at rho levels (``(k - N - 0.5) / N``, k = 1..N) or at w levels (``(k - N) / N``,
    k = 0..N), bottom first."""
    n = int(n_levels)
    if w:
        return (np.arange(0, n + 1) - n) / n
    return (np.arange(1, n + 1) - n - 0.5) / n


def stretching(s: np.ndarray, vstretching: int, theta_s: float, theta_b: float) -> np.ndarray:
    """Stretching curve C(s) in [-1, 0] of ROMS ``Vstretching`` 1 (Song & Haidvogel 1994),
    2 (Shchepetkin 2005, A = B = 1), 3 (Geyer, gamma = 3) or 4 (Shchepetkin 2010)."""
    s = np.asarray(s, float)
    if vstretching == 1:
        csur = np.sinh(theta_s * s) / np.sinh(theta_s) if theta_s > 0 else s
        cbot = np.tanh(theta_s * (s + 0.5)) / (2.0 * np.tanh(0.5 * theta_s)) - 0.5 if theta_s > 0 else s
        return (1.0 - theta_b) * csur + theta_b * cbot
    if vstretching == 2:
        csur = (1.0 - np.cosh(theta_s * s)) / (np.cosh(theta_s) - 1.0) if theta_s > 0 else -s * s
        if theta_b > 0:
            cbot = -1.0 + np.sinh(theta_b * (s + 1.0)) / np.sinh(theta_b)
            mu = (s + 1.0) * (1.0 + (1.0 - (s + 1.0)))  # alpha = beta = 1
            return mu * csur + (1.0 - mu) * cbot
        return csur
    if vstretching == 3:
        gamma = 3.0
        cbot = np.log(np.cosh(gamma * (s + 1.0) ** theta_b)) / np.log(np.cosh(gamma)) - 1.0
        csur = -np.log(np.cosh(gamma * np.abs(s) ** theta_s)) / np.log(np.cosh(gamma))
        mu = 0.5 * (1.0 - np.tanh(gamma * (s + 0.5)))
        return mu * cbot + (1.0 - mu) * csur
    if vstretching == 4:
        c = (1.0 - np.cosh(theta_s * s)) / (np.cosh(theta_s) - 1.0) if theta_s > 0 else -s * s
        if theta_b > 0:
            c = (np.exp(theta_b * c) - 1.0) / (1.0 - np.exp(-theta_b))
        return c
    raise OceanDataError(f"Vstretching {vstretching!r} is not supported (1-4); set it in the file or the reader options")


def z_of(s, cs, h_m, zeta_m, hc_m: float, vtransform: int) -> np.ndarray:
    """Height z (m, positive up) of s-coordinate ``s`` with stretching ``cs`` over depth ``h_m``
    and free surface ``zeta_m``; all arguments broadcast elementwise."""
    if vtransform == 1:
        z0 = hc_m * s + (h_m - hc_m) * cs
        return z0 + zeta_m * (1.0 + z0 / h_m)
    if vtransform == 2:
        z0 = (hc_m * s + h_m * cs) / (hc_m + h_m)
        return zeta_m + (zeta_m + h_m) * z0
    raise _unsupported_vtransform(vtransform)


def _unsupported_vtransform(vtransform) -> OceanDataError:
    return OceanDataError(f"Vtransform {vtransform!r} is not supported (1 or 2); set it in the file or the reader "
                          "options")


def z_levels(s: np.ndarray, cs: np.ndarray, h_m, zeta_m, hc_m: float, vtransform: int) -> np.ndarray:
    """Heights z (m, positive up) of levels ``s`` / ``cs`` (shape (N,)) over columns of depth
    ``h_m`` with free surface ``zeta_m`` (broadcast together, shape S). Returns shape S + (N,)."""
    return z_of(np.asarray(s, float), np.asarray(cs, float), np.asarray(h_m, float)[..., None],
                np.asarray(zeta_m, float)[..., None], hc_m, vtransform)


Bracket = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]


@njit(cache=True, nogil=True, error_model="numpy")
def _z_level(s, cs, h, zeta, hc, vtransform):
    """:func:`z_of` for one level of one column (the same operations in the same order)."""
    if vtransform == 1:
        z0 = hc * s + (h - hc) * cs
        return z0 + zeta * (1.0 + z0 / h)
    z0 = (hc * s + h * cs) / (hc + h)
    return zeta + (zeta + h) * z0


@njit(cache=True, nogil=True, error_model="numpy")
def _sigma_bracket(h, zeta, depth, s, cs, hc, vtransform, lo, hi, wz, below, deepest):
    """:meth:`Sigma.bracket` per point, compiled (outputs written in place; ``deepest``: no rho
    level below the point). The levels below the target are counted without forming every z:
    z is increasing in the stretched height sh = hc s + (h - hc) C (Vtransform 1) or hc s + h C
    (2). The levels' z are :func:`_z_level`'s, the operations of :func:`z_of` (a change to either
    must be made to both: ``tests/ocean/test_roms_real.py`` and ``test_generated.py`` check
    Vtransform 1 and 2)."""
    n_lev = s.size
    for p in range(h.size):
        hp, zp = h[p], zeta[p]
        target = zp - depth[p]
        below[p] = target < -hp - 1e-9
        if vtransform == 1:
            st = (target - zp) / (1.0 + zp / hp)
        else:
            st = (target - zp) / (zp + hp) * (hc + hp)
        above = 0
        for k in range(n_lev):
            sh = hc * s[k] + (hp - hc) * cs[k] if vtransform == 1 else hc * s[k] + hp * cs[k]
            above += sh < st
        deepest[p] = above == 0
        a, b = min(max(above - 1, 0), n_lev - 1), min(max(above, 0), n_lev - 1)
        lo[p], hi[p] = a, b
        if b > a:
            z_lo = _z_level(s[a], cs[a], hp, zp, hc, vtransform)
            z_hi = _z_level(s[b], cs[b], hp, zp, hc, vtransform)
            wz[p] = (target - z_lo) / (z_hi - z_lo)
        else:
            wz[p] = 0.0


class VerticalCoordinate:
    """How a gridded product places its currents in depth. One class per kind of coordinate
    (:class:`Sigma`, :class:`Levels`, :class:`Depthless`): the sampler, the coverage and fetch's
    level cut ask it, so a new vertical coordinate is one new class here."""

    #: the name recorded in a product's metadata
    kind: ClassVar[VerticalKind]
    #: the reason of a point whose interpolated current is NaN (a level on land or below the bottom)
    nan_reason: ClassVar[int] = LAND

    def max_depth_m(self, water: np.ndarray) -> float:
        """The deepest depth (m, positive down) with currents, over the sea points ``water``."""
        raise NotImplementedError

    def column_z_m(self, j: int, i: int, zeta_m: Callable[[], float]) -> np.ndarray:
        """Heights z (m, positive up, bottom first) of the levels of rho column (j, i) under the
        free surface ``zeta_m()`` (m)."""
        raise NotImplementedError

    def bracket(self, depth_m: np.ndarray, horiz: Callable[[np.ndarray], np.ndarray],
                zeta_m: Callable[[], np.ndarray]) -> Bracket | None:
        """For points at ``depth_m`` (m, positive down): the indices of the level pair around each
        (``lo``, ``hi``, in the file's level order), the weight of ``hi`` (``wz``), and whether the
        point lies below the bottom / below a cut subset's deepest level (``below``, ``cut``).
        ``horiz`` interpolates a (ny, nx) field to the points, ``zeta_m()`` is their free surface
        (m). None: the currents do not depend on depth."""
        raise NotImplementedError

    def levels_cut(self, max_depth_m: float, box: tuple[int, int, int, int], water: np.ndarray,
                   zeta_min_m: Callable[[], np.ndarray]) -> int:
        """How many of the deepest levels a subset over the index ``box`` (j0, j1, i0, i1,
        inclusive) can leave out for dives to ``max_depth_m`` (m; inf: keep all); ``water`` marks
        the sea points, ``zeta_min_m()`` the lowest free surface (m) of the box's columns."""
        raise NotImplementedError


@dataclass
class Sigma(VerticalCoordinate):
    """ROMS s-coordinates: ``s``/``cs`` (N,), bottom first; ``h_m`` (ny, nx); ``hc_m``; Vtransform;
    ``cut_bottom``: the source's deepest levels were left out (a subset), so there are no
    currents below the first level."""

    s: np.ndarray
    cs: np.ndarray
    h_m: np.ndarray
    hc_m: float
    vtransform: int
    cut_bottom: bool = False
    kind: ClassVar[VerticalKind] = "sigma"

    def __post_init__(self) -> None:
        self.s, self.cs = np.asarray(self.s, float), np.asarray(self.cs, float)
        if self.s.ndim != 1 or self.s.size == 0 or self.cs.shape != self.s.shape:
            raise OceanDataError(f"s-coordinates need one stretching value per level (s_rho and Cs_r of the same "
                                 f"length >= 1), got {self.s.shape} and {self.cs.shape}; check the file's s_rho/Cs_r")
        if self.s[0] > self.s[-1]:
            raise OceanDataError("s_rho must increase from the bottom (-1) to the surface (0)")
        if self.vtransform not in (1, 2):
            raise _unsupported_vtransform(self.vtransform)

    def max_depth_m(self, water: np.ndarray) -> float:
        return float(np.max(self.h_m[water])) if water.any() else 0.0

    def column_z_m(self, j: int, i: int, zeta_m: Callable[[], float]) -> np.ndarray:
        return z_levels(self.s, self.cs, self.h_m[j, i], zeta_m(), self.hc_m, self.vtransform)

    def bracket(self, depth_m, horiz, zeta_m) -> Bracket:
        h = horiz(self.h_m)
        zeta, depth = (np.broadcast_to(np.asarray(a, float), h.shape) for a in (zeta_m(), depth_m))
        n = h.size
        lo, hi = np.empty(n, np.intp), np.empty(n, np.intp)
        wz, below, deepest = np.empty(n), np.empty(n, bool), np.empty(n, bool)
        _sigma_bracket(np.ascontiguousarray(h), np.ascontiguousarray(zeta), np.ascontiguousarray(depth),
                       self.s, self.cs, float(self.hc_m), int(self.vtransform), lo, hi, wz, below, deepest)
        cut = deepest & self.cut_bottom  # below the subset's deepest rho level
        return lo, hi, wz, below, cut

    def levels_cut(self, max_depth_m, box, water, zeta_min_m) -> int:
        """Kept: in every water column of the box, the levels down to the first one at or below
        ``max_depth_m`` under the lowest free surface, and one more (the sampler interpolates
        between columns); 0 where a column is shallower or the depth is unknown (inf)."""
        j0, j1, i0, i1 = box
        h, wet = self.h_m[j0:j1 + 1, i0:i1 + 1], water[j0:j1 + 1, i0:i1 + 1]
        if not np.isfinite(max_depth_m) or not wet.any():
            return 0
        zeta = np.where(wet, zeta_min_m(), 0.0)  # a lower surface puts every level less deep under it
        under_surface_m = zeta[..., None] - z_levels(self.s, self.cs, h, zeta, self.hc_m, self.vtransform)
        at_or_below = (under_surface_m >= max_depth_m).sum(axis=-1)[wet]  # levels bottom first
        return int(max(at_or_below.min() - 2, 0))


@dataclass
class Levels(VerticalCoordinate):
    """Fixed depth levels (m, positive down, increasing); ``cut_bottom``: the source's deeper
    levels were left out (a subset)."""

    depths_m: np.ndarray
    cut_bottom: bool = False
    kind: ClassVar[VerticalKind] = "levels"
    nan_reason: ClassVar[int] = BELOW_BOTTOM

    def max_depth_m(self, water: np.ndarray) -> float:
        return float(self.depths_m[-1])

    def column_z_m(self, j: int, i: int, zeta_m: Callable[[], float]) -> np.ndarray:
        return -self.depths_m[::-1]

    def bracket(self, depth_m, horiz, zeta_m) -> Bracket:
        zc = -self.depths_m[::-1]  # ascending z (deepest first), like ROMS
        target = -depth_m
        deeper = depth_m > self.depths_m[-1] + 1e-9
        below, cut = deeper & ~self.cut_bottom, deeper & self.cut_bottom
        n_lev = zc.size
        above = np.searchsorted(zc, target, side="left")  # levels strictly below the target
        lo, hi = np.clip(above - 1, 0, n_lev - 1), np.clip(above, 0, n_lev - 1)
        z_lo, z_hi = zc[lo], zc[hi]
        wz = np.where(hi > lo, (target - z_lo) / np.where(hi > lo, z_hi - z_lo, 1.0), 0.0)
        return n_lev - 1 - lo, n_lev - 1 - hi, wz, below, cut  # back to the file's order (shallowest first)

    def levels_cut(self, max_depth_m, box, water, zeta_min_m) -> int:
        """The levels below the first one at or below ``max_depth_m``."""
        if not np.isfinite(max_depth_m):
            return 0
        n_keep = min(int(np.searchsorted(self.depths_m, max_depth_m, side="left")) + 1, self.depths_m.size)
        return self.depths_m.size - n_keep


@dataclass
class Depthless(VerticalCoordinate):
    """No levels: the same (surface or depth-averaged) current at every depth."""

    kind: ClassVar[VerticalKind] = "none"

    def max_depth_m(self, water: np.ndarray) -> float:
        return float("inf")

    def column_z_m(self, j: int, i: int, zeta_m: Callable[[], float]) -> np.ndarray:
        raise ValueError("depth-independent currents have no levels")

    def bracket(self, depth_m, horiz, zeta_m) -> None:
        return None

    def levels_cut(self, max_depth_m, box, water, zeta_min_m) -> int:
        return 0

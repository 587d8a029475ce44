"""ROMS terrain-following (s) coordinates: stretching curves and depths of levels.

Formulas from the ROMS documentation (wikiroms "Vertical S-coordinate"): ``s`` in [-1, 0]
(bottom to surface), stretching ``C(s)`` by ``Vstretching`` 1-4, and the transform to ``z``
(m, positive up, relative to mean sea level) by ``Vtransform`` 1 or 2 with the free surface
``zeta`` (m) and the bathymetry ``h`` (m, positive down).
"""

from __future__ import annotations

import numpy as np

from pipeline.errors import OceanDataError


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
    raise OceanDataError(f"Vtransform {vtransform!r} is not supported (1 or 2); set it in the file or the reader options")


def z_levels(s: np.ndarray, cs: np.ndarray, h_m, zeta_m, hc_m: float, vtransform: int) -> np.ndarray:
    """Heights z (m, positive up) of levels ``s`` / ``cs`` (shape (N,)) over columns of depth
    ``h_m`` with free surface ``zeta_m`` (broadcast together, shape S). Returns shape S + (N,)."""
    return z_of(np.asarray(s, float), np.asarray(cs, float), np.asarray(h_m, float)[..., None],
                np.asarray(zeta_m, float)[..., None], hc_m, vtransform)

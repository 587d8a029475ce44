"""What the Slocum firmware computes when it aims, with no I/O: the on-board aim point A_glider
(the paper's form and the exact constant-current form) and the flight time of a planned dive.

All vectors live in the azimuthal-equidistant frame of L (:func:`pipeline.geo.enu`), in which
|A - L| is the geodesic range and the direction of A is the geodesic initial bearing.
"""

from __future__ import annotations

from typing import get_args

import numpy as np

from pipeline import geo
from pipeline.config import ReplayParams
from pipeline.errors import ReplayError
from pipeline.glider.flight import whole_yo_duration_s
from pipeline.types import OnboardForm


def _floats(*xs) -> list[np.ndarray]:
    return list(np.broadcast_arrays(*(np.atleast_1d(np.asarray(x, dtype=float)) for x in xs)))


def aim_glider(start_lat_deg, start_lon_deg, wpt_lat_deg, wpt_lon_deg, water_vx_mps, water_vy_mps, *,
               speed_mps, form: OnboardForm = "firmware", correction=True) -> tuple[np.ndarray, np.ndarray]:
    """On-board aiming point A_glider (vectorised).

    Parameters
    ----------
    start_lat_deg, start_lon_deg : array_like
        L, the dive position (deg).
    wpt_lat_deg, wpt_lon_deg : array_like
        W, the goal waypoint (deg).
    water_vx_mps, water_vy_mps : array_like
        Depth-averaged current estimate east/north held at the dive (m/s); NaN (no estimate yet)
        counts as zero current, as on the glider.
    speed_mps : array_like
        Horizontal through-water speed U (m/s).
    form : {"firmware", "exact"}
        ``firmware``: T = |W - L| / U. ``exact``: T solves |W - L - v_c T| = U T (NaN where the
        current is at least as fast as the glider and no solution exists).
    correction : bool or array_like of bool
        u_use_current_correction; False gives A = W.

    Returns
    -------
    (lat_deg, lon_deg) : tuple of numpy.ndarray
        A_glider.
    """
    if form not in get_args(OnboardForm):
        raise ReplayError(f"aim_glider(): form must be one of {get_args(OnboardForm)}, got {form!r}")
    lat0, lon0, wlat, wlon, vx, vy, u = _floats(start_lat_deg, start_lon_deg, wpt_lat_deg, wpt_lon_deg,
                                               water_vx_mps, water_vy_mps, speed_mps)
    corr = np.broadcast_to(np.asarray(correction, dtype=bool), lat0.shape)
    vx = np.where(corr & np.isfinite(vx), vx, 0.0)
    vy = np.where(corr & np.isfinite(vy), vy, 0.0)
    we, wn = geo.enu(lat0, lon0, wlat, wlon)
    if form == "firmware":
        t_s = np.hypot(we, wn) / u
    else:
        a = u**2 - vx**2 - vy**2
        b = we * vx + wn * vy
        c = we**2 + wn**2
        with np.errstate(invalid="ignore", divide="ignore"):
            root = np.sqrt(b**2 + a * c)
            t_s = np.where(a > 0, c / (b + root), np.nan)  # = (-b + root) / a, stable form
        t_s = np.where(c == 0, 0.0, t_s)
    lat, lon = geo.offset(lat0, lon0, we - vx * t_s, wn - vy * t_s)
    return lat, lon


def flight_time_s(range_m, params: ReplayParams, max_depth_m, pitch_deg, speed_mps) -> np.ndarray:
    """T = range / U, rounded to whole yos when ``params.whole_yos``."""
    t = np.asarray(range_m, dtype=float) / speed_mps
    return whole_yo_duration_s(t, max_depth_m, pitch_deg, speed_mps) if params.whole_yos else t


__all__ = ["aim_glider", "flight_time_s"]

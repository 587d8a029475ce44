"""The two aiming algorithms compared by the paper.

* :func:`aim_glider` replays the Slocum on-board computation (A_glider): with the
  depth-averaged current estimate v_c the glider held at the dive and L its position there, it
  aims at A = W - v_c T, T = |W - L| / U (the firmware form), or with T solving
  |W - L - v_c T| = U T (the exact constant-current form).
* :func:`aim_ocean` computes A_ocean (A_ROMS in the paper): the point that, flown at speed U
  through the predicted currents along the sawtooth for T(A) = |A - L| / U, surfaces at W.
  Fixed point A <- A + (W - F(A)) from A = W, vectorised across segments.

All vectors live in the azimuthal-equidistant frame of L (:func:`pipeline.geo.enu`), in which
|A - L| is the geodesic range and the direction of A is the geodesic initial bearing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline import geo
from pipeline.config import ReplayParams
from pipeline.errors import ReplayError
from pipeline.ocean.base import OceanReader
from pipeline.replay.flight import _fly_enu, batches, whole_yo_duration_s
from pipeline.types import OnboardForm

#: a fixed-point iterate farther than this factor x |W - L| (+ 5 km) from L is diverging
#: (current faster than the glider): it stops and is flagged not converged
_DIVERGED_FACTOR = 5.0
_DIVERGED_PAD_M = 5000.0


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
    if form not in ("firmware", "exact"):
        raise ReplayError(f"aim_glider(): form must be 'firmware' or 'exact', got {form!r}")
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


@dataclass(frozen=True)
class OceanAim:
    """Result of :func:`aim_ocean` for n segments.

    ``miss_m`` is |F(A) - W| at the last iteration, ``iterations`` the fixed-point iterations
    used, ``converged`` whether miss and track change met ``tolerance_m``, ``inside`` whether the
    last flight had a valid current at every sample, ``flight_time_s`` T(A), and
    ``pred_lat_deg`` / ``pred_lon_deg`` F(A), the predicted surfacing; A is the last iterate
    flown, so that miss, T and F(A) belong to it. Segments with non-finite
    inputs get NaN, 0 iterations, converged False and inside False.
    """

    lat_deg: np.ndarray
    lon_deg: np.ndarray
    iterations: np.ndarray
    miss_m: np.ndarray
    converged: np.ndarray
    inside: np.ndarray
    flight_time_s: np.ndarray
    pred_lat_deg: np.ndarray
    pred_lon_deg: np.ndarray


def flight_time_s(range_m, params: ReplayParams, max_depth_m, pitch_deg, speed_mps) -> np.ndarray:
    """T = range / U, rounded to whole yos when ``params.whole_yos``."""
    t = np.asarray(range_m, dtype=float) / speed_mps
    return whole_yo_duration_s(t, max_depth_m, pitch_deg, speed_mps) if params.whole_yos else t


def aim_ocean(start_lat_deg, start_lon_deg, wpt_lat_deg, wpt_lon_deg, start_time_utc, ocean: OceanReader,
              params: ReplayParams = ReplayParams(), max_depth_m=None, *, speed_mps=None,
              pitch_deg=None) -> OceanAim:
    """Ocean-model aiming point A_ocean by the fixed point A <- A + (W - F(A)), from A = W.

    F(A) is the surfacing point of a flight from L heading for A for T(A) = |A - L| / U through
    ``ocean`` (:mod:`pipeline.replay.flight`). The track relaxation of the flight is interleaved
    with the fixed point (each iteration samples the currents once, along the previous
    iteration's track), so an iteration costs one vectorised ocean sample of the unconverged
    segments.

    Parameters
    ----------
    start_lat_deg, start_lon_deg, wpt_lat_deg, wpt_lon_deg : array_like, shape (n,)
        L and W (deg).
    start_time_utc : array_like of datetime64, shape (n,)
        Dive time (UTC).
    ocean : OceanReader
        Predicted currents.
    params : ReplayParams
        speed, pitch, default depth, whole_yos, tolerance_m, max_iterations, time_step_s.
    max_depth_m, speed_mps, pitch_deg : array_like, optional
        Per-segment yo depth (m), speed U (m/s), pitch (deg); NaN or None use ``params``.

    Returns
    -------
    OceanAim
    """
    lat0, lon0, wlat, wlon = _floats(start_lat_deg, start_lon_deg, wpt_lat_deg, wpt_lon_deg)
    n = lat0.size
    start_ns = np.broadcast_to(np.atleast_1d(np.asarray(start_time_utc, dtype="datetime64[ns]")), (n,))

    def per_segment(x, default):
        arr = np.broadcast_to(np.asarray(default if x is None else x, dtype=float), (n,))
        return np.where(np.isfinite(arr), arr, default)

    depth = per_segment(max_depth_m, params.default_max_depth_m)
    speed = per_segment(speed_mps, params.speed_mps)
    pitch = per_segment(pitch_deg, params.pitch_deg)
    ok = np.isfinite(lat0) & np.isfinite(lon0) & np.isfinite(wlat) & np.isfinite(wlon) & ~np.isnat(start_ns)
    we, wn = np.full(n, np.nan), np.full(n, np.nan)
    we[ok], wn[ok] = geo.enu(lat0[ok], lon0[ok], wlat[ok], wlon[ok])
    ae, an = we.copy(), wn.copy()
    ev_e, ev_n = we.copy(), wn.copy()  # the last iterate flown: A reported with its F(A) and miss
    fe, fn = np.full(n, np.nan), np.full(n, np.nan)
    miss = np.full(n, np.nan)
    t_s = np.full(n, np.nan)
    iterations = np.zeros(n, dtype=np.int32)
    converged = np.zeros(n, dtype=bool)
    inside = np.zeros(n, dtype=bool)
    limit_m = _DIVERGED_FACTOR * np.hypot(we, wn) + _DIVERGED_PAD_M
    # warm-start drift (m) of each segment's previous flight on the time grid, rows held at their end
    drift_e, drift_n = np.zeros((n, 1)), np.zeros((n, 1))
    active = ok.copy()
    for _ in range(params.max_iterations):
        idx = np.nonzero(active)[0]
        if idx.size == 0:
            break
        t_s[idx] = flight_time_s(np.hypot(ae[idx], an[idx]), params, depth[idx], pitch[idx], speed[idx])
        steady = np.zeros(idx.size, dtype=bool)
        for sub in batches(t_s[idx]):  # flights of similar length together (their time grids)
            b = idx[sub]
            heading = np.rad2deg(np.arctan2(ae[b], an[b]))
            east, north, _, _, _, _, grid, inside[b], steady[sub], new_drift = _fly_enu(
                lat0[b], lon0[b], heading, t_s[b], start_ns[b], ocean, speed[b], pitch[b], depth[b],
                params.time_step_s, drift_guess=(drift_e[b], drift_n[b]), max_passes=1,
                track_tolerance_m=params.tolerance_m)
            rows = np.arange(b.size)
            fe[b], fn[b] = east[rows, grid.last], north[rows, grid.last]
            drift_e, drift_n = _store(drift_e, b, new_drift[0]), _store(drift_n, b, new_drift[1])
        ev_e[idx], ev_n[idx] = ae[idx], an[idx]
        iterations[idx] += 1
        miss[idx] = np.hypot(we[idx] - fe[idx], wn[idx] - fn[idx])
        done = (miss[idx] < params.tolerance_m) & steady
        converged[idx[done]] = True
        step = idx[~done]
        ae[step] += we[step] - fe[step]
        an[step] += wn[step] - fn[step]
        diverged = np.hypot(ae[step], an[step]) > limit_m[step]
        active[idx[done]] = False
        active[step[diverged]] = False
    lat, lon = np.full(n, np.nan), np.full(n, np.nan)
    plat, plon = np.full(n, np.nan), np.full(n, np.nan)
    lat[ok], lon[ok] = geo.offset(lat0[ok], lon0[ok], ev_e[ok], ev_n[ok])
    plat[ok], plon[ok] = geo.offset(lat0[ok], lon0[ok], fe[ok], fn[ok])
    return OceanAim(lat, lon, iterations, miss, converged, inside, t_s, plat, plon)


def _store(drift: np.ndarray, idx: np.ndarray, new: np.ndarray) -> np.ndarray:
    """Write the rows ``idx`` of ``drift`` (n, K) from ``new`` (len(idx), k); columns beyond
    either width hold the row's last value."""
    k = new.shape[1]
    if k > drift.shape[1]:
        drift = np.concatenate([drift, np.repeat(drift[:, -1:], k - drift.shape[1], axis=1)], axis=1)
    drift[idx, :k] = new
    drift[idx, k:] = new[:, -1:]
    return drift

"""Per segment: was it a dive, how long was the glider under water, and the speed the firmware
divides by when it aims (``docs/ingest.md``, "Dives" and "The glider's own speed").
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pandas as pd

from pipeline.geo import enu
from pipeline.ingest import firmware as fw

#: without x_dr_state, a segment is a dive when it reached this depth (m) ...
MIN_DIVE_DEPTH_M = 5.0
#: ... and this fraction of the median depth of the mission's dives deeper than that
DIVE_DEPTH_FRACTION = 0.25
#: speeds outside (0, MAX_SPEED_MPS) are not a glider's through-water speed (m/s)
MAX_SPEED_MPS = 2.0


def dive_depth_threshold_m(max_depth_m: np.ndarray) -> float:
    """The depth a segment must reach to count as a dive when x_dr_state is not logged:
    ``max(MIN_DIVE_DEPTH_M, DIVE_DEPTH_FRACTION x median of the deeper segments' max depth)``."""
    deep = max_depth_m[np.isfinite(max_depth_m) & (max_depth_m >= MIN_DIVE_DEPTH_M)]
    return max(MIN_DIVE_DEPTH_M, DIVE_DEPTH_FRACTION * float(np.median(deep))) if len(deep) else MIN_DIVE_DEPTH_M


def _depth_span(s: fw.Sensors | None, t0: np.ndarray, t1: np.ndarray, threshold_m: float) -> np.ndarray:
    """Seconds from the first to the last depth sample at or below ``threshold_m`` in each [t0, t1)."""
    out = np.full(len(t0), np.nan)
    if s is None:
        return out
    t, d = fw.depth_series(s)
    deep = t[d >= threshold_m]
    lo, hi = np.searchsorted(deep, t0, side="left"), np.searchsorted(deep, t1, side="left")
    ok = hi > lo
    out[ok] = deep[hi[ok] - 1] - deep[lo[ok]]
    return out


def through_water_speed_mps(seg: Mapping, underwater_s: np.ndarray) -> np.ndarray:
    """Each dive's through-water speed: the dead-reckoned displacement L -> DR position on
    arrival, less the drift the firmware added for the current in force, over the underwater
    time; where the DR position is not logged, the GPS displacement less the realised current's
    drift (the first-fix estimate at the end surfacing). NaN where neither is known. ``seg``: the
    SEGMENTS columns, as a frame or a mapping of arrays."""
    col = {k: np.asarray(seg[k], float) for k in ("start_lat_deg", "start_lon_deg", "end_dr_lat_deg", "end_dr_lon_deg",
                                                   "end_lat_deg", "end_lon_deg", "water_vx_mps", "water_vy_mps",
                                                   "realised_water_vx_mps", "realised_water_vy_mps")}
    la, lo = col["start_lat_deg"], col["start_lon_deg"]
    out = np.full(len(underwater_s), np.nan)
    for lat, lon, vx, vy, corrected in (
            ("end_dr_lat_deg", "end_dr_lon_deg", "water_vx_mps", "water_vy_mps", True),
            ("end_lat_deg", "end_lon_deg", "realised_water_vx_mps", "realised_water_vy_mps", False)):
        todo = np.isnan(out) & np.isfinite(col[lat]) & (underwater_s > 0)
        if not todo.any():
            continue
        e, n = enu(la[todo], lo[todo], col[lat][todo], col[lon][todo])
        cx, cy = col[vx][todo], col[vy][todo]
        if corrected:  # the firmware's DR drifts with the current only while it corrects for it
            on = pd.array(seg["current_correction"], dtype="boolean").fillna(True).to_numpy(bool)[todo]
            cx, cy = np.where(on, np.nan_to_num(cx), 0.0), np.where(on, np.nan_to_num(cy), 0.0)
        t = underwater_s[todo]
        out[todo] = np.hypot(e - cx * t, n - cy * t) / t
    return np.where((out > 0) & (out < MAX_SPEED_MPS), out, np.nan)


def dive_columns(seg: Mapping, start_speed_mps: np.ndarray, start_speed_source: np.ndarray,
                 sensors: fw.Sensors | None, t0: np.ndarray, t1: np.ndarray, dive_depth_m: float) -> dict[str, np.ndarray]:
    """``is_dive``, ``dive_source``, ``underwater_s``, ``avg_speed_mps`` and ``avg_speed_source``
    of one mission's segments (``seg`` has the SEGMENTS columns up to the measured ones, as a frame
    or a mapping of arrays; ``t0``/``t1``: L and end-fix times, s since 1970)."""
    n = len(t0)
    depth = np.asarray(seg["max_depth_m"], float)
    logged, dived, secs = fw.underwater(sensors or {}, t0, t1)
    threshold = dive_depth_threshold_m(depth)
    is_dive = np.where(logged, dived, np.where(np.isfinite(depth), depth >= threshold, True))
    source = np.where(logged, "x_dr_state", np.where(np.isfinite(depth), "depth", "unknown")).astype(object)
    span = _depth_span(sensors, t0, t1, max(dive_depth_m, min(threshold, MIN_DIVE_DEPTH_M)))
    underwater_s = np.where(logged, secs, span)
    underwater_s = np.where(np.isfinite(underwater_s) & (underwater_s > 0), underwater_s,
                            np.where(is_dive, np.asarray(seg["duration_s"], float), np.nan))
    speed, speed_src = start_speed_mps.astype(float).copy(), start_speed_source.astype(object).copy()
    # the latest earlier dive's through-water speed (m_avg_speed too only changes with dives)
    dives = pd.Series(np.where(is_dive, through_water_speed_mps(seg, underwater_s), np.nan)).ffill().to_numpy()
    prev = np.concatenate([[np.nan], dives[:-1]])[:n]
    fill = ~np.isfinite(speed) & np.isfinite(prev)
    speed[fill], speed_src[fill] = prev[fill], "previous_segment"
    return {"is_dive": is_dive.astype(bool), "dive_source": source, "underwater_s": underwater_s,
            "avg_speed_mps": speed, "avg_speed_source": speed_src}


__all__ = ["DIVE_DEPTH_FRACTION", "MIN_DIVE_DEPTH_M", "dive_columns", "dive_depth_threshold_m",
           "through_water_speed_mps"]

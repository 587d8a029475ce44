"""What the Slocum firmware did at each surfacing, from a mission's sensor series.

The rules and the evidence for them are in ``docs/ingest.md`` ("What the firmware did"). Per
surfacing ``i`` (first good fix at ``t_first[i]``, dive start ``dive_start[i]``) the *stay
window* is ``[t_first[i] - lead, t_first[i + 1] - lead)``: the firmware sets ``m_water_vx/vy``
only at the surface, so every update inside the window was set during stay ``i`` even when a
decimated ``.sbd`` logs it only under water, during the next dive.

Everything here is vectorised over the surfacings of one mission; series are the
``(time_s, value, file)`` triples of :mod:`pipeline.ingest.slocum`, time-sorted.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from pipeline.geo import SLOCUM_NO_VALUE

Series = tuple[np.ndarray, np.ndarray, np.ndarray]
Sensors = dict[str, Series]
EMPTY: Series = (np.empty(0), np.empty(0), np.empty(0, dtype=np.int32))

#: x_dr_state values (Slocum masterdata): 0 mission start, 1 underwater, 2 awaiting fix,
#: 3 awaiting post-fix, 4 awaiting dive
DR_UNDERWATER, DR_AWAITING_FIX, DR_AWAITING_POSTFIX, DR_AWAITING_DIVE = 1, 2, 3, 4
#: a record this close (s) to an x_dr_state transition is the transition's record
SAME_RECORD_S = 1.0


def valid(s: Sensors, name: str) -> Series:
    """(time_s, value, file) of a sensor's updates that are not Slocum's no-value marker."""
    t, v, f = s.get(name, EMPTY)
    ok = np.isfinite(v) & (np.abs(v) != SLOCUM_NO_VALUE) & (np.abs(v) < 1e30)
    return t[ok], v[ok], f[ok]


def held(t_src: np.ndarray, v_src: np.ndarray, t: np.ndarray, t_min: np.ndarray | float | None = None) -> np.ndarray:
    """Value of a series (``t_src`` sorted) last updated at or before each ``t``; NaN before its
    first update or when that update is older than ``t_min``."""
    t = np.asarray(t, float)
    j = np.searchsorted(t_src, t, side="right") - 1
    ok = (j >= 0) & np.isfinite(t)
    if t_min is not None and len(t_src):
        ok &= t_src[np.clip(j, 0, None)] >= t_min
    return np.where(ok, v_src[np.clip(j, 0, None)] if len(v_src) else np.nan, np.nan)


def _first_in(ts: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Index of the first element of sorted ``ts`` in [lo, hi) per window, -1 when none."""
    j = np.searchsorted(ts, lo, side="left")
    ok = (j < len(ts)) & (ts[np.clip(j, 0, max(len(ts) - 1, 0))] < hi) if len(ts) else np.zeros(len(lo), bool)
    return np.where(ok, j, -1)


def _last_in(ts: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Index of the last element of sorted ``ts`` in [lo, hi) per window, -1 when none."""
    j = np.searchsorted(ts, hi, side="left") - 1
    ok = (j >= 0) & (ts[np.clip(j, 0, None)] >= lo) if len(ts) else np.zeros(len(lo), bool)
    return np.where(ok, j, -1)


def _take(v: np.ndarray, j: np.ndarray) -> np.ndarray:
    return np.where(j >= 0, v[np.clip(j, 0, None)] if len(v) else np.nan, np.nan)


def transitions(s: Sensors, before: int, after: int) -> np.ndarray:
    """Times (s) at which ``x_dr_state`` went from ``before`` to ``after`` (sorted)."""
    t, v, _ = valid(s, "x_dr_state")
    if len(t) < 2:
        return np.empty(0)
    hit = (v[1:] == after) & (v[:-1] == before)
    return t[1:][hit]


def depth_series(s: Sensors) -> tuple[np.ndarray, np.ndarray]:
    """(time_s, depth_m) from m_depth, or from sci_water_pressure (bar x 10 ~ m) when m_depth is absent."""
    t, d, _ = valid(s, "m_depth")
    if len(t) == 0:
        t, p, _ = valid(s, "sci_water_pressure")
        d = 10.0 * p
    ok = (d > -10) & (d < 12000)
    return t[ok], d[ok]


def stay_windows(t_first: np.ndarray, lead_s: float) -> tuple[np.ndarray, np.ndarray]:
    """[start, end) of each surfacing's stay window (s): from ``lead_s`` before its first fix to
    ``lead_s`` before the next surfacing's first fix."""
    w0 = np.asarray(t_first, float) - lead_s
    return w0, np.append(w0[1:], np.inf)


def current_in_force(s: Sensors, t_first: np.ndarray, dive_start: np.ndarray, lead_s: float) -> dict[str, np.ndarray]:
    """The depth-averaged current the glider dove with after each surfacing, and the one it
    computed at the first fix (its estimate over the segment that just ended).

    Returns ``water_vx_mps``, ``water_vy_mps``, ``water_v_source`` (``postfix`` where
    ``x_dr_state`` shows the 3 -> 4 update; ``logged_in_dive`` / ``postfix`` / ``first_fix`` for
    the last update of the stay window without it, by where it was logged; ``none``),
    ``first_fix_water_vx_mps``, ``first_fix_water_vy_mps`` and ``t_update_s`` (when the chosen
    value was logged). Carrying earlier values is the caller's (:func:`carry_forward`).
    """
    n = len(t_first)
    w0, w1 = stay_windows(t_first, lead_s)
    tx, vx, _ = valid(s, "m_water_vx")
    ty, vy, _ = valid(s, "m_water_vy")
    st, sv, _ = valid(s, "x_dr_state")
    # the stay also ends where the glider is next back at the surface (x_dr_state 1 -> 2), which
    # bounds a mission's last stay: its next surfacing may lie in the next mission's files
    back = transitions(s, DR_UNDERWATER, DR_AWAITING_FIX)
    w1 = np.minimum(w1, np.where((j := _first_in(back, dive_start, w1)) >= 0, _take(back, j), np.inf))
    # the post-fix value is set when x_dr_state reaches 4 (awaiting dive); a mission's first
    # record may already hold the 4 (dbdreader drops each file's first record, the 3 before it)
    fours = st[sv == DR_AWAITING_DIVE]
    t_post = _take(fours, _first_in(fours, w0, w1))
    ff = transitions(s, DR_AWAITING_FIX, DR_AWAITING_POSTFIX)
    t_ff = _take(ff, _first_in(ff, w0, w1))
    logged_state = _first_in(st, w0, w1) >= 0

    # with x_dr_state: the first update from the 3 -> 4 record on (a decimated file may log it
    # later, under water), else the value held at that record
    j_after = _first_in(tx, np.where(np.isfinite(t_post), t_post - SAME_RECORD_S, np.inf), w1)
    t_pick = np.where(j_after >= 0, _take(tx, j_after), t_post + SAME_RECORD_S)
    # without it: the last update in the stay window
    j_last = _last_in(tx, w0, w1)
    n_surface = np.searchsorted(tx, dive_start, side="right") - np.searchsorted(tx, w0, side="left")
    use_post = logged_state & np.isfinite(t_post)
    t_pick = np.where(use_post, t_pick, _take(tx, j_last))
    source = np.full(n, "none", dtype=object)
    found = np.isfinite(t_pick) & ~use_post
    in_dive = found & (t_pick > dive_start)
    source[found] = np.where(n_surface[found] >= 2, "postfix", "first_fix")
    source[in_dive] = "logged_in_dive"
    source[use_post] = "postfix"
    wvx = held(tx, vx, t_pick, w0)
    wvy = held(ty, vy, t_pick + SAME_RECORD_S, w0)
    source[~np.isfinite(wvx) | ~np.isfinite(wvy)] = "none"

    # the first-fix (2 -> 3) value: at the transition's record, else the first update at the surface
    j_ff = _first_in(tx, w0, np.minimum(dive_start + SAME_RECORD_S, w1))
    t_ffv = np.where(logged_state & np.isfinite(t_ff), t_ff + SAME_RECORD_S, _take(tx, j_ff))
    return {
        "water_vx_mps": wvx, "water_vy_mps": wvy, "water_v_source": source, "t_update_s": t_pick,
        "first_fix_water_vx_mps": held(tx, vx, t_ffv, w0), "first_fix_water_vy_mps": held(ty, vy, t_ffv + SAME_RECORD_S, w0),
    }


def carry_forward(vx: np.ndarray, vy: np.ndarray, source: np.ndarray, start: tuple[float, float] | None = None
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Fill surfacings without a current of their own with the latest earlier one (the glider
    keeps its estimate until it computes a new one), beginning with ``start`` (the value the
    glider held when the mission began, when known); the filled ones are ``carried``."""
    vx, vy, source = vx.copy(), vy.copy(), source.copy()
    have = np.isfinite(vx) & np.isfinite(vy)
    idx = np.where(have, np.arange(len(vx)), -1)
    last = np.maximum.accumulate(idx) if len(idx) else idx
    fill = ~have & (last >= 0)
    vx[fill], vy[fill] = vx[last[fill]], vy[last[fill]]
    source[fill] = "carried"
    if start is not None and np.isfinite(start[0]) and np.isfinite(start[1]):
        lead = ~have & (last < 0)
        vx[lead], vy[lead] = start
        source[lead] = "carried"
    return vx, vy, source


def published_current(surf: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
    """The depth-averaged current each surfacing published for the dive that ended there: the
    first-fix estimate (x_dr_state 2 -> 3), else the later post-fix one when it was set at this
    surfacing (not a value carried from an earlier one); NaN otherwise (docs/ingest.md)."""
    own = ~surf["water_v_source"].isin(["carried", "none"]).to_numpy(bool)
    out = []
    for first, held in (("first_fix_water_vx_mps", "water_vx_mps"), ("first_fix_water_vy_mps", "water_vy_mps")):
        f, h = surf[first].to_numpy(float), surf[held].to_numpy(float)
        out.append(np.where(np.isfinite(f), f, np.where(own, h, np.nan)))
    return out[0], out[1]


def setting_at(s: Sensors, name: str, t: np.ndarray) -> np.ndarray:
    """A sensor's value in force at each time (last update at or before it); NaN when not logged."""
    ts, vs, _ = valid(s, name)
    return held(ts, vs, t)


def underwater(s: Sensors, t0: np.ndarray, t1: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per interval [t0, t1): whether ``x_dr_state`` was logged in it, whether it was 1
    (underwater) at any record, and the underwater seconds (first to last such record; NaN
    when none)."""
    t, v, _ = valid(s, "x_dr_state")
    lo, hi = np.searchsorted(t, t0, side="left"), np.searchsorted(t, t1, side="left")
    logged = hi > lo
    uw = np.flatnonzero(v == DR_UNDERWATER)
    tu = t[uw]
    a, b = np.searchsorted(uw, lo, side="left"), np.searchsorted(uw, hi, side="left")
    dived = b > a
    secs = np.where(dived, _take(tu, np.where(dived, b - 1, -1)) - _take(tu, np.where(dived, a, -1)), np.nan)
    return logged, np.where(logged, dived, False), secs


__all__ = ["carry_forward", "current_in_force", "depth_series", "published_current", "held", "setting_at", "stay_windows", "transitions",
           "underwater", "valid"]

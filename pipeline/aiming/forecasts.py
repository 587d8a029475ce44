"""Current forecasts that need no ocean model, each causal: a segment's forecast uses only what
the glider (or the fleet) had measured before its dive started (``docs/aiming.md``).

The observations are the segments' realised depth-averaged currents (``realised_water_v*``:
the glider's first-fix estimate at the end of the segment), placed at the segment's middle in
time and space and known from its end time on.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

#: tidal constituents (period in hours) and the record length (days) each needs before it is
#: fitted: the Rayleigh criterion against the constituent it is hardest to tell from (M2 vs S2
#: needs 14.8 d, K1 vs O1 13.7 d); with a shorter record M2 and K1 stand for their neighbours
CONSTITUENTS_H: dict[str, tuple[float, float]] = {"M2": (12.4206012, 1.0), "K1": (23.9344696, 2.0),
                                                   "S2": (12.0, 14.8), "O1": (25.8193417, 13.7)}
#: the tidal fit needs at least this much history (days) and this many observations per parameter
TIDAL_MIN_DAYS, TIDAL_OBS_PER_PARAM = 1.0, 2
#: objective-analysis scales of the fleet forecast: e-folding distance (m) and time (s), and the
#: noise-to-signal ratio that pulls the estimate to zero where the data are far
FLEET_SCALE_M, FLEET_SCALE_S, FLEET_NOISE = 10_000.0, 6 * 3600.0, 0.1
#: an observation this long before a dive has a time weight exp(-(dt / FLEET_SCALE_S)^2) of
#: exactly 0 in double precision (exp(-800); it underflows below exp(-745))
_FLEET_HORIZON_S = FLEET_SCALE_S * np.sqrt(800.0)


def observations(seg: pd.DataFrame) -> pd.DataFrame:
    """The realised currents of ``seg`` (SEGMENTS rows of any gliders) as observations: time
    (s, middle of the segment), position (middle of L and the end fix), known-from time (s,
    the end fix), glider, u/v (m/s); rows without a realised current are left out."""
    t0 = seg["start_time_utc"].astype("int64").to_numpy() / 1e9
    t1 = seg["end_time_utc"].astype("int64").to_numpy() / 1e9
    obs = pd.DataFrame({
        "glider": seg["glider"].to_numpy(object), "t_s": 0.5 * (t0 + t1), "known_s": t1,
        "lat_deg": 0.5 * (seg["start_lat_deg"].to_numpy(float) + seg["end_lat_deg"].to_numpy(float)),
        "lon_deg": 0.5 * (seg["start_lon_deg"].to_numpy(float) + seg["end_lon_deg"].to_numpy(float)),
        "u": seg["realised_water_vx_mps"].to_numpy(float), "v": seg["realised_water_vy_mps"].to_numpy(float),
        "dive": seg["is_dive"].astype("boolean").fillna(True).to_numpy(bool),
    })
    return obs[np.isfinite(obs["u"]) & np.isfinite(obs["v"]) & np.isfinite(obs["t_s"]) & obs["dive"]] \
        .sort_values("known_s", kind="stable").reset_index(drop=True)


def _design(t_s: np.ndarray, names: list[str]) -> np.ndarray:
    cols = [np.ones_like(t_s)]
    for name in names:
        w = 2.0 * np.pi / (CONSTITUENTS_H[name][0] * 3600.0)
        cols += [np.cos(w * t_s), np.sin(w * t_s)]
    return np.stack(cols, axis=1)


def tidal(seg: pd.DataFrame, obs: pd.DataFrame, planned_s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per segment: the glider's own earlier realised currents fitted by least squares with a mean
    and the tidal constituents its record resolves (:data:`CONSTITUENTS_H`), averaged over the
    coming dive ``[start, start + planned_s]``. Returns (u, v, observations used); NaN where the
    glider has less than :data:`TIDAL_MIN_DAYS` of history."""
    n = len(seg)
    u, v, used = np.full(n, np.nan), np.full(n, np.nan), np.zeros(n, np.int32)
    start = seg["start_time_utc"].astype("int64").to_numpy() / 1e9
    glider = seg["glider"].to_numpy(object)
    t_obs, known, uv = obs["t_s"].to_numpy(float), obs["known_s"].to_numpy(float), obs[["u", "v"]].to_numpy(float)
    # each glider's observations in the order of ``obs`` (by the time they are known): a dive's
    # history is a prefix of its glider's
    codes, names = pd.factorize(obs["glider"].to_numpy(object))
    own = {g: np.flatnonzero(codes == c) for c, g in enumerate(names)}
    for i in range(n):
        rows = own.get(glider[i])
        if rows is None:
            continue
        past = rows[:int(np.searchsorted(known[rows], start[i], side="right"))]
        if past.size < 3:
            continue
        t_past = t_obs[past]
        span_d = (t_past.max() - t_past.min()) / 86400.0
        if span_d < TIDAL_MIN_DAYS:
            continue
        names_i = [k for k, (_, days) in CONSTITUENTS_H.items() if span_d >= days]
        while names_i and past.size < TIDAL_OBS_PER_PARAM * (1 + 2 * len(names_i)):
            names_i.pop()
        coef, *_ = np.linalg.lstsq(_design(t_past, names_i), uv[past], rcond=None)
        grid = start[i] + np.linspace(0.0, max(float(planned_s[i]), 0.0) if np.isfinite(planned_s[i]) else 0.0, 25)
        mean = _design(grid, names_i).mean(axis=0) @ coef
        u[i], v[i], used[i] = mean[0], mean[1], past.size
    return u, v, used


def fleet(seg: pd.DataFrame, obs: pd.DataFrame) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per segment: an objective analysis at L and the dive time of every glider's realised
    currents known before the dive (Gaussian weights, :data:`FLEET_SCALE_M` and
    :data:`FLEET_SCALE_S`, noise-to-signal :data:`FLEET_NOISE`). Returns (u, v, gliders used);
    NaN with no earlier observation.

    An observation so far back in time that its time weight alone underflows to 0 (more than
    about 27 :data:`FLEET_SCALE_S` before the dive) has weight 0 whatever its distance: neither
    its distance (the geodesic is most of the cost of a long deployment) nor its weight is
    computed, and the sums run over every earlier observation as the formula's do."""
    from pipeline.geo import inverse

    n = len(seg)
    u, v, used = np.full(n, np.nan), np.full(n, np.nan), np.zeros(n, np.int32)
    start = seg["start_time_utc"].astype("int64").to_numpy() / 1e9
    la, lo = seg["start_lat_deg"].to_numpy(float), seg["start_lon_deg"].to_numpy(float)
    known, t_obs = obs["known_s"].to_numpy(float), obs["t_s"].to_numpy(float)
    lat_obs, lon_obs = obs["lat_deg"].to_numpy(float), obs["lon_deg"].to_numpy(float)
    u_obs, v_obs = obs["u"].to_numpy(float), obs["v"].to_numpy(float)
    who = pd.factorize(obs["glider"].to_numpy(object))[0]  # -1: no glider name
    # known before start - horizon - lag: observed (t_s <= known_s + lag) before start - horizon
    lag = max(float(np.max(t_obs - known, initial=0.0)), 0.0)
    for i in range(n):
        k = int(np.searchsorted(known, start[i], side="right"))
        if k == 0 or not np.isfinite(la[i]):
            continue
        k0 = min(int(np.searchsorted(known, start[i] - _FLEET_HORIZON_S - lag)), k)
        in_time = ((start[i] - t_obs[k0:k]) / FLEET_SCALE_S) ** 2
        near = np.flatnonzero(np.exp(-in_time) > 0)
        d = np.zeros(k - k0)
        d[near] = inverse(np.full(near.size, la[i]), np.full(near.size, lo[i]), lat_obs[k0 + near],
                          lon_obs[k0 + near])[0]
        w = np.zeros(k)
        w[k0:] = np.exp(-(d / FLEET_SCALE_M) ** 2 - in_time)
        w = np.where(np.isfinite(w), w, 0.0)
        if w.sum() <= 0:
            continue
        u[i] = float(w @ u_obs[:k]) / (w.sum() + FLEET_NOISE)
        v[i] = float(w @ v_obs[:k]) / (w.sum() + FLEET_NOISE)
        gliders = who[:k][w > 1e-6]
        used[i] = np.unique(gliders[gliders >= 0]).size
    return u, v, used


__all__ = ["CONSTITUENTS_H", "FLEET_NOISE", "FLEET_SCALE_M", "FLEET_SCALE_S", "fleet", "observations", "tidal"]

"""Regression test (issue 19, item 5: nothing gets faster by doing less): the tidal and fleet
forecasts of :mod:`pipeline.aiming.forecasts` equal, bit for bit, the plain per-segment
formulas below (each segment's history filtered out of every observation, every distance
computed), on a fleet whose history is long enough that the fast path skips most distances.

The reference is the code's own former formulation, not an independent source: what this test
holds is that the fast path changed no number.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from pipeline.aiming.forecasts import (CONSTITUENTS_H, FLEET_NOISE, FLEET_SCALE_M, FLEET_SCALE_S, TIDAL_MIN_DAYS,
                                       TIDAL_OBS_PER_PARAM, _design, fleet, observations, tidal)
from pipeline.geo import inverse


def _tidal_reference(seg, obs, planned_s):
    n = len(seg)
    u, v, used = np.full(n, np.nan), np.full(n, np.nan), np.zeros(n, np.int32)
    start = seg["start_time_utc"].astype("int64").to_numpy() / 1e9
    glider = seg["glider"].to_numpy(object)
    for i in range(n):
        past = obs[(obs["glider"] == glider[i]) & (obs["known_s"] <= start[i])]
        if len(past) < 3:
            continue
        span_d = (past["t_s"].max() - past["t_s"].min()) / 86400.0
        if span_d < TIDAL_MIN_DAYS:
            continue
        names = [k for k, (_, days) in CONSTITUENTS_H.items() if span_d >= days]
        while names and len(past) < TIDAL_OBS_PER_PARAM * (1 + 2 * len(names)):
            names.pop()
        coef, *_ = np.linalg.lstsq(_design(past["t_s"].to_numpy(), names), past[["u", "v"]].to_numpy(), rcond=None)
        grid = start[i] + np.linspace(0.0, max(float(planned_s[i]), 0.0) if np.isfinite(planned_s[i]) else 0.0, 25)
        mean = _design(grid, names).mean(axis=0) @ coef
        u[i], v[i], used[i] = mean[0], mean[1], len(past)
    return u, v, used


def _fleet_reference(seg, obs):
    n = len(seg)
    u, v, used = np.full(n, np.nan), np.full(n, np.nan), np.zeros(n, np.int32)
    start = seg["start_time_utc"].astype("int64").to_numpy() / 1e9
    la, lo = seg["start_lat_deg"].to_numpy(float), seg["start_lon_deg"].to_numpy(float)
    known = obs["known_s"].to_numpy()
    for i in range(n):
        k = int(np.searchsorted(known, start[i], side="right"))
        if k == 0 or not np.isfinite(la[i]):
            continue
        past = obs.iloc[:k]
        d = np.asarray(inverse(np.full(k, la[i]), np.full(k, lo[i]), past["lat_deg"].to_numpy(),
                               past["lon_deg"].to_numpy())[0], float)
        w = np.exp(-(d / FLEET_SCALE_M) ** 2 - ((start[i] - past["t_s"].to_numpy()) / FLEET_SCALE_S) ** 2)
        w = np.where(np.isfinite(w), w, 0.0)
        if w.sum() <= 0:
            continue
        u[i] = float(w @ past["u"].to_numpy()) / (w.sum() + FLEET_NOISE)
        v[i] = float(w @ past["v"].to_numpy()) / (w.sum() + FLEET_NOISE)
        used[i] = past.loc[w > 1e-6, "glider"].nunique()
    return u, v, used


def _fleet_segments(seed=4) -> pd.DataFrame:
    """Four gliders over 40 days (3 h dives, a two-week gap in one glider's record, missing
    positions and currents): SEGMENTS-like rows."""
    rng = np.random.default_rng(seed)
    rows = []
    for g, n, lat in (("a", 300, 33.0), ("b", 250, 33.05), ("c", 120, 33.1), ("d", 40, 33.0)):
        hours = np.cumsum(rng.uniform(2.5, 4.0, n)) + rng.uniform(0, 24)
        if g == "c":
            hours[60:] += 14 * 24.0  # a fortnight ashore
        t = pd.Timestamp("2010-06-01T00:00Z") + pd.to_timedelta(hours, "h")
        start_lat = lat + np.cumsum(rng.normal(0, 0.01, n))
        start_lat[rng.choice(n, 3, replace=False)] = np.nan
        uu = 0.1 * np.cos(2 * np.pi * hours / 12.42) + rng.normal(0, 0.02, n)
        uu[rng.choice(n, 5, replace=False)] = np.nan
        rows.append(pd.DataFrame({
            "deployment": "fleet", "glider": g, "mission": f"{g}-2010-152-0", "segment_id": np.arange(n, dtype=np.int32),
            "start_time_utc": t, "end_time_utc": t + pd.Timedelta("3h"), "start_lat_deg": start_lat,
            "start_lon_deg": -118.0 + rng.normal(0, 0.05, n), "end_lat_deg": start_lat + 0.01,
            "end_lon_deg": -118.0 + rng.normal(0, 0.05, n), "range_wpt_m": 4000.0, "avg_speed_mps": 0.3,
            "is_dive": rng.random(n) > 0.05, "realised_water_vx_mps": uu,
            "realised_water_vy_mps": 0.05 * np.sin(2 * np.pi * hours / 12.42)}))
    seg = pd.concat(rows, ignore_index=True)
    return seg.sort_values(["start_time_utc", "mission", "segment_id"], kind="stable").reset_index(drop=True)


def test_tidal_and_fleet_forecasts_equal_the_per_segment_formulas():
    seg = _fleet_segments()
    obs = observations(seg)
    planned_s = seg["range_wpt_m"].to_numpy(float) / seg["avg_speed_mps"].to_numpy(float)
    for fast, slow in ((tidal(seg, obs, planned_s), _tidal_reference(seg, obs, planned_s)),
                       (fleet(seg, obs), _fleet_reference(seg, obs))):
        for a, b in zip(fast, slow):
            np.testing.assert_array_equal(a, b)
    u = fleet(seg, obs)[0]
    assert np.isfinite(u).sum() > 500 and np.isfinite(tidal(seg, obs, planned_s)[0]).sum() > 400
    # the history is long enough that most of it is beyond the time weight's reach
    start = seg["start_time_utc"].astype("int64").to_numpy()[-1] / 1e9
    assert (np.exp(-((start - obs["t_s"].to_numpy()) / FLEET_SCALE_S) ** 2) == 0).mean() > 0.5

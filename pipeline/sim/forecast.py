"""The causal forecasts the truth glider aims with for ``tidal``, ``fleet`` and ``hybrid``.

The replay computes them from ingested segments (:mod:`pipeline.aiming.forecasts`,
:func:`pipeline.aiming.hybrid.bias`); the simulator calls the same functions at each surfacing
with the segments its virtual fleet has flown so far (:func:`segments`): segment j of a mission
runs from surfacing j's first fix L (time, position, waypoint) to surfacing j + 1's first fix,
its realised current the 2 -> 3 update there (``first_fix_water_v*``). A glider's own dives and,
for ``fleet``, those of every glider flying the same method are known from their end; the
forecast functions keep only what ended before the dive starts.

Missions run concurrently in lock step (surfacing by surfacing), so a forecast needs the
missions that ended before it in time to have been flown first: :func:`fly_in_waves` flies the
runs in chronological waves (a wave: the earliest remaining mission with every mission starting
before the wave's last arrival, re-flown together until no more join) with the earlier waves'
segments as history.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pandas as pd

from pipeline.aiming.base import AimContext
from pipeline.aiming.forecasts import fleet, observations, tidal
from pipeline.aiming.hybrid import bias
from pipeline.config import ReplayParams
from pipeline.ocean.base import OceanReader
from pipeline.schema import FORECASTS, empty_frame

#: the methods whose aim needs the forecasts of this module
FORECAST_AIMS = ("tidal", "fleet", "hybrid")
#: the TRUTH columns :func:`segments` reads (besides glider, mission and aim_method)
_KNOWN = ("surfacing_id", "fix_time_utc", "fix_lat_deg", "fix_lon_deg", "wpt_lat_deg", "wpt_lon_deg",
          "avg_speed_mps", "first_fix_water_vx_mps", "first_fix_water_vy_mps")


def known_rows(runs: list, rows: list[dict[str, np.ndarray]], history: pd.DataFrame | None) -> pd.DataFrame:
    """The surfacings known so far as TRUTH-like rows: ``history`` (earlier waves) and the
    simulator's per-surfacing ``rows`` (dicts of arrays, ``run`` indexing ``runs``)."""
    idx = np.concatenate([r["run"] for r in rows])
    df = pd.DataFrame({c: np.concatenate([r[c] for r in rows]) for c in _KNOWN})
    df.insert(0, "glider", np.array([r.glider for r in runs], object)[idx])
    df.insert(1, "mission", np.array([r.mission_id for r in runs], object)[idx])
    df.insert(2, "aim_method", np.array([r.aim for r in runs], object)[idx])
    df["fix_time_utc"] = pd.to_datetime(df["fix_time_utc"], utc=True)
    if history is None or history.empty:
        return df
    return pd.concat([history[list(df.columns)], df], ignore_index=True)


def segments(truth: pd.DataFrame) -> pd.DataFrame:
    """SEGMENTS-like rows (the columns the forecasts read) of flown surfacings (TRUTH rows of
    any missions): one per surfacing that dived or is about to, ``end_*`` and
    ``realised_water_v*`` NaN while its next surfacing is not known."""
    t = truth.sort_values(["mission", "aim_method", "surfacing_id"], kind="stable")
    nxt = t.groupby(["mission", "aim_method"], sort=False).shift(-1)
    start = t["fix_time_utc"]
    return pd.DataFrame({
        "deployment": "sim", "glider": t["glider"].to_numpy(object), "mission": t["mission"].to_numpy(object),
        "aim_method": t["aim_method"].to_numpy(object), "segment_id": t["surfacing_id"].to_numpy(np.int32),
        "start_time_utc": start.to_numpy(), "end_time_utc": pd.to_datetime(nxt["fix_time_utc"], utc=True).to_numpy(),
        "start_lat_deg": t["fix_lat_deg"].to_numpy(float), "start_lon_deg": t["fix_lon_deg"].to_numpy(float),
        "end_lat_deg": nxt["fix_lat_deg"].to_numpy(float), "end_lon_deg": nxt["fix_lon_deg"].to_numpy(float),
        "wpt_lat_deg": t["wpt_lat_deg"].to_numpy(float), "wpt_lon_deg": t["wpt_lon_deg"].to_numpy(float),
        "realised_water_vx_mps": nxt["first_fix_water_vx_mps"].to_numpy(float),
        "realised_water_vy_mps": nxt["first_fix_water_vy_mps"].to_numpy(float),
        "avg_speed_mps": t["avg_speed_mps"].to_numpy(float), "is_dive": True,
    }).assign(start_time_utc=lambda d: pd.to_datetime(d["start_time_utc"], utc=True),
              end_time_utc=lambda d: pd.to_datetime(d["end_time_utc"], utc=True)).reset_index(drop=True)


def forecast_currents(aim: str, seg: pd.DataFrame, dives: pd.DataFrame, model: OceanReader,
                      max_depth_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The forecast (m/s, east and north) of method ``aim`` for each row of ``dives`` (rows of
    :func:`segments` about to dive, all flying ``aim``) from ``seg`` (every segment flown so far
    by gliders flying ``aim``, ``dives`` included): the tidal fit or fleet analysis of
    :mod:`pipeline.aiming.forecasts` (planned dive time |W - L| / m_avg_speed, as the forecast
    stage), or for ``hybrid`` the model bias of :func:`pipeline.aiming.hybrid.bias` over the
    mission's earlier dives. NaN where the method has no forecast yet."""
    from pipeline.geo import inverse

    if aim in ("tidal", "fleet"):
        obs = observations(seg)
        if aim == "fleet":
            return fleet(dives, obs)[:2]
        planned_s = inverse(dives["start_lat_deg"].to_numpy(), dives["start_lon_deg"].to_numpy(),
                            dives["wpt_lat_deg"].to_numpy(), dives["wpt_lon_deg"].to_numpy())[0] \
            / dives["avg_speed_mps"].to_numpy(float)
        return tidal(dives, obs, np.asarray(planned_s, float))[:2]
    if aim != "hybrid":
        raise ValueError(f"no simulator forecast for aiming method {aim!r} (have {FORECAST_AIMS})")
    u, v = np.full(len(dives), np.nan), np.full(len(dives), np.nan)
    for k, d in enumerate(dives.itertuples()):
        mine = seg[(seg["mission"] == d.mission) & (seg["segment_id"] <= d.segment_id)].sort_values("segment_id")
        n = len(mine)
        ctx = AimContext(mine.reset_index(drop=True), np.ones(n, bool), ReplayParams(), model, empty_frame(FORECASTS),
                         np.full(n, np.nan), np.ones(n, bool), np.full(n, np.nan), np.full(n, np.nan),
                         np.full(n, float(max_depth_m[k])))
        bx, by = bias(ctx)
        u[k], v[k] = bx[-1], by[-1]
    return u, v


def fly_in_waves(runs: list, fly: Callable[[list, pd.DataFrame | None], pd.DataFrame]) -> pd.DataFrame:
    """Fly ``runs`` (:class:`pipeline.sim.glider.Run`) in chronological waves with
    ``fly(wave_runs, history)`` (``history``: the TRUTH rows of the earlier waves, None for
    the first); returns every wave's rows."""
    remaining = sorted(runs, key=lambda r: (r.spec.start_utc, r.mission_id, r.aim))
    history: pd.DataFrame | None = None
    parts = []
    while remaining:
        wave = [remaining[0]]
        while True:
            rows = fly(wave, history)
            last = rows["arrive_time_utc"].max().to_datetime64()
            more = [r for r in remaining if r not in wave and r.spec.start_utc < last]
            if not more:
                break
            wave += more
        parts.append(rows)
        history = rows if history is None else pd.concat([history, rows], ignore_index=True)
        remaining = [r for r in remaining if r not in wave]
    return pd.concat(parts, ignore_index=True)


__all__ = ["FORECAST_AIMS", "fly_in_waves", "forecast_currents", "known_rows", "segments"]

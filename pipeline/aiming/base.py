"""What an aiming method is: a current forecast plus a way to aim through it (``docs/aiming.md``).

A method takes the :class:`AimContext` of a mission's segments and returns an :class:`Aim` per
segment. Methods that believe a constant current (the firmware's own, persistence, the tidal
fit, the fleet analysis, the oracle) aim by the exact constant-current solution, which is what
the kinematic flight model gives for a depth-uniform current; methods that believe a field (the
ocean model, the model plus a bias) fly through it with :func:`pipeline.glider.solver.solve_aim`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pandas as pd

from pipeline import geo
from pipeline.config import ReplayParams
from pipeline.glider.solver import constant_current_aim
from pipeline.ocean.base import OceanReader


@dataclass(frozen=True)
class AimContext:
    """The segments of one mission and what a method may aim with.

    ``seg``: SEGMENTS rows; ``usable``: L, W known and W within reach; ``forecasts``: the
    mission's FORECASTS rows (deployment-level forecasts: tidal, fleet); ``ocean``: the fetched
    model (None when the mission has none); ``onboard_speed_mps``: the glider's own speed;
    ``correction``: its current-correction switch; ``speed_mps`` / ``pitch_deg`` /
    ``max_depth_m``: the flight settings of the model flights (the paper's by default).
    """

    seg: pd.DataFrame
    usable: np.ndarray
    params: ReplayParams
    ocean: OceanReader | None
    forecasts: pd.DataFrame
    onboard_speed_mps: np.ndarray
    correction: np.ndarray
    speed_mps: np.ndarray
    pitch_deg: np.ndarray
    max_depth_m: np.ndarray

    @property
    def n(self) -> int:
        return len(self.seg)

    def column(self, name: str) -> np.ndarray:
        return self.seg[name].to_numpy(float)

    def forecast(self, method: str) -> tuple[np.ndarray, np.ndarray]:
        """A deployment-level forecast's (u, v) per segment (NaN where it has none)."""
        u, v = np.full(self.n, np.nan), np.full(self.n, np.nan)
        f = self.forecasts[self.forecasts["method"] == method]
        if len(f):
            at = pd.Index(self.seg["segment_id"].to_numpy()).get_indexer(f["segment_id"].to_numpy())
            ok = at >= 0
            u[at[ok]], v[at[ok]] = f["water_vx_mps"].to_numpy(float)[ok], f["water_vy_mps"].to_numpy(float)[ok]
        return u, v


@dataclass
class Aim:
    """One method's aim per segment. ``status``: ``ok`` | ``no_solution`` | ``aim_beyond_max_dive``
    | ``not_converged`` | ``no_forecast`` | ``not_aimed`` (L or W unusable); the aim point is NaN
    unless ``ok``. ``flight_time_s`` is T = |A - L| / ``speed_mps``; ``forecast_v*`` the constant
    current the method believed (NaN for field methods); ``pred_*`` the surfacing of its last
    flight through the field (NaN for constant-current methods); ``flights`` the flights flown."""

    lat_deg: np.ndarray
    lon_deg: np.ndarray
    flight_time_s: np.ndarray
    speed_mps: np.ndarray
    status: np.ndarray
    forecast_vx_mps: np.ndarray
    forecast_vy_mps: np.ndarray
    pred_lat_deg: np.ndarray
    pred_lon_deg: np.ndarray
    flights: np.ndarray


@dataclass(frozen=True)
class AimingMethod:
    """A registered aiming method: ``name`` (the column infix, ``aim_<name>_...``), a ``label``
    and a ``color`` for reports and replays, and ``aim(context) -> Aim``."""

    name: str
    label: str
    color: str
    aim: Callable[[AimContext], Aim]
    doc: str = ""


def constant_current(ctx: AimContext, vx: np.ndarray, vy: np.ndarray, speed_mps: np.ndarray | None = None) -> Aim:
    """The exact aim through a constant current (vx, vy) per segment at the glider's own speed:
    T solves |W - L - v T| = U T, A = W - v T (``no_forecast`` where the current is NaN,
    ``no_solution`` where it is faster than the glider towards W, ``aim_beyond_max_dive`` where T
    exceeds ``max_dive_s``)."""
    n = ctx.n
    u = ctx.onboard_speed_mps if speed_mps is None else speed_mps
    la, lo = ctx.column("start_lat_deg"), ctx.column("start_lon_deg")
    status = np.where(ctx.usable, "ok", "not_aimed").astype(object)
    have = np.isfinite(vx) & np.isfinite(vy)
    status[ctx.usable & ~have] = "no_forecast"
    go = ctx.usable & have
    lat, lon, t = np.full(n, np.nan), np.full(n, np.nan), np.full(n, np.nan)
    if go.any():
        we, wn = geo.enu(la[go], lo[go], ctx.column("wpt_lat_deg")[go], ctx.column("wpt_lon_deg")[go])
        _, t_go, solvable = constant_current_aim(we, wn, vx[go], vy[go], u[go])
        late = solvable & (t_go > ctx.params.max_dive_s)
        st = np.where(solvable, np.where(late, "aim_beyond_max_dive", "ok"), "no_solution")
        status[go] = st
        keep = st == "ok"
        idx = np.flatnonzero(go)[keep]
        lat[idx], lon[idx] = geo.offset(la[idx], lo[idx], (we - vx[go] * t_go)[keep], (wn - vy[go] * t_go)[keep])
        t[idx] = t_go[keep]
    nan = np.full(n, np.nan)
    return Aim(lat, lon, t, np.asarray(u, float), status, np.where(have, vx, np.nan), np.where(have, vy, np.nan),
               nan, nan.copy(), np.zeros(n, np.int32))




#: solver outcome -> Aim status
_STATUS = {"converged": "ok", "no_solution": "no_solution", "beyond_max_dive": "aim_beyond_max_dive",
           "not_converged": "not_converged", "invalid": "not_aimed"}


#: segments aimed through a field together: one step of the progress shown inside a mission
AIM_BATCH = 64


def through_field(ctx: AimContext, bias: tuple[np.ndarray, np.ndarray] | None = None, *, method: str = "") -> Aim:
    """The aim through the mission's ocean model (plus a constant ``bias`` current per segment)
    at the model flights' speed, by :func:`pipeline.glider.solver.solve_aim`, :data:`AIM_BATCH`
    usable segments at a time (a progress step each, named by ``method``); ``no_forecast`` for
    every usable segment when the mission has no model."""
    from pipeline.glider.solver import solve_aim
    from pipeline.log import progress

    n, p, use = ctx.n, ctx.params, ctx.usable
    nan = np.full(n, np.nan)
    if ctx.ocean is None or not use.any():
        status = np.where(use, "no_forecast", "not_aimed").astype(object)
        return Aim(nan, nan.copy(), nan.copy(), ctx.speed_mps.astype(float), status, nan.copy(), nan.copy(),
                   nan.copy(), nan.copy(), np.zeros(n, np.int32))
    bx, by = (np.nan_to_num(b) for b in bias) if bias is not None else (np.zeros(n), np.zeros(n))
    lat, lon = ctx.column("start_lat_deg"), ctx.column("start_lon_deg")
    wlat, wlon = ctx.column("wpt_lat_deg"), ctx.column("wpt_lon_deg")
    t0 = ctx.seg["start_time_utc"].to_numpy("datetime64[ns]")
    out = Aim(nan, nan.copy(), nan.copy(), ctx.speed_mps.astype(float), np.full(n, "not_aimed", dtype=object),
              nan.copy(), nan.copy(), nan.copy(), nan.copy(), np.zeros(n, np.int32))
    idx = np.flatnonzero(use)
    batches = np.array_split(idx, -(-idx.size // AIM_BATCH))
    mission = str(ctx.seg["mission"].iloc[0]) if "mission" in ctx.seg.columns else ""
    for b in progress(batches, desc=f"{mission} aim {method}".strip(), total=len(batches), unit="batches"):
        sol = solve_aim(lat[b], lon[b], wlat[b], wlon[b], t0[b], ctx.ocean, speed_mps=ctx.speed_mps[b],
                        pitch_deg=ctx.pitch_deg[b], max_depth_m=ctx.max_depth_m[b], time_step_s=p.time_step_s,
                        tolerance_m=p.tolerance_m, max_flights=p.max_iterations, max_dive_s=p.max_dive_s,
                        bias_east_mps=bx[b], bias_north_mps=by[b])
        out.lat_deg[b], out.lon_deg[b], out.flight_time_s[b] = sol.lat_deg, sol.lon_deg, sol.flight_time_s
        out.pred_lat_deg[b], out.pred_lon_deg[b], out.flights[b] = sol.pred_lat_deg, sol.pred_lon_deg, sol.flights
        out.status[b] = [_STATUS[s] for s in sol.status]
    return out


__all__ = ["Aim", "AimContext", "AimingMethod", "constant_current", "through_field"]

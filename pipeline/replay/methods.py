"""Every registered aiming method on a mission's segments, and the AIMS rows that score them in
the segment's realised current (``docs/aiming.md``)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from pipeline import geo
from pipeline.aiming import Aim, AimContext, methods
from pipeline.schema import AIMS


def aim_all(ctx: AimContext) -> dict[str, Aim]:
    """Each registered method's :class:`~pipeline.aiming.Aim`, by name, in registry order."""
    return {m.name: m.aim(ctx) for m in methods()}


def realised_landing(ctx: AimContext, aim: Aim) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Where the glider lands aiming at ``aim`` for its planned T in the segment's realised,
    depth-uniform current: A + v_realised T. Returns (lat, lon, |landing - W| m)."""
    n = ctx.n
    la, lo = ctx.column("start_lat_deg"), ctx.column("start_lon_deg")
    vx, vy = ctx.column("realised_water_vx_mps"), ctx.column("realised_water_vy_mps")
    ok = np.isfinite(aim.lat_deg) & np.isfinite(aim.flight_time_s) & np.isfinite(vx) & np.isfinite(vy)
    lat, lon, miss = np.full(n, np.nan), np.full(n, np.nan), np.full(n, np.nan)
    if ok.any():
        ae, an = geo.enu(la[ok], lo[ok], aim.lat_deg[ok], aim.lon_deg[ok])
        t = aim.flight_time_s[ok]
        lat[ok], lon[ok] = geo.offset(la[ok], lo[ok], ae + vx[ok] * t, an + vy[ok] * t)
        we, wn = geo.enu(la[ok], lo[ok], ctx.column("wpt_lat_deg")[ok], ctx.column("wpt_lon_deg")[ok])
        miss[ok] = np.hypot(ae + vx[ok] * t - we, an + vy[ok] * t - wn)
    return lat, lon, miss


def aims_table(ctx: AimContext, aims: dict[str, Aim]) -> pd.DataFrame:
    """AIMS rows: one per segment and method."""
    seg, n = ctx.seg, ctx.n
    la, lo = ctx.column("start_lat_deg"), ctx.column("start_lon_deg")
    frames = []
    for name, a in aims.items():
        rng, brg = np.full(n, np.nan), np.full(n, np.nan)
        ok = np.isfinite(a.lat_deg)
        if ok.any():
            rng[ok], brg[ok] = geo.inverse(la[ok], lo[ok], a.lat_deg[ok], a.lon_deg[ok])
        r_lat, r_lon, r_miss = realised_landing(ctx, a)
        frames.append(pd.DataFrame({
            "deployment": seg["deployment"].to_numpy(object), "glider": seg["glider"].to_numpy(object),
            "mission": seg["mission"].to_numpy(object), "segment_id": seg["segment_id"].to_numpy(np.int32),
            "method": name, "status": a.status, "aim_lat_deg": a.lat_deg, "aim_lon_deg": a.lon_deg, "range_m": rng,
            "bearing_deg": brg, "flight_time_s": a.flight_time_s, "speed_mps": a.speed_mps,
            "forecast_vx_mps": a.forecast_vx_mps, "forecast_vy_mps": a.forecast_vy_mps,
            "pred_lat_deg": a.pred_lat_deg, "pred_lon_deg": a.pred_lon_deg, "flights": a.flights.astype(np.int32),
            "realised_lat_deg": r_lat, "realised_lon_deg": r_lon, "realised_miss_m": r_miss,
        }))
    if not frames:
        return AIMS.schema.empty_table().to_pandas()
    return pd.concat(frames, ignore_index=True)[AIMS.names]


__all__ = ["aim_all", "aims_table", "realised_landing"]

"""``hybrid``: the ocean model plus the recent bias between it and the glider's own estimates:
the mean, over the mission's last :data:`BIAS_DIVES` earlier dives, of the realised current
minus the model's current at the dive's middle (mid time, mid position, mid yo depth)."""

from __future__ import annotations

import numpy as np

from pipeline.aiming.base import Aim, AimContext, AimingMethod, through_field

BIAS_DIVES = 3


def bias(ctx: AimContext) -> tuple[np.ndarray, np.ndarray]:
    """Per segment, the model's bias over the earlier dives known at its start (NaN: none yet)."""
    n = ctx.n
    bx, by = np.full(n, np.nan), np.full(n, np.nan)
    if ctx.ocean is None or n == 0:
        return bx, by
    seg = ctx.seg
    t0 = seg["start_time_utc"].to_numpy("datetime64[ns]")
    t1 = seg["end_time_utc"].to_numpy("datetime64[ns]")
    mid = t0 + (t1 - t0) // 2
    lat = 0.5 * (ctx.column("start_lat_deg") + ctx.column("end_lat_deg"))
    lon = 0.5 * (ctx.column("start_lon_deg") + ctx.column("end_lon_deg"))
    ok = np.isfinite(lat) & np.isfinite(lon) & ~np.isnat(mid)
    mu, mv = np.full(n, np.nan), np.full(n, np.nan)
    if ok.any():
        s = ctx.ocean.sample(mid[ok], lat[ok], lon[ok], 0.5 * ctx.max_depth_m[ok])
        mu[ok], mv[ok] = s.u_east_mps, s.v_north_mps
    du, dv = ctx.column("realised_water_vx_mps") - mu, ctx.column("realised_water_vy_mps") - mv
    dive = seg["is_dive"].astype("boolean").fillna(True).to_numpy(bool)
    known = np.isfinite(du) & np.isfinite(dv) & dive
    end = seg["end_time_utc"].to_numpy("datetime64[ns]")
    for i in range(n):
        past = np.flatnonzero(known & (end <= t0[i]))[-BIAS_DIVES:]
        if past.size:
            bx[i], by[i] = du[past].mean(), dv[past].mean()
    return bx, by


def aim(ctx: AimContext) -> Aim:
    bx, by = bias(ctx)
    out = through_field(ctx, (bx, by), method="hybrid")
    out.forecast_vx_mps, out.forecast_vy_mps = bx, by  # the bias it added to the model
    return out


METHOD = AimingMethod("hybrid", "ocean model + recent bias", "tab:olive", aim, __doc__)

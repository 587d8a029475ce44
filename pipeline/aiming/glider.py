"""``glider``: the firmware's own aim, A = W - v_c |W - L| / U (the paper's A_glider): the
current in force, the glider's own speed and switch (``docs/firmware.md``)."""

from __future__ import annotations

import numpy as np

from pipeline import geo
from pipeline.aiming.base import Aim, AimContext, AimingMethod
from pipeline.glider.onboard import aim_glider


def aim(ctx: AimContext) -> Aim:
    n, use = ctx.n, ctx.usable
    la, lo = ctx.column("start_lat_deg"), ctx.column("start_lon_deg")
    vx, vy = ctx.column("water_vx_mps"), ctx.column("water_vy_mps")
    lat, lon, t = np.full(n, np.nan), np.full(n, np.nan), np.full(n, np.nan)
    lat[use], lon[use] = aim_glider(la[use], lo[use], ctx.column("wpt_lat_deg")[use], ctx.column("wpt_lon_deg")[use],
                                    vx[use], vy[use], speed_mps=ctx.onboard_speed_mps[use],
                                    form=ctx.params.onboard_form, correction=ctx.correction[use])
    got = use & np.isfinite(lat)
    if got.any():
        t[got] = geo.inverse(la[got], lo[got], lat[got], lon[got])[0] / ctx.onboard_speed_mps[got]
    status = np.where(got, "ok", np.where(use, "no_solution", "not_aimed")).astype(object)
    held = np.where(ctx.correction, np.nan_to_num(vx), 0.0), np.where(ctx.correction, np.nan_to_num(vy), 0.0)
    nan = np.full(n, np.nan)
    return Aim(lat, lon, t, ctx.onboard_speed_mps.astype(float), status, held[0], held[1], nan, nan.copy(),
               np.zeros(n, np.int32))


METHOD = AimingMethod("glider", "on-board (firmware)", "tab:blue", aim, __doc__)

"""``persistence``: the current in force (what the firmware used) taken as the coming dive's
current, aimed at exactly (flown through the constant current at the glider's own speed)."""

from __future__ import annotations

from pipeline.aiming.base import Aim, AimContext, AimingMethod, constant_current


def aim(ctx: AimContext) -> Aim:
    return constant_current(ctx, ctx.column("water_vx_mps"), ctx.column("water_vy_mps"))


METHOD = AimingMethod("persistence", "persistence", "tab:orange", aim, __doc__)

"""``oracle``: the segment's own realised current (the glider's first-fix estimate at its end):
the bound no forecast can beat, and a check of the scoring (its realised miss is ~0)."""

from __future__ import annotations

from pipeline.aiming.base import Aim, AimContext, AimingMethod, constant_current


def aim(ctx: AimContext) -> Aim:
    return constant_current(ctx, ctx.column("realised_water_vx_mps"), ctx.column("realised_water_vy_mps"))


METHOD = AimingMethod("oracle", "oracle (realised current)", "tab:gray", aim, __doc__)

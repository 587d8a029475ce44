"""``ocean``: the paper's A_ocean (A_ROMS): the aim through the fetched ocean-model currents,
flown along the sawtooth at the paper's speed."""

from __future__ import annotations

from pipeline.aiming.base import Aim, AimContext, AimingMethod, through_field


def aim(ctx: AimContext) -> Aim:
    return through_field(ctx, method="ocean")


METHOD = AimingMethod("ocean", "ocean model", "tab:green", aim, __doc__)

"""``fleet``: an objective analysis at L and the dive time of every glider's realised currents
known before the dive (:func:`pipeline.aiming.forecasts.fleet`, computed per deployment by the
forecast stage)."""

from __future__ import annotations

from pipeline.aiming.base import Aim, AimContext, AimingMethod, constant_current


def aim(ctx: AimContext) -> Aim:
    return constant_current(ctx, *ctx.forecast("fleet"))


METHOD = AimingMethod("fleet", "fleet objective analysis", "tab:brown", aim, __doc__)

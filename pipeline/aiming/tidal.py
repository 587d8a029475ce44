"""``tidal``: the glider's own earlier realised currents (at least a day of them) fitted with a
mean and the tidal constituents the record resolves, averaged over the coming dive
(:func:`pipeline.aiming.forecasts.tidal`, computed per deployment by the forecast stage)."""

from __future__ import annotations

from pipeline.aiming.base import Aim, AimContext, AimingMethod, constant_current


def aim(ctx: AimContext) -> Aim:
    return constant_current(ctx, *ctx.forecast("tidal"))


METHOD = AimingMethod("tidal", "tidal fit of the glider's own currents", "tab:purple", aim, __doc__)

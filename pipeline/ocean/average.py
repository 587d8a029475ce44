"""Depth-averaged currents as a glider's sawtooth samples them.

A glider dives and climbs at a constant vertical speed, so it spends equal time in equal depth
intervals between ``min_depth_m`` and its turn depth: its time-averaged current is the uniform
average over depth of the current profile at each (time, position). The average is taken with
the midpoint rule on ``n_depths`` levels.
"""

from __future__ import annotations

import numpy as np

from pipeline.ocean.base import OK, OceanReader, Sample


def depth_averaged(ocean: OceanReader, times, lats, lons, max_depth_m, *, min_depth_m=0.0,
                   n_depths: int = 32) -> Sample:
    """Current (east, north; m/s) averaged uniformly over depth from ``min_depth_m`` to
    ``max_depth_m`` (m, positive down) at each point (arrays broadcast together, shape S).

    A point whose profile has any invalid sample (land, outside coverage, below the bottom) is
    NaN with the reason of its first invalid sample.
    """
    times, lats, lons, dmax, dmin = np.broadcast_arrays(
        np.asarray(times, "datetime64[ns]"), np.asarray(lats, float), np.asarray(lons, float),
        np.asarray(max_depth_m, float), np.asarray(min_depth_m, float))
    frac = (np.arange(n_depths) + 0.5) / n_depths
    depths = dmin[..., None] + (dmax - dmin)[..., None] * frac
    s = ocean.sample(times[..., None], lats[..., None], lons[..., None], depths)
    bad = s.reason != OK
    first_bad = np.take_along_axis(s.reason, np.argmax(bad, axis=-1)[..., None], axis=-1)[..., 0]
    reason = np.where(bad.any(axis=-1), first_bad, OK).astype(np.int8)
    u = np.where(reason == OK, s.u_east_mps.mean(axis=-1), np.nan)
    v = np.where(reason == OK, s.v_north_mps.mean(axis=-1), np.nan)
    return Sample(u, v, reason)

"""The NAVIGATION table of one mission: the glider's own navigation records, converted.

One row per record time holding any of :data:`NAV_SENSORS` (a time logged by two files, sbd and
dbd of one segment, is one row: each column takes the first file's value that is not missing).
Positions go from NMEA DDMM to decimal degrees, angles from radians to degrees; Slocum's
69696969 marker becomes NaN. ``c_wpt_lat/lon`` are held from their last update (the goal in
force; (0, 0), an unset goal, is NaN), the other sensors are NaN in records that did not update them.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from pipeline.geo import nmea_to_decimal
from pipeline.ingest.build import _utc
from pipeline.ingest.firmware import Sensors, held, valid
from pipeline.ingest.files import glider_of
from pipeline.schema import NAVIGATION, empty_frame

#: sensor -> (column, conversion of the raw value)
NAV_SENSORS = {
    "m_lat": ("lat_deg", nmea_to_decimal),
    "m_lon": ("lon_deg", nmea_to_decimal),
    "m_depth": ("depth_m", lambda v: v),
    "m_heading": ("heading_deg", lambda v: np.mod(np.degrees(v), 360.0)),
    "m_pitch": ("pitch_deg", np.degrees),
    "m_roll": ("roll_deg", np.degrees),
}


def navigation(s: Sensors | None, files: list[str], deployment: str, mission: str) -> pd.DataFrame:
    """The NAVIGATION rows of one mission from its binary series (empty frame when none)."""
    if not s:
        return empty_frame(NAVIGATION)
    series = {name: valid(s, name) for name in NAV_SENSORS}
    times = [x[0] for x in series.values() if len(x[0])]
    if not times:
        return empty_frame(NAVIGATION)
    t = np.unique(np.concatenate(times))  # one row per record time (sbd + dbd of a segment: one row)
    cols: dict[str, np.ndarray] = {}
    file = np.full(t.size, -1, dtype=np.int64)
    for name, (col, convert) in NAV_SENSORS.items():
        tv, vv, fv = series[name]
        j = np.searchsorted(tv, t, side="left")  # the first file's value logged at that time
        jj = np.clip(j, 0, max(tv.size - 1, 0))
        hit = (j < tv.size) & (tv[jj] == t) if tv.size else np.zeros(t.size, bool)
        cols[col] = np.where(hit, np.asarray(convert(vv), dtype=float)[jj] if tv.size else np.nan, np.nan)
        file = np.where((file < 0) & hit, fv[jj] if tv.size else -1, file)
    df = pd.DataFrame({"time_s": t, **cols})
    for sensor, col in (("c_wpt_lat", "wpt_lat_deg"), ("c_wpt_lon", "wpt_lon_deg")):
        tw, vw, _ = valid(s, sensor)
        df[col] = held(tw, nmea_to_decimal(vw), t)
    unset = (df["wpt_lat_deg"] == 0) & (df["wpt_lon_deg"] == 0)  # (0, 0): no waypoint set
    df.loc[unset, ["wpt_lat_deg", "wpt_lon_deg"]] = np.nan
    df["source_file"] = np.asarray(files, dtype=object)[file] if files else ""
    df["time_utc"] = _utc(t)
    df["deployment"], df["mission"] = deployment, mission
    df["glider"] = glider_of(mission)
    return df[NAVIGATION.names]

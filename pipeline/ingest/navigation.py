"""The NAVIGATION table of one mission: the glider's own navigation records, converted.

One row per record time holding any of :data:`NAV_SENSORS` (a time logged by two files, sbd and
dbd of one segment, is one row: each column takes the first file's value that is not missing).
Positions go from NMEA DDMM to decimal degrees, angles from radians to degrees; Slocum's
69696969 marker becomes NaN. ``c_wpt_lat/lon`` are held from their last update (the goal in
force; (0, 0), an unset goal, is NaN), the other sensors are NaN in records that did not update them.
"""

from __future__ import annotations

import numpy as np
import pyarrow as pa

from pipeline.geo import nmea_to_decimal
from pipeline.ingest.build import _utc
from pipeline.ingest.firmware import Sensors, held, valid
from pipeline.ingest.files import glider_of
from pipeline.ingest.frames import arrow, text_array
from pipeline.schema import NAVIGATION

#: sensor -> (column, conversion of the raw value)
NAV_SENSORS = {
    "m_lat": ("lat_deg", nmea_to_decimal),
    "m_lon": ("lon_deg", nmea_to_decimal),
    "m_depth": ("depth_m", lambda v: v),
    "m_heading": ("heading_deg", lambda v: np.mod(np.degrees(v), 360.0)),
    "m_pitch": ("pitch_deg", np.degrees),
    "m_roll": ("roll_deg", np.degrees),
}


def navigation(s: Sensors | None, files: list[str], deployment: str, mission: str) -> pa.Table:
    """The NAVIGATION rows of one mission from its binary series, as the Arrow table that is
    written (166,000 rows on the largest shared mission, read by nothing else in ingest)."""
    if not s:
        return arrow(NAVIGATION, {}, 0)
    series = {name: valid(s, name) for name in NAV_SENSORS}
    times = [x[0] for x in series.values() if len(x[0])]
    if not times:
        return arrow(NAVIGATION, {}, 0)
    t = np.unique(np.concatenate(times))  # one row per record time (sbd + dbd of a segment: one row)
    cols: dict[str, object] = {"time_s": t, "time_utc": _utc(t), "deployment": deployment, "mission": mission,
                               "glider": glider_of(mission)}
    file = np.full(t.size, -1, dtype=np.int64)
    for name, (col, convert) in NAV_SENSORS.items():
        tv, vv, fv = series[name]
        first = np.ones(tv.size, bool)  # of a time logged twice, the first file's value
        first[1:] = tv[1:] != tv[:-1]
        row = np.searchsorted(t, tv[first])  # every logged time is one of t
        cols[col] = np.full(t.size, np.nan)
        cols[col][row] = np.asarray(convert(vv[first]), dtype=float)
        unset = file[row] < 0
        file[row[unset]] = fv[first][unset]
    wpt = [held(tw, nmea_to_decimal(vw), t) for tw, vw, _ in (valid(s, "c_wpt_lat"), valid(s, "c_wpt_lon"))]
    unset = (wpt[0] == 0) & (wpt[1] == 0)  # (0, 0): no waypoint set
    cols["wpt_lat_deg"], cols["wpt_lon_deg"] = (np.where(unset, np.nan, v) for v in wpt)
    cols["source_file"] = text_array(files, file, type=NAVIGATION.schema.field("source_file").type) if files else ""
    return arrow(NAVIGATION, cols, t.size)

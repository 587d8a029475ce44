"""The STEERING table of one mission: every underwater ``c_heading`` record with the inputs the
Slocum heading controller computes it from, each held from its last update (the binaries log a
sensor when it changes). ``pipeline.glider.steering`` replays the controller on it.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from pipeline.geo import nmea_to_decimal
from pipeline.ingest import firmware as fw
from pipeline.ingest.build import _utc
from pipeline.ingest.files import glider_of
from pipeline.schema import STEERING, empty_frame

#: sensor -> (column, conversion of the raw value) for the held inputs
_HELD = {
    "m_x_lmc": ("x_lmc_m", None), "m_y_lmc": ("y_lmc_m", None),
    "c_wpt_x_lmc": ("wpt_x_lmc_m", None), "c_wpt_y_lmc": ("wpt_y_lmc_m", None),
    "m_lat": ("lat_deg", nmea_to_decimal), "m_lon": ("lon_deg", nmea_to_decimal),
    "c_wpt_lat": ("wpt_lat_deg", nmea_to_decimal), "c_wpt_lon": ("wpt_lon_deg", nmea_to_decimal),
    "m_water_vx": ("water_vx_mps", None), "m_water_vy": ("water_vy_mps", None),
    "m_avg_speed": ("avg_speed_mps", None),
}


def steering(s: fw.Sensors | None, seg: pd.DataFrame, deployment: str, mission: str) -> pd.DataFrame:
    """STEERING rows of one mission: the ``c_heading`` records logged while ``x_dr_state`` was 1,
    inside a segment (between its L and its end fix); empty when c_heading is not logged."""
    if not s or not len(seg):
        return empty_frame(STEERING)
    t, heading, _ = fw.valid(s, "c_heading")
    t, first = np.unique(t, return_index=True)  # a record read from two files (sbd + dbd) once
    heading = heading[first]
    t0 = seg["start_time_utc"].astype("int64").to_numpy() / 1e9
    t1 = seg["end_time_utc"].astype("int64").to_numpy() / 1e9
    k = np.searchsorted(t0, t, side="right") - 1
    inside = (k >= 0) & (t < t1[np.clip(k, 0, None)])
    inside &= fw.setting_at(s, "x_dr_state", t) == fw.DR_UNDERWATER
    if not inside.any():
        return empty_frame(STEERING)
    t, heading, k = t[inside], heading[inside], k[inside]
    df = pd.DataFrame({"deployment": deployment, "glider": glider_of(mission), "mission": mission,
                       "segment_id": seg["segment_id"].to_numpy(np.int32)[k], "time_utc": _utc(t),
                       "c_heading_deg": np.mod(np.degrees(heading), 360.0)})
    for sensor, (col, convert) in _HELD.items():
        v = fw.setting_at(s, sensor, t)
        df[col] = convert(v) if convert is not None else v
    corr = fw.setting_at(s, "u_use_current_correction", t)
    df["current_correction"] = pd.array(np.where(np.isfinite(corr), corr != 0, None), dtype="boolean")
    unset = (df["wpt_lat_deg"] == 0) & (df["wpt_lon_deg"] == 0)
    df.loc[unset, ["wpt_lat_deg", "wpt_lon_deg"]] = np.nan
    return df[STEERING.names]


__all__ = ["steering"]

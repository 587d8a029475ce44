"""The forecast stage: the deployment-level current forecasts (tidal fit, fleet analysis) of
every segment, one ``forecasts/<mission>.parquet`` per mission (schema FORECASTS).

A deployment-level stage because a forecast uses every glider's earlier missions; causal
forecasts of a mission do not change when a later mission does, so (content hashes) its replay
is not re-run.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from pipeline.aiming.forecasts import fleet, observations, tidal
from pipeline.config import ReplayParams
from pipeline.io import read_table, write_table
from pipeline.layout import DeploymentLayout
from pipeline.log import get_logger
from pipeline.schema import FORECASTS, SEGMENTS, empty_frame

log = get_logger(__name__)


def forecast_frame(seg: pd.DataFrame, params: ReplayParams = ReplayParams()) -> pd.DataFrame:
    """FORECASTS rows of every segment of ``seg`` (SEGMENTS rows of a whole deployment)."""
    if seg.empty:
        return empty_frame(FORECASTS)
    seg = seg.sort_values(["start_time_utc", "mission", "segment_id"], kind="stable").reset_index(drop=True)
    obs = observations(seg)
    speed = seg["avg_speed_mps"].to_numpy(float)
    speed = np.where(np.isfinite(speed) & (speed > 0), speed, params.speed_mps)
    planned_s = seg["range_wpt_m"].to_numpy(float) / speed
    frames = []
    for method, (u, v, used) in (("tidal", tidal(seg, obs, planned_s)), ("fleet", fleet(seg, obs))):
        frames.append(pd.DataFrame({
            "deployment": seg["deployment"].to_numpy(object), "glider": seg["glider"].to_numpy(object),
            "mission": seg["mission"].to_numpy(object), "segment_id": seg["segment_id"].to_numpy(np.int32),
            "method": method, "water_vx_mps": u, "water_vy_mps": v, "n_used": used.astype(np.int32)}))
    return pd.concat(frames, ignore_index=True)[FORECASTS.names]


def forecast(deployment_dir: Path, params: ReplayParams = ReplayParams()) -> list[Path]:
    """Write ``forecasts/<mission>.parquet`` for every mission of the deployment's segments."""
    layout = DeploymentLayout(Path(deployment_dir))
    path = layout.table(SEGMENTS)
    seg = read_table(path) if path.is_file() else empty_frame(SEGMENTS)
    rows = forecast_frame(seg, params)
    out = []
    for mission, part in rows.groupby("mission", sort=True):
        out.append(write_table(part.sort_values(["method", "segment_id"]), layout.forecasts(str(mission)),
                               FORECASTS.schema))
    found = rows.groupby("method")["water_vx_mps"].apply(lambda x: int(np.isfinite(x).sum())).to_dict()
    log.info("forecast %s: %d segments; with a forecast: %s", layout.name, len(seg),
             ", ".join(f"{k} {v}" for k, v in sorted(found.items())) or "none")
    return out


__all__ = ["forecast", "forecast_frame"]

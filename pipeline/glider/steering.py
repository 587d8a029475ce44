"""The Slocum heading controller, replayed (``docs/firmware.md``).

Under water the firmware recomputes the commanded heading ``c_heading`` continuously from its
dead-reckoned position P, not once per dive. With the current correction on it steers for the
aim point ``A = W - v_c |W - P| / U`` (v_c the current in force, U its ``m_avg_speed``), with it
off for W itself; the bearing is taken in its local mission coordinates (LMC), a plane rotated
and shifted from UTM, as if LMC north were true north. On comet-2016 (correction on) this
reproduces ``c_heading`` to a median 0.004 deg, on modena-2015 (off) to 0.002 deg.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from pipeline import geo
from pipeline.types import SteeringFrame


def commanded_heading_deg(x_m, y_m, wpt_x_m, wpt_y_m, water_vx_mps, water_vy_mps, speed_mps, correction) -> np.ndarray:
    """Heading (deg clockwise from the frame's north, [0, 360)) the controller commands at P =
    (x, y) for the goal W in a plane: towards ``W - v_c |W - P| / U`` when ``correction``, else
    towards W. NaN where an input it needs is missing."""
    x, y, wx, wy, vx, vy, u = (np.asarray(a, float) for a in (x_m, y_m, wpt_x_m, wpt_y_m, water_vx_mps,
                                                               water_vy_mps, speed_mps))
    corr = np.asarray(correction, bool)
    t = np.hypot(wx - x, wy - y) / u
    ax = np.where(corr, wx - vx * t, wx)
    ay = np.where(corr, wy - vy * t, wy)
    return np.mod(np.degrees(np.arctan2(ax - x, ay - y)), 360.0)


def model_heading_deg(steer: pd.DataFrame, frame: SteeringFrame = "lmc", speed_mps: float | None = None) -> np.ndarray:
    """The controller's heading at every STEERING record (deg).

    Parameters
    ----------
    steer : rows of schema STEERING
    frame : ``lmc`` (the logged LMC positions where all four are logged, else geodesic) or
        ``geodesic`` (the plane of the azimuthal-equidistant projection at P, whose bearings are
        geodesic)
    speed_mps : a constant U instead of the logged ``m_avg_speed`` (to show that it matters)
    """
    n = len(steer)
    u = steer["avg_speed_mps"].to_numpy(float) if speed_mps is None else np.full(n, float(speed_mps))
    corr = steer["current_correction"].astype("boolean")
    known = corr.notna().to_numpy()
    corr = corr.fillna(False).to_numpy(bool)
    vx, vy = steer["water_vx_mps"].to_numpy(float), steer["water_vy_mps"].to_numpy(float)
    lat, lon = steer["lat_deg"].to_numpy(float), steer["lon_deg"].to_numpy(float)
    we, wn = geo.enu(lat, lon, steer["wpt_lat_deg"].to_numpy(float), steer["wpt_lon_deg"].to_numpy(float))
    out = commanded_heading_deg(np.zeros(n), np.zeros(n), we, wn, vx, vy, u, corr)
    if frame == "lmc":
        cols = [steer[c].to_numpy(float) for c in ("x_lmc_m", "y_lmc_m", "wpt_x_lmc_m", "wpt_y_lmc_m")]
        lmc = np.isfinite(np.stack(cols)).all(axis=0)
        out = np.where(lmc, commanded_heading_deg(*cols, vx, vy, u, corr), out)
    return np.where(known, out, np.nan)


def segment_residuals(steer: pd.DataFrame, segment_ids: np.ndarray, frame: SteeringFrame = "lmc",
                      speed_mps: float | None = None) -> dict[str, np.ndarray]:
    """Per segment (in the order of ``segment_ids``): ``heading_residual_rms_deg`` and
    ``heading_residual_max_deg`` (the largest |c_heading - model|, wrapped) over its underwater
    records, ``heading_residual_n``, and ``start_c_heading_deg`` (the first record's command)."""
    n = len(segment_ids)
    out = {"heading_residual_rms_deg": np.full(n, np.nan), "heading_residual_max_deg": np.full(n, np.nan),
           "heading_residual_n": np.zeros(n, np.int32), "start_c_heading_deg": np.full(n, np.nan)}
    if not len(steer):
        return out
    r = geo.wrap180(steer["c_heading_deg"].to_numpy(float) - model_heading_deg(steer, frame, speed_mps))
    df = pd.DataFrame({"seg": steer["segment_id"].to_numpy(), "r": r, "t": steer["time_utc"].to_numpy(),
                       "c": steer["c_heading_deg"].to_numpy(float)}).sort_values("t", kind="stable")
    first = df.groupby("seg")["c"].first()
    ok = df[np.isfinite(df["r"])]
    g = ok.groupby("seg")["r"]
    stats = pd.DataFrame({"rms": np.sqrt(g.apply(lambda x: np.mean(x**2))), "max": g.apply(lambda x: np.abs(x).max()),
                          "n": g.size()})
    where = pd.Index(segment_ids)
    hit = where.get_indexer(stats.index)
    keep = hit >= 0
    out["heading_residual_rms_deg"][hit[keep]] = stats["rms"].to_numpy()[keep]
    out["heading_residual_max_deg"][hit[keep]] = stats["max"].to_numpy()[keep]
    out["heading_residual_n"][hit[keep]] = stats["n"].to_numpy(np.int32)[keep]
    h = where.get_indexer(first.index)
    out["start_c_heading_deg"][h[h >= 0]] = first.to_numpy()[h >= 0]
    return out


__all__ = ["commanded_heading_deg", "model_heading_deg", "segment_residuals"]

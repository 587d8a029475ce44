"""A realistic synthetic replay output (REPLAY + TRACKS + SURFACINGS, optionally AIMS) for exercising the export.

The tests and ``bench/export.py`` use it to write missions of any length without running the
ingest and replay stages; every row is labelled ``ocean_synthetic = True``. Geometry is
consistent: ranges and bearings come from :mod:`pipeline.geo`, tracks run from L to the
predicted surfacing of A_ocean on the sawtooth of :func:`pipeline.glider.flight.sawtooth_depth_m`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from pipeline import geo
from pipeline.config import PAPER_MAX_DEPTH_M, PAPER_PITCH_DEG, PAPER_SPEED_MPS
from pipeline.io import write_table
from pipeline.glider.flight import sawtooth_depth_m
from pipeline.layout import DeploymentLayout
from pipeline.schema import AIMS, REPLAY, SURFACINGS, TRACKS

SPEED_MPS = PAPER_SPEED_MPS
PITCH_DEG = PAPER_PITCH_DEG
MAX_DEPTH_M = PAPER_MAX_DEPTH_M
SURFACE_STAY_S = 600.0


def _utc(ns: np.ndarray) -> pd.Series:
    return pd.Series(pd.to_datetime(np.asarray(ns, dtype="datetime64[ns]"), utc=True))


def synthetic_mission(n_segments: int = 12, *, deployment: str = "demo", glider: str = "usc",
                      mission: str = "usc-2012-201-3", step_s: float = 20.0, leg_m: float = 2000.0,
                      start_time_utc: str = "2012-07-19T15:41:58", seed: int = 0
                      ) -> tuple[pd.DataFrame, pd.DataFrame, pd.DataFrame]:
    """Replay rows, track samples and surfacings of one synthetic mission.

    Parameters
    ----------
    n_segments : int
        Dive segments (surfacings = n_segments + 1).
    step_s : float
        Track sample spacing (s).
    leg_m : float
        Distance from L to each waypoint (m); legs turn 90 degrees clockwise each dive.

    Returns
    -------
    replay, tracks, surfacings : pandas.DataFrame
        Columns of REPLAY, TRACKS and SURFACINGS (pipeline.schema).
    """
    rng = np.random.default_rng(seed)
    n = n_segments
    ids = dict(deployment=deployment, glider=glider, mission=mission)
    bearing_wpt = np.mod(45.0 + 90.0 * np.arange(n), 360.0)
    cur_e = 0.12 + 0.03 * rng.standard_normal(n)
    cur_n = -0.05 + 0.03 * rng.standard_normal(n)
    duration = leg_m / SPEED_MPS * (1.0 + 0.05 * rng.random(n))
    # start positions: each dive starts where the previous one surfaced (a small miss of W)
    miss_e, miss_n = 300.0 * rng.standard_normal(n), 300.0 * rng.standard_normal(n)
    lat_l, lon_l = np.empty(n), np.empty(n)
    lat_w, lon_w = np.empty(n), np.empty(n)
    lat, lon = 33.42, -118.50
    for i in range(n):  # per segment (not per sample): each start depends on the previous end
        lat_l[i], lon_l[i] = lat, lon
        lat_w[i], lon_w[i] = geo.forward(lat, lon, bearing_wpt[i], leg_m)
        lat, lon = geo.offset(lat_w[i], lon_w[i], miss_e[i], miss_n[i])
    lat_end, lon_end = lat, lon
    end_lat = np.r_[lat_l[1:], lat_end]
    end_lon = np.r_[lon_l[1:], lon_end]
    t0 = np.datetime64(start_time_utc, "ns")
    stay = np.timedelta64(int(SURFACE_STAY_S * 1e9), "ns")
    dur_ns = (duration * 1e9).astype(np.int64).astype("timedelta64[ns]")
    first_fix = t0 + np.r_[np.timedelta64(0, "ns"), np.cumsum(dur_ns + stay)]
    start_t, end_t = first_fix[:-1] + stay, first_fix[1:]

    drift = duration[:, None] * np.c_[cur_e, cur_n]
    ag_lat, ag_lon = geo.offset(lat_w, lon_w, -drift[:, 0], -drift[:, 1])
    ao_lat, ao_lon = geo.offset(lat_w, lon_w, -1.1 * drift[:, 0], -0.9 * drift[:, 1])
    po_lat, po_lon = geo.offset(lat_w, lon_w, 5.0 * rng.standard_normal(n), 5.0 * rng.standard_normal(n))
    pg_lat, pg_lon = geo.offset(lat_w, lon_w, 0.1 * drift[:, 0], -0.1 * drift[:, 1])
    r_g, b_g = geo.inverse(lat_l, lon_l, ag_lat, ag_lon)
    r_o, b_o = geo.inverse(lat_l, lon_l, ao_lat, ao_lon)
    r_w, b_w = geo.inverse(lat_l, lon_l, lat_w, lon_w)
    heading = np.mod(b_g + 2.0 * rng.standard_normal(n), 360.0)
    semi_major = 150.0 + 0.2 * r_w
    replay = pd.DataFrame({
        **ids, "segment_id": np.arange(n, dtype=np.int32), "start_surfacing_id": np.arange(n, dtype=np.int32),
        "end_surfacing_id": np.arange(1, n + 1, dtype=np.int32), "start_time_utc": _utc(start_t),
        "end_time_utc": _utc(end_t), "start_lat_deg": lat_l, "start_lon_deg": lon_l, "wpt_lat_deg": lat_w,
        "wpt_lon_deg": lon_w, "end_lat_deg": end_lat, "end_lon_deg": end_lon, "water_vx_mps": cur_e,
        "water_vy_mps": cur_n, "max_depth_m": np.full(n, MAX_DEPTH_M), "pitch_dive_deg": np.full(n, -PITCH_DEG),
        "pitch_climb_deg": np.full(n, PITCH_DEG), "heading_deg": heading, "speed_mps": np.full(n, SPEED_MPS),
        "duration_s": duration, "range_wpt_m": r_w, "water_v_source": "postfix",
        "realised_water_vx_mps": cur_e, "realised_water_vy_mps": cur_n, "current_correction_source": "binary",
        "avg_speed_mps": np.full(n, SPEED_MPS), "avg_speed_source": "binary", "is_dive": np.ones(n, bool),
        "dive_source": "depth", "underwater_s": duration, "end_dr_lat_deg": end_lat, "end_dr_lon_deg": end_lon,
        "dr_error_m": np.zeros(n), "surface_reason": "waypoint", "onboard_speed_mps": np.full(n, SPEED_MPS),
        "aim_glider_lat_deg": ag_lat, "aim_glider_lon_deg": ag_lon, "aim_ocean_lat_deg": ao_lat,
        "aim_ocean_lon_deg": ao_lon, "range_glider_m": r_g, "bearing_glider_deg": b_g, "range_ocean_m": r_o,
        "bearing_ocean_deg": b_o, "bearing_wpt_deg": b_w, "pred_glider_lat_deg": pg_lat,
        "pred_glider_lon_deg": pg_lon, "pred_ocean_lat_deg": po_lat, "pred_ocean_lon_deg": po_lon,
        "pred_glider_miss_m": geo.inverse(pg_lat, pg_lon, lat_w, lon_w)[0],
        "ocean_miss_m": geo.inverse(po_lat, po_lon, lat_w, lon_w)[0],
        "ocean_iterations": rng.integers(3, 9, n).astype(np.int32), "flight_time_ocean_s": r_o / SPEED_MPS,
        "actual_error_m": geo.inverse(end_lat, end_lon, lat_w, lon_w)[0],
        "heading_offset_deg": geo.wrap180(b_g - heading), "speed_used_mps": np.full(n, SPEED_MPS),
        "pitch_used_deg": np.full(n, PITCH_DEG), "max_depth_used_m": np.full(n, MAX_DEPTH_M),
        "current_correction": np.ones(n, bool), "ukf_semi_major_m": semi_major,
        "ukf_semi_minor_m": 0.08 * semi_major, "ukf_orientation_deg": np.mod(b_o + 16.7, 180.0),
        "ukf_area_m2": np.pi * semi_major * 0.08 * semi_major, "ukf_vertical_m": np.full(n, 6.09),
        "heading_residual_rms_deg": np.full(n, 0.01), "heading_residual_max_deg": np.full(n, 0.05),
        "heading_residual_n": np.full(n, 100, np.int32), "ukf_bearing_error_deg": np.degrees(np.arctan2(semi_major, r_o)),
        "dr_ukf_semi_major_m": semi_major, "dr_ukf_semi_minor_m": 0.08 * semi_major,
        "dr_ukf_orientation_deg": np.mod(b_o + 90.0, 180.0), "dr_error_mahalanobis": np.zeros(n),
        "dr_error_in_3sigma": np.ones(n, bool),
        "ocean_source": "synthetic-coastal", "ocean_synthetic": np.ones(n, bool), "flags": "",
    })

    # tracks: samples every step_s from L to the predicted surfacing, vectorised over all samples
    k = np.floor(duration / step_s).astype(np.int64) + 1
    seg = np.repeat(np.arange(n), k)
    elapsed = (np.arange(k.sum()) - np.repeat(np.cumsum(k) - k, k)) * step_s
    frac = elapsed / duration[seg]
    r_p, b_p = geo.inverse(lat_l, lon_l, po_lat, po_lon)
    s_lat, s_lon = geo.forward(lat_l[seg], lon_l[seg], b_p[seg], frac * r_p[seg])
    depth = sawtooth_depth_m(elapsed, MAX_DEPTH_M, PITCH_DEG, SPEED_MPS)
    shear = 1.0 - 0.4 * depth / MAX_DEPTH_M
    tracks = pd.DataFrame({
        "deployment": deployment, "mission": mission, "segment_id": seg.astype(np.int32),
        "time_utc": _utc(start_t[seg] + (elapsed * 1e9).astype(np.int64).astype("timedelta64[ns]")),
        "lat_deg": s_lat, "lon_deg": s_lon, "depth_m": depth,
        "u_east_mps": cur_e[seg] * shear, "v_north_mps": cur_n[seg] * shear,
    })

    m = n + 1
    s_lat_all, s_lon_all = np.r_[lat_l, lat_end], np.r_[lon_l, lon_end]
    wl, wo = np.r_[lat_w, np.nan], np.r_[lon_w, np.nan]
    surf = pd.DataFrame({
        **ids, "surfacing_id": np.arange(m, dtype=np.int32), "time_utc": _utc(first_fix),
        "gps_lat_deg": s_lat_all, "gps_lon_deg": s_lon_all, "last_fix_time_utc": _utc(first_fix + stay),
        "last_fix_lat_deg": s_lat_all, "last_fix_lon_deg": s_lon_all, "n_fixes": np.full(m, 4, np.int32),
        "dr_lat_deg": np.full(m, np.nan), "dr_lon_deg": np.full(m, np.nan), "wpt_lat_deg": wl,
        "wpt_lon_deg": wo, "wpt_range_m": np.r_[r_w, np.nan], "wpt_bearing_deg": np.r_[b_w, np.nan],
        "water_vx_mps": np.r_[cur_e, np.nan], "water_vy_mps": np.r_[cur_n, np.nan],
        "water_v_source": np.r_[["postfix"] * n, ["none"]], "first_fix_water_vx_mps": np.r_[np.nan, cur_e],
        "first_fix_water_vy_mps": np.r_[np.nan, cur_n], "current_correction": np.ones(m, bool),
        "current_correction_source": "binary", "avg_speed_mps": np.full(m, SPEED_MPS), "avg_speed_source": "binary",
        "surface_reason": np.r_[["unknown"], ["waypoint"] * n], "surface_reason_source": np.r_[["none"], ["dialog"] * n],
        "dr_error_m": np.full(m, np.nan), "because": "",
        "source_kind": "dockserver", "source_file": "synthetic.log",
    })
    return replay, tracks, surf


def synthetic_aims(replay: pd.DataFrame) -> pd.DataFrame:
    """AIMS rows of every registered aiming method for synthetic ``replay`` rows: ``glider`` and
    ``ocean`` at their REPLAY aims, the k-th other method at W minus (1 - k/10) of the drift
    W - A_glider, each realised miss its aim's distance from A_glider (the synthetic current is
    the glider's estimate)."""
    from pipeline.aiming import methods

    la, lo = replay["start_lat_deg"].to_numpy(float), replay["start_lon_deg"].to_numpy(float)
    wa, wo = replay["wpt_lat_deg"].to_numpy(float), replay["wpt_lon_deg"].to_numpy(float)
    ga, go = replay["aim_glider_lat_deg"].to_numpy(float), replay["aim_glider_lon_deg"].to_numpy(float)
    de, dn = geo.enu(wa, wo, ga, go)
    frames = []
    for k, m in enumerate(methods()):
        if m.name in ("glider", "ocean"):
            lat, lon = replay[f"aim_{m.name}_lat_deg"].to_numpy(float), replay[f"aim_{m.name}_lon_deg"].to_numpy(float)
        else:
            lat, lon = geo.offset(wa, wo, (1.0 - k / 10.0) * de, (1.0 - k / 10.0) * dn)
        rng, brg = geo.inverse(la, lo, lat, lon)
        nan = np.full(len(replay), np.nan)
        frames.append(pd.DataFrame({
            **{c: replay[c].to_numpy() for c in ("deployment", "glider", "mission", "segment_id")},
            "method": m.name, "status": "ok", "aim_lat_deg": lat, "aim_lon_deg": lon, "range_m": rng, "bearing_deg": brg,
            "flight_time_s": rng / SPEED_MPS, "speed_mps": SPEED_MPS, "forecast_vx_mps": replay["water_vx_mps"],
            "forecast_vy_mps": replay["water_vy_mps"], "pred_lat_deg": nan, "pred_lon_deg": nan,
            "flights": np.zeros(len(replay), np.int32), "realised_lat_deg": nan, "realised_lon_deg": nan,
            "realised_miss_m": geo.inverse(lat, lon, ga, go)[0]}))
    return pd.concat(frames, ignore_index=True)[AIMS.names]


def write_synthetic(deployment_dir: Path, n_segments: int = 12, *, aims: bool = False, **kwargs) -> str:
    """Write a synthetic mission's replay outputs under ``deployment_dir`` (with its AIMS rows
    of every registered method when ``aims``); returns the mission id."""
    replay, tracks, surf = synthetic_mission(n_segments, deployment=Path(deployment_dir).name, **kwargs)
    mission = str(replay["mission"].iloc[0])
    layout = DeploymentLayout(deployment_dir)
    write_table(replay, layout.replay(mission), REPLAY.schema)
    if aims:
        write_table(synthetic_aims(replay), layout.aims(mission), AIMS.schema)
    write_table(tracks, layout.tracks(mission), TRACKS.schema)
    write_table(surf, layout.table(SURFACINGS), SURFACINGS.schema)
    return mission

"""The replay stage: both aiming algorithms on every segment of a mission.

Reads ``DIR/<dep>/segments/<mission>.parquet`` (ingest) and the mission's ocean source
(``pipeline.ocean.open_fetched``, or the reader passed in), writes
``DIR/<dep>/replay/<mission>.parquet`` (schema REPLAY, one row per segment, never dropped:
problems are ``flags``) and ``DIR/<dep>/tracks/<mission>.parquet`` (schema TRACKS, the
flight towards A_ocean every ``TRACK_EVERY_S`` seconds).
"""

from __future__ import annotations

from collections.abc import Collection
from pathlib import Path

import numpy as np
import pandas as pd

from pipeline import geo
from pipeline.config import ReplayParams
from pipeline.errors import ReplayError
from pipeline.io import read_table, write_table
from pipeline.layout import DeploymentLayout
from pipeline.log import get_logger
from pipeline.ocean.base import OceanReader
from pipeline.aiming import AimContext
from pipeline.glider.flight import fly
from pipeline.glider.onboard import flight_time_s
from pipeline.glider.steering import segment_residuals
from pipeline.replay.checks import dr_check, ukf_ellipses
from pipeline.replay.ukf import node_store
from pipeline.replay.methods import aim_all, aims_table
from pipeline.schema import AIMS, FORECASTS, REPLAY, SEGMENTS, SETTINGS, STEERING, TRACKS, empty_frame

log = get_logger(__name__)

#: spacing of the samples kept in the TRACKS table (s)
TRACK_EVERY_S = 60.0

#: flags that say what the archive lacks rather than what went wrong with an aim
INFO_FLAGS = ("no_c_heading",)
#: flags a replay row may carry (docs/statistics.md explains them)
FLAGS = ("not_a_dive", "no_c_heading", "no_waypoint", "no_start_fix", "no_end_fix", "wpt_out_of_reach", "no_solution",
         "aim_beyond_max_dive", "no_current_estimate",
         "no_onboard_solution", "not_converged", "outside_ocean", "pred_glider_outside_ocean")


def problem_flags(flags: pd.Series) -> pd.Series:
    """The flags of each row without the informational ones (:data:`INFO_FLAGS`): '' = clean."""
    return flags.fillna("").map(lambda f: ";".join(x for x in f.split(";") if x and x not in INFO_FLAGS))


def mission_file_correction(deployment_dir: Path) -> bool | None:
    """The mission files' ``u_use_current_correction`` (settings.parquet; when files disagree, on
    unless every value is 0); None when they do not set it."""
    path = DeploymentLayout(deployment_dir).table(SETTINGS)
    if not path.exists():
        return None
    settings = read_table(path)
    values = settings.loc[settings["name"] == "u_use_current_correction", "value"].dropna()
    if values.empty:
        return None
    if values.nunique() > 1:
        log.warning("%s: u_use_current_correction differs between mission files (%s); using on unless all are 0",
                    path, sorted(values.unique()))
    return bool((values != 0).any())


def resolve_correction(seg: pd.DataFrame, params: ReplayParams, mission_files: bool | None
                       ) -> tuple[np.ndarray, np.ndarray]:
    """Per segment, the u_use_current_correction the on-board aim used and where it came from:
    ``[replay] current_correction`` when set (``config``), else what the glider logged
    (``binary`` / ``dialog``), else the mission files (``mission_file``), else on (``default``)."""
    n = len(seg)
    if params.current_correction is not None:
        return np.full(n, bool(params.current_correction)), np.full(n, "config", dtype=object)
    logged = seg["current_correction"].astype("boolean")
    value = logged.fillna(True if mission_files is None else mission_files).to_numpy(bool)
    source = np.where(logged.notna().to_numpy(), seg["current_correction_source"].to_numpy(object),
                      "default" if mission_files is None else "mission_file").astype(object)
    return value, source


def onboard_speed(seg: pd.DataFrame, params: ReplayParams) -> np.ndarray:
    """Per segment, the speed U the on-board aim divides by (m/s): the glider's own
    ``avg_speed_mps`` (``onboard_speed = "firmware"``) where known, else ``speed_mps``."""
    if params.onboard_speed == "constant":
        return np.full(len(seg), params.speed_mps)
    own = seg["avg_speed_mps"].to_numpy(float)
    return np.where(np.isfinite(own) & (own > 0), own, params.speed_mps)


def _optional(path: Path) -> pd.DataFrame | None:
    """A table the replay can do without (STEERING, FORECASTS): None when it was not written."""
    return read_table(path) if path.is_file() else None


def _ocean_for(deployment_dir: Path, mission: str, ocean: OceanReader | None) -> OceanReader:
    if ocean is not None:
        return ocean
    try:
        from pipeline.ocean import open_fetched
    except ImportError as exc:
        raise ReplayError(f"{deployment_dir}: no ocean reader given and pipeline.ocean.open_fetched is not "
                          "available; pass ocean= or run the fetch stage") from exc
    return open_fetched(Path(deployment_dir), mission)


def _flight_settings(seg: pd.DataFrame, params: ReplayParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-segment speed U (m/s), pitch (deg) and yo depth (m) the replay uses."""
    n = len(seg)
    speed = np.full(n, params.speed_mps)
    if params.use_measured_speed:
        measured = seg["speed_mps"].to_numpy(float)
        speed = np.where(np.isfinite(measured) & (measured > 0), measured, speed)
    pitch = np.full(n, params.pitch_deg)
    if params.use_measured_pitch:
        both = np.abs(seg[["pitch_dive_deg", "pitch_climb_deg"]].to_numpy(float)).reshape(n, 2)
        count = np.isfinite(both).sum(axis=1)
        measured = np.where(count > 0, np.nansum(both, axis=1) / np.maximum(count, 1), np.nan)
        pitch = np.where(np.isfinite(measured) & (measured > 0) & (measured < 90), measured, pitch)
    depth = np.full(n, params.default_max_depth_m)
    if params.use_measured_depth:
        measured = seg["max_depth_m"].to_numpy(float)
        depth = np.where(np.isfinite(measured) & (measured > 0), measured, depth)
    return speed, pitch, depth


def _flags(columns: dict[str, np.ndarray]) -> np.ndarray:
    """';'-joined flag names per row from boolean columns keyed by flag name."""
    n = len(next(iter(columns.values())))
    out = np.full(n, "", dtype=object)
    for name in FLAGS:
        hit = columns[name]
        out[hit] = np.where(out[hit] == "", name, out[hit] + ";" + name)
    return out


def _aimable(seg: pd.DataFrame, speed_mps: np.ndarray, params: ReplayParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per segment: L known (with its time), W known, W within ``max_dive_s`` at ``speed_mps``."""
    t0 = seg["start_time_utc"].to_numpy("datetime64[ns]")
    have_l = np.isfinite(seg["start_lat_deg"].to_numpy(float)) & np.isfinite(seg["start_lon_deg"].to_numpy(float))
    have_w = np.isfinite(seg["wpt_lat_deg"].to_numpy(float)) & np.isfinite(seg["wpt_lon_deg"].to_numpy(float))
    reach = np.abs(seg["range_wpt_m"].to_numpy(float)) <= params.reach_m(speed_mps)
    return have_l & ~np.isnat(t0), have_w, reach


def replay_segments(seg: pd.DataFrame, ocean: OceanReader | None, params: ReplayParams,
                    mission_files: bool | None = None, steering: pd.DataFrame | None = None,
                    forecasts: pd.DataFrame | None = None) -> tuple[pd.DataFrame, pd.DataFrame, pd.DataFrame]:
    """Replay the segments of one mission with every registered aiming method.

    Parameters
    ----------
    seg : pandas.DataFrame
        Rows of schema SEGMENTS.
    ocean : OceanReader or None
        Currents for A_ocean and the predictions (None only when no segment can be aimed).
    params : ReplayParams
    mission_files : bool or None
        The mission files' u_use_current_correction (:func:`mission_file_correction`), for the
        segments whose own switch was not logged.
    steering : pandas.DataFrame or None
        The mission's STEERING rows (underwater c_heading records), for the heading residuals.
    forecasts : pandas.DataFrame or None
        The mission's FORECASTS rows (tidal, fleet), from the forecast stage.

    Returns
    -------
    (replay, tracks, aims) : tuple of pandas.DataFrame
        Rows of schemas REPLAY, TRACKS and AIMS.
    """
    n = len(seg)
    speed, pitch, depth = _flight_settings(seg, params)
    la, lo = seg["start_lat_deg"].to_numpy(float), seg["start_lon_deg"].to_numpy(float)
    wa, wo = seg["wpt_lat_deg"].to_numpy(float), seg["wpt_lon_deg"].to_numpy(float)
    fa, fo = seg["end_lat_deg"].to_numpy(float), seg["end_lon_deg"].to_numpy(float)
    vx, vy = seg["water_vx_mps"].to_numpy(float), seg["water_vy_mps"].to_numpy(float)
    t0 = seg["start_time_utc"].to_numpy("datetime64[ns]")
    have_l, have_w, reach = _aimable(seg, speed, params)
    have_f = np.isfinite(fa) & np.isfinite(fo)
    use = have_l & have_w & reach
    correction, correction_src = resolve_correction(seg, params, mission_files)
    u_onboard = onboard_speed(seg, params)
    ctx = AimContext(seg.reset_index(drop=True), use, params, ocean,
                     forecasts if forecasts is not None else empty_frame(FORECASTS), u_onboard, correction, speed,
                     pitch, depth)
    aims = aim_all(ctx)
    gl, oc = aims["glider"], aims["ocean"]
    nan = np.full(n, np.nan)
    r_g, b_g, r_o, b_o, b_w = nan.copy(), nan.copy(), nan.copy(), nan.copy(), nan.copy()
    r_g[use], b_g[use] = geo.inverse(la[use], lo[use], gl.lat_deg[use], gl.lon_deg[use])
    r_o[use], b_o[use] = geo.inverse(la[use], lo[use], oc.lat_deg[use], oc.lon_deg[use])
    b_w[use] = geo.inverse(la[use], lo[use], wa[use], wo[use])[1]
    actual, ocean_miss = nan.copy(), nan.copy()
    both = have_w & have_f
    actual[both] = geo.inverse(fa[both], fo[both], wa[both], wo[both])[0]
    flown = use & np.isfinite(oc.pred_lat_deg)
    ocean_miss[flown] = geo.inverse(oc.pred_lat_deg[flown], oc.pred_lon_deg[flown], wa[flown], wo[flown])[0]

    # predicted surfacing towards A_glider, and the A_ocean track, in one flight
    fg = np.nonzero(use & np.isfinite(gl.lat_deg))[0]
    fo_idx = np.nonzero(use & np.isfinite(oc.lat_deg))[0]
    both_idx = np.concatenate([fg, fo_idx])
    pg_lat, pg_lon, pg_miss = nan.copy(), nan.copy(), nan.copy()
    pg_outside, inside = np.zeros(n, dtype=bool), np.ones(n, dtype=bool)
    tracks = empty_frame(TRACKS)
    if both_idx.size:
        dur = np.concatenate([flight_time_s(r_g[fg], params, depth[fg], pitch[fg], speed[fg]), oc.flight_time_s[fo_idx]])
        flight = fly(la[both_idx], lo[both_idx], np.concatenate([b_g[fg], b_o[fo_idx]]), dur, t0[both_idx], ocean,
                     speed_mps=speed[both_idx], pitch_deg=pitch[both_idx], max_depth_m=depth[both_idx],
                     time_step_s=params.time_step_s, track=True)
        m = fg.size
        pg_lat[fg], pg_lon[fg] = flight.end_lat_deg[:m], flight.end_lon_deg[:m]
        pg_miss[fg] = geo.inverse(pg_lat[fg], pg_lon[fg], wa[fg], wo[fg])[0]
        pg_outside[fg] = ~flight.inside[:m]
        inside[fo_idx] = flight.inside[m:]
        if fo_idx.size:
            tracks = _tracks(seg.iloc[fo_idx], flight, m, params.time_step_s)

    steer = segment_residuals(steering if steering is not None else empty_frame(STEERING), seg["segment_id"].to_numpy())
    dive = seg["is_dive"].to_numpy(bool)
    ukf = ukf_ellipses(r_o, b_o, depth, pitch, speed, params, prefix="ukf")
    extra = {
        "aim_glider_lat_deg": gl.lat_deg, "aim_glider_lon_deg": gl.lon_deg,
        "aim_ocean_lat_deg": oc.lat_deg, "aim_ocean_lon_deg": oc.lon_deg,
        "range_glider_m": r_g, "bearing_glider_deg": b_g, "range_ocean_m": r_o, "bearing_ocean_deg": b_o,
        "bearing_wpt_deg": b_w,
        "pred_glider_lat_deg": pg_lat, "pred_glider_lon_deg": pg_lon,
        "pred_ocean_lat_deg": np.where(use, oc.pred_lat_deg, np.nan), "pred_ocean_lon_deg": np.where(use, oc.pred_lon_deg, np.nan),
        "pred_glider_miss_m": pg_miss, "ocean_miss_m": ocean_miss,
        "ocean_iterations": oc.flights.astype(np.int32), "flight_time_ocean_s": oc.flight_time_s,
        "actual_error_m": actual,
        **steer,
        "heading_offset_deg": geo.wrap180(b_g - steer.pop("start_c_heading_deg")),
        "speed_used_mps": speed, "pitch_used_deg": pitch, "max_depth_used_m": depth,
        "current_correction": correction, "current_correction_source": correction_src,
        "onboard_speed_mps": u_onboard,
        **ukf, "ukf_bearing_error_deg": np.degrees(np.arctan2(ukf["ukf_semi_major_m"], r_o)),
        **dr_check(seg, u_onboard, speed, depth, pitch, params),
        "ocean_source": np.full(n, "" if ocean is None else str(getattr(ocean, "name", type(ocean).__name__)),
                                dtype=object),
        "ocean_synthetic": np.full(n, bool(getattr(ocean, "synthetic", False))),
        "flags": _flags({
            "not_a_dive": ~dive, "no_c_heading": dive & (steer["heading_residual_n"] == 0),
            "no_waypoint": ~have_w, "no_start_fix": ~have_l, "no_end_fix": ~have_f,
            "wpt_out_of_reach": have_l & have_w & ~reach,
            "no_current_estimate": correction & ~(np.isfinite(vx) & np.isfinite(vy)),
            "no_onboard_solution": use & ~np.isfinite(gl.lat_deg),
            "no_solution": use & (oc.status == "no_solution"),
            "aim_beyond_max_dive": use & (oc.status == "aim_beyond_max_dive"),
            "not_converged": use & (oc.status == "not_converged"), "outside_ocean": use & ~inside,
            "pred_glider_outside_ocean": pg_outside,
        }) if n else np.zeros(0, dtype=object),
    }
    # joined in one step (inserted one by one, each insert copied the column index); the
    # segments' own current_correction(_source) are replaced by the resolved ones
    kept = [name for name in SEGMENTS.names if name not in extra]
    out = pd.concat([seg[kept].reset_index(drop=True), pd.DataFrame(extra)], axis=1)
    return out[REPLAY.names], tracks, aims_table(ctx, aims)


def _tracks(seg: pd.DataFrame, flight, m: int, time_step_s: float) -> pd.DataFrame:
    """TRACKS rows of the A_ocean flights (rows m: of ``flight``), every TRACK_EVERY_S and the end."""
    every = max(int(round(TRACK_EVERY_S / time_step_s)), 1)
    t = flight.time_utc[m:]
    valid = ~np.isnat(t)
    last = valid.sum(axis=1) - 1
    keep = valid & ((np.arange(t.shape[1])[None, :] % every == 0) | (np.arange(t.shape[1])[None, :] == last[:, None]))
    rows, cols = np.nonzero(keep)
    return pd.DataFrame({
        "deployment": seg["deployment"].to_numpy(object)[rows], "mission": seg["mission"].to_numpy(object)[rows],
        "segment_id": seg["segment_id"].to_numpy(np.int32)[rows], "time_utc": pd.to_datetime(t[rows, cols], utc=True),
        "lat_deg": flight.lat_deg[m:][rows, cols], "lon_deg": flight.lon_deg[m:][rows, cols],
        "depth_m": flight.depth_m[m:][rows, cols], "u_east_mps": flight.u_east_mps[m:][rows, cols],
        "v_north_mps": flight.v_north_mps[m:][rows, cols],
    })


def replay(deployment_dir: Path, params: ReplayParams = ReplayParams(), missions: Collection[str] | None = None,
           ocean: OceanReader | None = None, ukf_cache: Path | None = None) -> list[Path]:
    """Replay every (or the given) mission of a deployment.

    Parameters
    ----------
    deployment_dir : Path
        ``DIR/<deployment>`` as written by ingest.
    params : ReplayParams
    missions : collection of str, optional
        Mission ids; default all with a segments partition.
    ocean : OceanReader, optional
        Currents; default ``pipeline.ocean.open_fetched(deployment_dir, mission)``.
    ukf_cache : Path, optional
        Folder of the UKF depth nodes shared with other missions, deployments and processes
        (:mod:`pipeline.replay.ukf.store`; the run's ``<output>/_cache/ukf``); default: this
        process's memory only. The numbers are the same either way.

    Returns
    -------
    list of Path
        The ``replay/<mission>.parquet`` and ``tracks/<mission>.parquet`` files written.
    """
    deployment_dir = Path(deployment_dir)
    layout = DeploymentLayout(deployment_dir)
    wanted = layout.select_missions(SEGMENTS, missions, error=ReplayError,
                                    hint="run the ingest stage first (python -m pipeline ingest ...)")
    mission_files = mission_file_correction(deployment_dir)
    with node_store(ukf_cache):
        return [p for mission in wanted for p in _replay_mission(layout, mission, params, ocean, mission_files)]


def _replay_mission(layout: DeploymentLayout, mission: str, params: ReplayParams, ocean: OceanReader | None,
                    mission_files: bool | None) -> list[Path]:
    """Replay one mission; returns the files written."""
    deployment_dir = layout.root
    seg = read_table(layout.part(SEGMENTS, mission))
    missing = [c for c in SEGMENTS.names if c not in seg.columns]
    if missing:
        raise ReplayError(f"{layout.part(SEGMENTS, mission)}: missing columns {missing}; re-run the ingest stage")
    seg = seg.sort_values("segment_id")
    steering, forecasts = (_optional(p) for p in (layout.part(STEERING, mission), layout.forecasts(mission)))
    have_l, have_w, reach = _aimable(seg, _flight_settings(seg, params)[0], params)
    if not (have_l & have_w & reach).any():  # nothing to aim at: rows (all flagged), no ocean needed
        rows, tracks, aims = replay_segments(seg, None, params, mission_files, steering, forecasts)
    else:
        reader = _ocean_for(deployment_dir, mission, ocean)
        try:
            rows, tracks, aims = replay_segments(seg, reader, params, mission_files, steering, forecasts)
        finally:
            if ocean is None and hasattr(reader, "close"):
                reader.close()
    written = [write_table(rows, layout.replay(mission), REPLAY.schema),
               write_table(tracks, layout.tracks(mission), TRACKS.schema),
               write_table(aims, layout.aims(mission), AIMS.schema)]
    log.info("replay %s: %d segments, %d flagged", mission, len(rows), int((problem_flags(rows["flags"]) != "").sum()))
    return written

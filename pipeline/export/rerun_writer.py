"""One Rerun recording (``.rrd``, rerun-sdk 0.41) per mission, blueprint embedded.

Entity paths are documented in ``docs/entities.md``. Timelines: ``time`` (UTC timestamps,
always datetime64[ns]: bare int64 nanoseconds would silently become null time) and ``segment``
(sequence = segment_id; surfacing_id for GPS fixes). The wall-clock ``log_time`` timeline is
switched off so a recording depends on its data only. Dense series (track samples, per-segment
statistics, fixes) go through ``send_columns`` in chunks of segments; ``rr.log`` only writes the
sparse per-segment events. The stream writes to a temporary file that is renamed into place
after ``disconnect()`` wrote the footer.
"""

from __future__ import annotations

import uuid
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from pipeline.export.frames import MissionGeometry, MissionInputs, Written, provenance
from pipeline.io import atomic_path
from pipeline.schema import utc_ns

#: initial web-map zoom level (~19 m per pixel at 33 deg N: a 2 km leg spans ~100 pixels)
MAP_ZOOM = 13.0
#: segments per send_columns batch of track samples (bounds the memory of one batch)
CHUNK_SEGMENTS = 64

COLORS = {  # RGBA
    "gps": (255, 255, 255, 255), "waypoint": (250, 204, 21, 255), "leg": (148, 163, 184, 255),
    "aim_glider": (249, 115, 22, 255), "aim_ocean": (59, 130, 246, 255),
    "pred_glider": (251, 146, 60, 160), "pred_ocean": (96, 165, 250, 160),
    "surfacing": (34, 197, 94, 255), "ukf": (239, 68, 68, 255), "path": (30, 64, 175, 255),
    "current": (20, 184, 166, 255),
}


def blueprint(mission: str) -> rrb.Blueprint:
    """Map view, 3D ENU view and time series of one mission, on the ``time`` timeline.

    The time cursor follows the latest data, so a recording opens on the whole mission (the
    per-segment entities accumulate); scrub back to replay it dive by dive.
    """
    root = f"/mission/{mission}"
    whole = rrb.TimeAxis(view_range=rr.TimeRange(start=rrb.TimeRangeBoundary.infinite(),
                                                 end=rrb.TimeRangeBoundary.infinite()))
    return rrb.Blueprint(
        rrb.Vertical(
            rrb.Horizontal(
                rrb.MapView(origin=root, name="Map: fixes, aims, predictions, legs, UKF 3-sigma", zoom=MAP_ZOOM),
                rrb.Spatial3DView(origin=root, name="3D ENU (m): sawtooth, currents, UKF ellipsoids"),
            ),
            rrb.Horizontal(
                rrb.TimeSeriesView(origin=f"{root}/series/track", contents="$origin/depth_m",
                                   name="Depth along the path (m)", axis_x=whole),
                rrb.TimeSeriesView(origin=f"{root}/series/track", name="Model current along the path (m/s)",
                                   contents=["$origin/current_east_mps", "$origin/current_north_mps"], axis_x=whole),
                rrb.TimeSeriesView(origin=f"{root}/series/aim", name="Per segment: aim differences, misses (m)",
                                   contents=["+ $origin/**", "- $origin/bearing_difference_deg"], axis_x=whole),
                rrb.TimeSeriesView(origin=f"{root}/series/aim", contents="$origin/bearing_difference_deg",
                                   name="Per segment: bearing A_ocean - A_glider (deg)", axis_x=whole),
            ),
            row_shares=[3, 2],
        ),
        rrb.TimePanel(timeline="time", play_state="following"),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
    )


def _latlon(*cols) -> np.ndarray:
    return np.stack([np.asarray(c, float) for c in cols], axis=-1)


def _indexes(times: np.ndarray, seq: np.ndarray) -> list[rr.TimeColumn]:
    return [rr.TimeColumn("time", timestamp=times.astype("datetime64[ns]")),
            rr.TimeColumn("segment", sequence=np.asarray(seq, np.int64))]


def _scalars(rec: rr.RecordingStream, path: str, times, seq, values) -> int:
    rec.send_columns(path, indexes=_indexes(times, seq), columns=rr.Scalars.columns(scalars=np.asarray(values, float)))
    return len(values)


def _log_static(rec: rr.RecordingStream, inp: MissionInputs, root: str) -> int:
    prov = provenance(inp)
    rec.log(root, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    rec.log(f"{root}/provenance", rr.TextDocument("\n".join(f"- **{k}**: {v}" for k, v in prov.items()),
                                                  media_type=rr.MediaType.MARKDOWN), static=True)
    wpts = np.unique(_latlon(inp.replay["wpt_lat_deg"], inp.replay["wpt_lon_deg"]), axis=0)
    wpts = wpts[np.isfinite(wpts).all(axis=1)]
    rec.log(f"{root}/waypoints", rr.GeoPoints(lat_lon=wpts, radii=rr.Radius.ui_points(6.0),
                                              colors=COLORS["waypoint"]), static=True)
    return 3


def _log_fixes(rec: rr.RecordingStream, inp: MissionInputs, root: str) -> int:
    s = inp.surfacings
    if not len(s):
        return 0
    rec.send_columns(f"{root}/gps", indexes=_indexes(utc_ns(s["time_utc"]), s["surfacing_id"]),
                     columns=rr.GeoPoints.columns(positions=_latlon(s["gps_lat_deg"], s["gps_lon_deg"])))
    return len(s)


def _log_segment_series(rec: rr.RecordingStream, inp: MissionInputs, g: MissionGeometry, root: str) -> int:
    r = inp.replay
    t, seq = utc_ns(r["start_time_utc"]), r["segment_id"].to_numpy()
    series = {
        "aim/separation_m": g.aim_separation_m, "aim/range_difference_m": g.aim_range_difference_m,
        "aim/bearing_difference_deg": g.aim_bearing_difference_deg,
        "aim/actual_error_m": r["actual_error_m"], "aim/pred_glider_miss_m": r["pred_glider_miss_m"],
        "aim/ocean_miss_m": r["ocean_miss_m"], "aim/ukf_semi_major_m": r["ukf_semi_major_m"],
    }
    return sum(_scalars(rec, f"{root}/series/{k}", t, seq, v) for k, v in series.items()) if len(r) else 0


def _log_track_chunk(rec: rr.RecordingStream, inp: MissionInputs, g: MissionGeometry, root: str,
                     lo: int, hi: int) -> int:
    trk = inp.tracks.iloc[lo:hi]
    if not len(trk):
        return 0
    t, seq = utc_ns(trk["time_utc"]), trk["segment_id"].to_numpy()
    rec.send_columns(f"{root}/enu/glider", indexes=_indexes(t, seq),
                     columns=rr.Points3D.columns(positions=g.track_enu_m[lo:hi]))
    n = len(trk)
    n += _scalars(rec, f"{root}/series/track/depth_m", t, seq, trk["depth_m"])
    n += _scalars(rec, f"{root}/series/track/current_east_mps", t, seq, trk["u_east_mps"])
    n += _scalars(rec, f"{root}/series/track/current_north_mps", t, seq, trk["v_north_mps"])
    return n


def _finite(*xs) -> bool:
    return bool(np.isfinite(np.asarray(xs, float)).all())


def _log_segment(rec: rr.RecordingStream, inp: MissionInputs, g: MissionGeometry, root: str, i: int,
                 times: tuple[np.ndarray, np.ndarray]) -> int:
    """The sparse events of replay row i: planned leg, aims, predictions, UKF, path, currents.
    ``times``: the replay's (start, end) times as datetime64[ns]."""
    r = inp.replay.iloc[i]
    seg = f"{root}/segment/{int(r.segment_id)}"
    rec.set_time("time", timestamp=times[0][i])
    rec.set_time("segment", sequence=int(r.segment_id))
    n = 0
    points = {
        "aim/glider": (r.aim_glider_lat_deg, r.aim_glider_lon_deg, "aim_glider"),
        "aim/ocean": (r.aim_ocean_lat_deg, r.aim_ocean_lon_deg, "aim_ocean"),
        "predicted/glider": (r.pred_glider_lat_deg, r.pred_glider_lon_deg, "pred_glider"),
        "predicted/ocean": (r.pred_ocean_lat_deg, r.pred_ocean_lon_deg, "pred_ocean"),
    }
    for name, (lat, lon, color) in points.items():
        if _finite(lat, lon):
            rec.log(f"{seg}/{name}", rr.GeoPoints(lat_lon=[[lat, lon]], radii=rr.Radius.ui_points(5.0),
                                                  colors=COLORS[color]))
            n += 1
    if _finite(r.start_lat_deg, r.start_lon_deg, r.wpt_lat_deg, r.wpt_lon_deg):
        rec.log(f"{seg}/leg", rr.GeoLineStrings(lat_lon=[[[r.start_lat_deg, r.start_lon_deg],
                                                           [r.wpt_lat_deg, r.wpt_lon_deg]]],
                                                radii=rr.Radius.ui_points(1.5), colors=COLORS["leg"]))
        n += 1
    if np.isfinite(g.ellipse_lat_deg[i]).all() and np.isfinite(g.ellipse_lon_deg[i]).all():
        rec.log(f"{seg}/ukf/ellipse", rr.GeoLineStrings(lat_lon=[_latlon(g.ellipse_lat_deg[i], g.ellipse_lon_deg[i])],
                                                        radii=rr.Radius.ui_points(1.5), colors=COLORS["ukf"]))
        rec.log(f"{seg}/enu/ukf", rr.Ellipsoids3D(
            centers=g.ellipsoid_center_enu_m[i:i + 1], half_sizes=g.ellipsoid_half_size_m[i:i + 1],
            quaternions=[rr.Quaternion(xyzw=g.ellipsoid_quat_xyzw[i])], colors=COLORS["ukf"],
            fill_mode=rr.components.FillMode.MajorWireframe))
        n += 2
    lo, hi = g.track_bounds[i], g.track_bounds[i + 1]
    if hi > lo:
        rec.log(f"{seg}/enu/path", rr.LineStrips3D([g.track_enu_m[lo:hi]], colors=COLORS["path"]))
        n += 1
    sel = g.arrow_index[(g.arrow_index >= lo) & (g.arrow_index < hi)]
    if sel.size:
        k = np.searchsorted(g.arrow_index, sel)
        rec.log(f"{seg}/enu/currents", rr.Arrows3D(origins=g.track_enu_m[sel], vectors=g.arrow_vector_m[k],
                                                   colors=COLORS["current"]))
        n += 1
    if _finite(r.end_lat_deg, r.end_lon_deg):
        rec.set_time("time", timestamp=times[1][i])
        rec.log(f"{seg}/surfacing", rr.GeoPoints(lat_lon=[[r.end_lat_deg, r.end_lon_deg]],
                                                 radii=rr.Radius.ui_points(6.0), colors=COLORS["surfacing"]))
        n += 1
    return n


def write_rrd(inp: MissionInputs, geom: MissionGeometry, path: Path) -> Written:
    """Write the mission's Rerun recording atomically to ``path``.

    Returns
    -------
    Written
        The final path and the number of rows (messages) logged.
    """
    root = f"mission/{inp.mission}"
    path = Path(path)
    with atomic_path(path) as tmp:
        rec = rr.RecordingStream("glider-replay", recording_id=str(uuid.uuid5(uuid.NAMESPACE_URL, str(path))))
        rec.set_log_time_enabled(False)
        rec.save(tmp, default_blueprint=blueprint(inp.mission))
        try:
            rec.send_recording_name(f"{inp.deployment} / {inp.mission}")
            times = utc_ns(inp.replay["start_time_utc"]), utc_ns(inp.replay["end_time_utc"])
            n = _log_static(rec, inp, root) + _log_fixes(rec, inp, root) + _log_segment_series(rec, inp, geom, root)
            for start in range(0, len(inp.replay), CHUNK_SEGMENTS):
                stop = min(start + CHUNK_SEGMENTS, len(inp.replay))
                n += _log_track_chunk(rec, inp, geom, root, geom.track_bounds[start], geom.track_bounds[stop])
                for i in range(start, stop):
                    n += _log_segment(rec, inp, geom, root, i, times)
        finally:
            rec.disconnect()
    return Written(path, n)

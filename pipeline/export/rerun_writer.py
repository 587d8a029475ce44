"""One Rerun recording (``.rrd``, rerun-sdk 0.41) per mission, blueprint embedded.

Entity paths are documented in ``docs/entities.md``. Timelines: ``time`` (UTC timestamps,
always datetime64[ns]: bare int64 nanoseconds would silently become null time) and ``segment``
(sequence = segment_id; surfacing_id for GPS fixes). The wall-clock ``log_time`` timeline is
switched off so a recording depends on its data only. Dense series (track samples, per-segment
statistics, fixes) and the per-segment kinds (each registered aiming method's aims
``aim/<method>``, predictions, legs, UKF ellipses, paths, currents: one entity each, one row per
segment; the methods' realised misses: one entity, a series per method) go through
``send_columns`` in chunks of segments, so the number of entities does not grow with the number
of segments (it grows by one per registered method with AIMS rows); the blueprint's
visible time ranges make the map and 3D views draw every segment up to the time cursor. The
stream writes to a temporary file that is renamed into place after ``disconnect()`` wrote the
footer.
"""

from __future__ import annotations

import uuid
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from pipeline import aiming
from pipeline.aiming import AimingMethod
from pipeline.aiming.points import color_name, rgb_hex, rgba
from pipeline.export.frames import MissionGeometry, MissionInputs, Written, provenance
from pipeline.io import atomic_path
from pipeline.schema import utc_ns

#: initial web-map zoom level (~19 m per pixel at 33 deg N: a 2 km leg spans ~100 pixels)
MAP_ZOOM = 13.0
#: segments per send_columns batch of track samples (bounds the memory of one batch)
CHUNK_SEGMENTS = 64

#: RGBA of what is not an aiming method (the methods' aims and predictions take their registered colours)
COLORS = {
    "gps": (255, 255, 255, 255), "waypoint": (250, 204, 21, 255), "leg": (148, 163, 184, 255),
    "surfacing": (236, 72, 153, 255), "ukf": (239, 68, 68, 255), "path": (30, 64, 175, 255),
    "current": (20, 184, 166, 255),
}
#: alpha of a predicted surfacing, drawn in the colour of the method it flew towards
PREDICTED_ALPHA = 160 / 255


#: what the map and 3D views draw at the time cursor: every row logged so far (the per-kind
#: entities hold one row per segment; without it only the latest segment would show)
SO_FAR = [rrb.VisibleTimeRange(timeline, start=rrb.TimeRangeBoundary.infinite(),
                               end=rrb.TimeRangeBoundary.cursor_relative()) for timeline in ("time", "segment")]


def blueprint(mission: str) -> rrb.Blueprint:
    """Map view, 3D ENU view and time series of one mission, on the ``time`` timeline.

    The time cursor follows the latest data, so a recording opens on the whole mission (the
    per-segment entities accumulate); scrub back to replay it dive by dive.
    """
    root = f"/mission/{mission}"
    whole = rrb.TimeAxis(view_range=rr.TimeRange(start=rrb.TimeRangeBoundary.infinite(),
                                                 end=rrb.TimeRangeBoundary.infinite()))
    map_view = rrb.MapView(origin=root, name="Map: fixes, aims, predictions, legs, UKF 3-sigma", zoom=MAP_ZOOM)
    map_view.properties["VisibleTimeRanges"] = rrb.VisibleTimeRanges(SO_FAR)  # no time_ranges= argument
    return rrb.Blueprint(
        rrb.Vertical(
            rrb.Horizontal(
                map_view,
                rrb.Spatial3DView(origin=root, name="3D ENU (m): sawtooth, currents, UKF ellipsoids",
                                  time_ranges=SO_FAR),
                rrb.TextDocumentView(origin=f"{root}/legend", name="Legend"),
                column_shares=[3, 3, 1],
            ),
            rrb.Horizontal(
                rrb.TimeSeriesView(origin=f"{root}/series/track", contents="$origin/z_m",
                                   name="z = -depth along the path (m): deeper is lower", axis_x=whole),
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
    if not len(r):
        return 0
    n = sum(_scalars(rec, f"{root}/series/{k}", t, seq, v) for k, v in series.items())
    if g.realised_miss_m:  # one entity, one series per method (SeriesLines names and colours them)
        names = list(g.realised_miss_m)
        rec.log(f"{root}/series/aim/realised_miss_m", rr.SeriesLines(
            names=[f"realised miss, {m} (m)" for m in names],
            colors=[rgba(aiming.get(m).color) for m in names]), static=True)
        rec.send_columns(f"{root}/series/aim/realised_miss_m", indexes=_indexes(t, seq),
                         columns=rr.Scalars.columns(scalars=np.stack([g.realised_miss_m[m] for m in names], axis=1)))
        n += len(r) + 1
    return n


def _log_track_chunk(rec: rr.RecordingStream, inp: MissionInputs, g: MissionGeometry, root: str,
                     lo: int, hi: int) -> int:
    trk = inp.tracks.iloc[lo:hi]
    if not len(trk):
        return 0
    t, seq = utc_ns(trk["time_utc"]), trk["segment_id"].to_numpy()
    rec.send_columns(f"{root}/enu/glider", indexes=_indexes(t, seq),
                     columns=rr.Points3D.columns(positions=g.track_enu_m[lo:hi]))
    n = len(trk)
    n += _scalars(rec, f"{root}/series/track/z_m", t, seq, -trk["depth_m"])  # plotted: deeper is lower
    n += _scalars(rec, f"{root}/series/track/current_east_mps", t, seq, trk["u_east_mps"])
    n += _scalars(rec, f"{root}/series/track/current_north_mps", t, seq, trk["v_north_mps"])
    return n


def _ok(*cols) -> np.ndarray:
    """Rows where every column is finite (NaN positions are left out, never drawn at 0, 0)."""
    return np.all([np.isfinite(np.asarray(c, float)) for c in cols], axis=0)


#: entity (under the mission's root) -> (archetype, style, legend text) of the per-segment kinds
#: that are not aims or predictions (:func:`kinds` adds those from the registry)
OTHER_KINDS = {
    "surfacing": (rr.GeoPoints, dict(radii=rr.Radius.ui_points(6.0), colors=COLORS["surfacing"]),
                  "actual surfacing (first GPS fix after the dive)"),
    "legs": (rr.GeoLineStrings, dict(radii=rr.Radius.ui_points(1.5), colors=COLORS["leg"]), "planned leg L -> W"),
    "ukf/ellipse": (rr.GeoLineStrings, dict(radii=rr.Radius.ui_points(1.5), colors=COLORS["ukf"]),
                    "UKF 3-sigma ellipse at the predicted surfacing (A_ocean)"),
    "enu/ukf": (rr.Ellipsoids3D, dict(colors=COLORS["ukf"], fill_mode=rr.components.FillMode.MajorWireframe),
                "UKF 3-sigma ellipsoid (3D)"),
    "enu/path": (rr.LineStrips3D, dict(colors=COLORS["path"]), "replayed sawtooth of the segment (3D)"),
    "enu/currents": (rr.Arrows3D, dict(colors=COLORS["current"]), "model current along the path (3D, 1000 s)"),
}
#: the replay's predicted surfacings (REPLAY ``pred_<method>_*``): the model flights towards these aims
PREDICTED = ("glider", "ocean")


def kinds(drawn: tuple[AimingMethod, ...]) -> dict[str, tuple]:
    """Every per-segment kind of a mission: ``aim/<method>`` for each method ``drawn`` (its
    registered colour and label), ``predicted/glider`` and ``predicted/ocean``, then
    :data:`OTHER_KINDS`."""
    out = {f"aim/{m.name}": (rr.GeoPoints, dict(radii=rr.Radius.ui_points(5.0), colors=rgba(m.color)),
                             f"A_{m.name}, the aim point of method {m.name} ({m.label})") for m in drawn}
    for name in PREDICTED:
        color = rgba(aiming.get(name).color, PREDICTED_ALPHA)
        out[f"predicted/{name}"] = (rr.GeoPoints, dict(radii=rr.Radius.ui_points(5.0), colors=color),
                                    f"predicted surfacing flying towards A_{name}")
    return out | OTHER_KINDS


def _log_styles(rec: rr.RecordingStream, root: str, drawn: tuple[AimingMethod, ...]) -> int:
    """Colours and sizes of every kind, once (static), and the legend that names them."""
    every = kinds(drawn)
    for entity, (archetype, style, _) in every.items():
        rec.log(f"{root}/{entity}", archetype.from_fields(**style), static=True)
    rows = [("gps", "first good GPS fix of each surfacing", COLORS["gps"]),
            ("waypoints", "goal waypoints W", COLORS["waypoint"])]
    rows += [(e, text, style["colors"]) for e, (_, style, text) in every.items()]
    text = "| colour | entity | what |\n|---|---|---|\n" + "\n".join(
        f"| {color_name(c)} ({rgb_hex(c)}) | `{e}` | {t} |" for e, t, c in rows)  # no colour in Rerun's markdown
    rec.log(f"{root}/legend", rr.TextDocument(text, media_type=rr.MediaType.MARKDOWN), static=True)
    return len(every) + 1


def _log_segments(rec: rr.RecordingStream, inp: MissionInputs, g: MissionGeometry, root: str, lo: int, hi: int,
                  times: tuple[np.ndarray, np.ndarray]) -> int:
    """Replay rows lo:hi, one ``send_columns`` per kind: each method's aims, predictions, legs,
    UKF ellipses and ellipsoids, paths, currents (at the dive start) and actual surfacings (at the
    surfacing). Each row is stamped on both timelines; the segment is the ``segment`` timeline."""
    r = inp.replay.iloc[lo:hi]
    seq = r["segment_id"].to_numpy()
    start, end = times[0][lo:hi], times[1][lo:hi]
    col = {c: r[c].to_numpy(float) for c in r.columns if c.endswith(("_lat_deg", "_lon_deg"))}

    def send(entity: str, ok: np.ndarray, columns, at: np.ndarray = start) -> int:
        if not ok.any():
            return 0
        rec.send_columns(f"{root}/{entity}", indexes=_indexes(at[ok], seq[ok]), columns=columns)
        return int(ok.sum())

    n = 0
    for method, lat, lon in g.aims:
        ok = _ok(lat[lo:hi], lon[lo:hi])
        n += send(f"aim/{method.name}", ok, rr.GeoPoints.columns(positions=_latlon(lat[lo:hi], lon[lo:hi])[ok]))
    for name in PREDICTED:
        lat, lon = col[f"pred_{name}_lat_deg"], col[f"pred_{name}_lon_deg"]
        ok = _ok(lat, lon)
        n += send(f"predicted/{name}", ok, rr.GeoPoints.columns(positions=_latlon(lat, lon)[ok]))
    ok = _ok(col["end_lat_deg"], col["end_lon_deg"])
    n += send("surfacing", ok, rr.GeoPoints.columns(positions=_latlon(col["end_lat_deg"], col["end_lon_deg"])[ok]),
              at=end)
    ok = _ok(col["start_lat_deg"], col["start_lon_deg"], col["wpt_lat_deg"], col["wpt_lon_deg"])
    legs = np.stack([_latlon(col["start_lat_deg"], col["start_lon_deg"]),
                     _latlon(col["wpt_lat_deg"], col["wpt_lon_deg"])], axis=1)
    n += send("legs", ok, rr.GeoLineStrings.columns(line_strings=list(legs[ok])))
    elat, elon = g.ellipse_lat_deg[lo:hi], g.ellipse_lon_deg[lo:hi]
    ok = np.isfinite(elat).all(axis=1) & np.isfinite(elon).all(axis=1)
    n += send("ukf/ellipse", ok, rr.GeoLineStrings.columns(
        line_strings=[_latlon(a, b) for a, b in zip(elat[ok], elon[ok])]))
    n += send("enu/ukf", ok, rr.Ellipsoids3D.columns(
        centers=g.ellipsoid_center_enu_m[lo:hi][ok], half_sizes=g.ellipsoid_half_size_m[lo:hi][ok],
        quaternions=[rr.Quaternion(xyzw=q) for q in g.ellipsoid_quat_xyzw[lo:hi][ok]]))
    bounds = g.track_bounds[lo:hi + 1]
    ok = bounds[1:] > bounds[:-1]
    n += send("enu/path", ok, rr.LineStrips3D.columns(
        strips=[g.track_enu_m[a:b] for a, b in zip(bounds[:-1][ok], bounds[1:][ok])]))
    sel = g.arrow_index[(g.arrow_index >= bounds[0]) & (g.arrow_index < bounds[-1])]
    per_row = np.diff(np.searchsorted(sel, bounds))
    ok = per_row > 0
    if ok.any():
        k = np.searchsorted(g.arrow_index, sel)
        n += send("enu/currents", ok, rr.Arrows3D.columns(origins=g.track_enu_m[sel], vectors=g.arrow_vector_m[k])
                  .partition(per_row[ok]))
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
            drawn = tuple(m for m, _, _ in geom.aims)
            n = _log_static(rec, inp, root) + _log_styles(rec, root, drawn) + _log_fixes(rec, inp, root)
            n += _log_segment_series(rec, inp, geom, root)
            for start in range(0, len(inp.replay), CHUNK_SEGMENTS):
                stop = min(start + CHUNK_SEGMENTS, len(inp.replay))
                n += _log_track_chunk(rec, inp, geom, root, geom.track_bounds[start], geom.track_bounds[stop])
                n += _log_segments(rec, inp, geom, root, start, stop, times)
        finally:
            rec.disconnect()
    return Written(path, n)

"""One MCAP file (Foxglove, foxglove-sdk 0.30) per mission, typed protobuf channels.

One ``foxglove.Context`` per file, so channels of concurrent exports never mix. Topics are
documented in ``docs/entities.md`` and laid out by ``docs/foxglove_layout.json``. Every message's
``log_time`` is the data's UTC time (ns); messages are written in time order, one mission at a
time, per-sample fields are prepared 64 segments at a time, and the SDK streams the messages to
disk in 1 MiB compressed chunks (memory stays bounded).
Provenance goes into the ``provenance`` metadata record.

The SDK logs one message per call (it has no batch API), so the per-message loops below only
index precomputed Python lists; everything per sample is computed vectorised beforehand.
"""

from __future__ import annotations

import json
from pathlib import Path

import foxglove
import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.compute as pc
from foxglove.channels import GeoJsonChannel, LocationFixChannel, SceneUpdateChannel
from foxglove.messages import (
    ArrowPrimitive, Color, GeoJson, LinePrimitive, LocationFix, LocationFixPositionCovarianceType, Point3, Pose,
    Quaternion, SceneEntity, SceneUpdate, SpherePrimitive, Timestamp, Vector3,
)

from pipeline.export.frames import ARROW_SCALE_S, MissionGeometry, MissionInputs, Written, provenance
from pipeline.io import atomic_path
from pipeline.schema import utc_ns

#: JSON schema of the per-segment aim diagnostics (topic /aim/diagnostics)
AIM_FIELDS = (
    "segment_id", "range_wpt_m", "bearing_wpt_deg", "range_glider_m", "bearing_glider_deg", "range_ocean_m",
    "bearing_ocean_deg", "aim_separation_m", "aim_range_difference_m", "aim_bearing_difference_deg",
    "pred_glider_miss_m", "ocean_miss_m", "ocean_iterations", "flight_time_ocean_s", "actual_error_m",
    "heading_offset_deg", "speed_used_mps", "pitch_used_deg", "max_depth_used_m", "ukf_semi_major_m",
    "ukf_semi_minor_m", "ukf_orientation_deg", "ukf_area_m2", "ukf_vertical_m",
)
AIM_SCHEMA = {
    "title": "glider_replay.AimDiagnostics", "type": "object",
    "properties": {**{k: {"type": ["number", "null"]} for k in AIM_FIELDS},
                   "segment_id": {"type": "integer"}, "current_correction": {"type": "boolean"},
                   "flags": {"type": "string"}, "ocean_source": {"type": "string"}},
}


def realised_field(method: str) -> str:
    """The /aim/diagnostics field of a method's realised miss (m), from its AIMS rows."""
    return f"realised_miss_{method}_m"


def aim_schema(scored: list[str]) -> dict:
    """:data:`AIM_SCHEMA` with the realised-miss field of every method in ``scored``."""
    extra = {realised_field(m): {"type": ["number", "null"]} for m in scored}
    return AIM_SCHEMA | {"properties": AIM_SCHEMA["properties"] | extra}
TRACK_SCHEMA = {
    "title": "glider_replay.TrackSample", "type": "object",
    "properties": {"segment_id": {"type": "integer"}, "depth_m": {"type": "number"},
                   "u_east_mps": {"type": ["number", "null"]}, "v_north_mps": {"type": ["number", "null"]}},
}
#: segments whose per-sample fields are converted to Python lists at a time (bounds memory)
CHUNK_SEGMENTS = 64
KNOWN, UNKNOWN = LocationFixPositionCovarianceType.Known, LocationFixPositionCovarianceType.Unknown
FRAME = "enu"


def _ts(ns: int) -> Timestamp:
    return Timestamp(ns // 1_000_000_000, ns % 1_000_000_000)


def _json_value(x):
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    x = float(x)
    return x if np.isfinite(x) else None


def _color(r: int, g: int, b: int, a: float = 1.0) -> Color:
    return Color(r=r / 255, g=g / 255, b=b / 255, a=a)


class _Channels:
    """The typed channels of one file, bound to its context."""

    def __init__(self, ctx: foxglove.Context, mission: str, g: MissionGeometry):
        meta = {"mission": mission}
        fix = {t: LocationFixChannel(t, context=ctx, metadata=meta) for t in (
            "/gps/fix", "/mission/waypoint", *(f"/aim/{m.name}" for m, _, _ in g.aims), "/predicted/glider",
            "/predicted/ocean", "/track/position")}
        self.fix = fix
        self.scene = SceneUpdateChannel("/enu/scene", context=ctx, metadata=meta)
        self.geojson = GeoJsonChannel("/map/geojson", context=ctx, metadata=meta)
        self.aim = foxglove.Channel("/aim/diagnostics", schema=aim_schema(list(g.realised_miss_m)), context=ctx,
                                    metadata=meta)
        self.track = foxglove.Channel("/track/current", schema=TRACK_SCHEMA, context=ctx, metadata=meta)


def _fix(ch, ns: int, lat: float, lon: float, cov=None, alt: float = 0.0) -> int:
    if not (np.isfinite(lat) and np.isfinite(lon)):
        return 0
    ok = cov is not None and bool(np.isfinite(cov).all())
    ch.log(LocationFix(timestamp=_ts(ns), frame_id="wgs84", latitude=lat, longitude=lon, altitude=alt,
                       position_covariance=[float(c) for c in cov] if ok else None,
                       position_covariance_type=KNOWN if ok else UNKNOWN), log_time=ns)
    return 1


def _scene(r: pd.Series, g: MissionGeometry, i: int, ns: int) -> SceneUpdate:
    sid = int(r.segment_id)
    lo, hi = g.track_bounds[i], g.track_bounds[i + 1]
    pts = [Point3(x=x, y=y, z=z) for x, y, z in g.track_enu_m[lo:hi].tolist()]
    lines = [LinePrimitive(points=pts, thickness=2.0, scale_invariant=True, color=_color(30, 64, 175))] if pts else []
    k = np.flatnonzero((g.arrow_index >= lo) & (g.arrow_index < hi))
    arrows = []
    for (x, y, z), (u, v, _w) in zip(g.track_enu_m[g.arrow_index[k]].tolist(), g.arrow_vector_m[k].tolist()):
        length, yaw = float(np.hypot(u, v)), float(np.arctan2(v, u))
        arrows.append(ArrowPrimitive(
            pose=Pose(position=Vector3(x=x, y=y, z=z), orientation=Quaternion(z=np.sin(yaw / 2), w=np.cos(yaw / 2))),
            shaft_length=0.8 * length, shaft_diameter=10.0, head_length=0.2 * length, head_diameter=25.0,
            color=_color(20, 184, 166)))
    spheres = []
    c, h, q = g.ellipsoid_center_enu_m[i], g.ellipsoid_half_size_m[i], g.ellipsoid_quat_xyzw[i]
    if np.isfinite(c).all() and np.isfinite(h).all():
        spheres.append(SpherePrimitive(
            pose=Pose(position=Vector3(x=c[0], y=c[1], z=c[2]), orientation=Quaternion(x=q[0], y=q[1], z=q[2], w=q[3])),
            size=Vector3(x=2 * h[0], y=2 * h[1], z=2 * h[2]), color=_color(239, 68, 68, 0.35)))
    return SceneUpdate(entities=[SceneEntity(
        timestamp=_ts(ns), frame_id=FRAME, id=f"segment/{sid}", lines=lines, arrows=arrows, spheres=spheres)])


def _geojson(r: pd.Series, g: MissionGeometry, i: int) -> str:
    feats = []
    if np.isfinite([r.start_lat_deg, r.start_lon_deg, r.wpt_lat_deg, r.wpt_lon_deg]).all():
        feats.append({"type": "Feature", "properties": {"kind": "leg", "segment_id": int(r.segment_id)},
                      "geometry": {"type": "LineString", "coordinates": [[r.start_lon_deg, r.start_lat_deg],
                                                                         [r.wpt_lon_deg, r.wpt_lat_deg]]}})
    if np.isfinite(g.ellipse_lat_deg[i]).all():
        ring = np.stack([g.ellipse_lon_deg[i], g.ellipse_lat_deg[i]], axis=1).tolist()
        feats.append({"type": "Feature", "properties": {"kind": "ukf_3sigma", "segment_id": int(r.segment_id)},
                      "geometry": {"type": "Polygon", "coordinates": [ring]}})
    return json.dumps({"type": "FeatureCollection", "features": feats})


def _aim(r: pd.Series, g: MissionGeometry, i: int) -> dict:
    derived = {"aim_separation_m": g.aim_separation_m[i], "aim_range_difference_m": g.aim_range_difference_m[i],
               "aim_bearing_difference_deg": g.aim_bearing_difference_deg[i]}
    out = {k: _json_value(derived[k] if k in derived else r[k]) for k in AIM_FIELDS}
    out.update({realised_field(m): _json_value(v[i]) for m, v in g.realised_miss_m.items()})
    out.update(current_correction=bool(r.current_correction), flags=str(r.flags), ocean_source=str(r.ocean_source))
    return out


def _segment(ch: _Channels, inp: MissionInputs, g: MissionGeometry, i: int, ns: int, track: dict) -> int:
    """Messages of replay row i in time order: dive-start events at ``ns`` (its start, UTC ns),
    then its track samples (``track``: lists of :func:`_track_lists` starting at track row
    ``track["first"]``)."""
    r = inp.replay.iloc[i]  # replay row i (one lookup: a wide row costs a quarter of a millisecond)
    cov = g.covariance_enu_m2[i]
    n = _fix(ch.fix["/mission/waypoint"], ns, r.wpt_lat_deg, r.wpt_lon_deg)
    for method, lat, lon in g.aims:
        n += _fix(ch.fix[f"/aim/{method.name}"], ns, float(lat[i]), float(lon[i]))
    n += _fix(ch.fix["/predicted/glider"], ns, r.pred_glider_lat_deg, r.pred_glider_lon_deg, cov)
    n += _fix(ch.fix["/predicted/ocean"], ns, r.pred_ocean_lat_deg, r.pred_ocean_lon_deg, cov)
    ch.aim.log(_aim(r, g, i), log_time=ns)
    ch.geojson.log(GeoJson(geojson=_geojson(r, g, i)), log_time=ns)
    ch.scene.log(_scene(r, g, i, ns), log_time=ns)
    n += 3
    lo, hi = int(g.track_bounds[i]) - track["first"], int(g.track_bounds[i + 1]) - track["first"]
    pos_log, cur_log = ch.fix["/track/position"].log, ch.track.base.log
    for t, sec, nsec, lat, lon, alt, js in zip(track["ns"][lo:hi], track["sec"][lo:hi], track["nsec"][lo:hi],
                                               track["lat"][lo:hi], track["lon"][lo:hi], track["alt"][lo:hi],
                                               track["json"][lo:hi]):
        pos_log(LocationFix(timestamp=Timestamp(sec, nsec), frame_id="wgs84", latitude=lat, longitude=lon,
                            altitude=alt), log_time=t)
        cur_log(js, t, None)
    return n + 2 * (hi - lo)


def _json_numbers(x: np.ndarray) -> pa.Array:
    """Shortest round-trip decimal text of floats (Arrow's cast), ``null`` where not finite."""
    a = pa.array(np.asarray(x, float))
    return pc.if_else(pc.is_finite(a), pc.cast(a, pa.string()), "null")


def _track_lists(inp: MissionInputs, lo: int, hi: int) -> dict:
    """Fields of track rows lo:hi as Python lists, the /track/current JSON built vectorised by Arrow."""
    trk = inp.tracks.iloc[lo:hi]
    ns = utc_ns(trk["time_utc"]).astype(np.int64)
    text = pc.binary_join_element_wise(
        '{"segment_id":', pc.cast(pa.array(trk["segment_id"].to_numpy()), pa.string()),
        ',"depth_m":', _json_numbers(trk["depth_m"]), ',"u_east_mps":', _json_numbers(trk["u_east_mps"]),
        ',"v_north_mps":', _json_numbers(trk["v_north_mps"]), "}", "")
    return {"first": lo, "ns": ns.tolist(), "sec": (ns // 1_000_000_000).tolist(), "nsec": (ns % 1_000_000_000).tolist(),
            "lat": trk["lat_deg"].tolist(), "lon": trk["lon_deg"].tolist(),
            "alt": (-trk["depth_m"].to_numpy(float)).tolist(),
            "json": pc.cast(text, pa.binary()).to_pylist()}


def write_mcap(inp: MissionInputs, geom: MissionGeometry, path: Path) -> Written:
    """Write the mission's MCAP file atomically to ``path``.

    GPS fixes of surfacings that end a replayed segment carry that segment's UKF covariance
    (ENU, row-major, m^2, 1 sigma); the predicted surfacings carry it too.

    Returns
    -------
    Written
        The final path and the number of messages written.
    """
    path = Path(path)
    s, r = inp.surfacings, inp.replay
    fix_ns = utc_ns(s["time_utc"]).astype(np.int64)
    seg_ns = utc_ns(r["start_time_utc"]).astype(np.int64)
    end_row = {int(e): i for i, e in enumerate(r["end_surfacing_id"])}
    # fixes before segment i's dive: searchsorted on time keeps the file in time order
    fix_cut = np.r_[np.searchsorted(fix_ns, seg_ns, side="right"), len(s)]
    bounds = geom.track_bounds
    with atomic_path(path) as tmp:
        ctx = foxglove.Context()
        writer = foxglove.open_mcap(tmp, allow_overwrite=True, context=ctx)
        try:
            writer.write_metadata("provenance", provenance(inp) | {"arrow_scale_s": str(ARROW_SCALE_S)})
            ch = _Channels(ctx, inp.mission, geom)
            n, done = 0, 0
            sid = s["surfacing_id"].to_numpy()
            fix_lat, fix_lon = s["gps_lat_deg"].to_numpy(float), s["gps_lon_deg"].to_numpy(float)
            for i in range(len(r) + 1):
                for k in range(done, fix_cut[i]):
                    row = end_row.get(int(sid[k]))
                    cov = geom.covariance_enu_m2[row] if row is not None else None
                    n += _fix(ch.fix["/gps/fix"], int(fix_ns[k]), float(fix_lat[k]), float(fix_lon[k]), cov)
                done = max(done, fix_cut[i])
                if i < len(r):
                    if i % CHUNK_SEGMENTS == 0:  # per-sample lists of the next chunk of segments only
                        stop = min(i + CHUNK_SEGMENTS, len(r))
                        track = _track_lists(inp, int(bounds[i]), int(bounds[stop]))
                    n += _segment(ch, inp, geom, i, int(seg_ns[i]), track)
        finally:
            writer.close()
    return Written(path, n)

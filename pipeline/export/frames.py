"""Inputs of the replay export and the geometry both writers draw, computed once per mission.

A mission's export reads ``replay/<mission>.parquet`` (REPLAY, one row per segment),
``tracks/<mission>.parquet`` (TRACKS, the flown sawtooth), ``aims/<mission>.parquet`` (AIMS, one
row per segment and aiming method, when the replay wrote one) and the deployment's
``surfacings.parquet`` (SURFACINGS). :func:`mission_geometry` derives, vectorised, what the Rerun
and MCAP writers need: local ENU coordinates (metres east/north of the mission's first L, z =
-depth), the UKF 3-sigma ellipse as a lat/lon polygon and as an ellipsoid, its ENU covariance,
current arrows along the path, the per-segment aim differences, and every registered method's aim
point and realised miss per segment (:mod:`pipeline.aiming.points`).

The UKF ellipse of a segment is drawn around the predicted surfacing of the ocean-model aim
(``pred_ocean_*``), where the replayed track (flown towards A_ocean) ends.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from pipeline import __version__, geo
from pipeline.aiming import AimingMethod
from pipeline.aiming.points import aim_points, values
from pipeline.errors import ReplayError
from pipeline.io import read_json, read_table
from pipeline.layout import DeploymentLayout
from pipeline.schema import AIMS, REPLAY, SURFACINGS, TRACKS

#: vertices of the 3-sigma ellipse polygon (closed: the first vertex is repeated)
ELLIPSE_VERTICES = 72
#: one current arrow every this many track samples of a segment
ARROW_STRIDE = 30
#: arrow length (m) per m/s of current: the drift over this many seconds
ARROW_SCALE_S = 1000.0


@dataclass(frozen=True)
class Written:
    """A file a writer produced and the number of messages (Rerun rows / MCAP messages) in it."""

    path: Path
    messages: int


@dataclass(frozen=True)
class MissionInputs:
    """The replay outputs of one mission, sorted: replay by segment_id, tracks by
    (segment_id, time_utc), surfacings by surfacing_id."""

    deployment: str
    mission: str
    replay: pd.DataFrame
    tracks: pd.DataFrame
    surfacings: pd.DataFrame
    #: ``ocean/<mission>.json`` of the fetch stage ({} when the replay used an ocean passed in)
    ocean_fetch: dict = field(default_factory=dict)
    #: AIMS rows of the mission (None when the replay wrote no ``aims/<mission>.parquet``)
    aims: pd.DataFrame | None = None


@dataclass(frozen=True)
class MissionGeometry:
    """Derived arrays of one mission (n segments, k track samples, m arrows)."""

    origin_lat_deg: float
    origin_lon_deg: float
    #: (n + 1,) offsets: the track samples of replay row i are rows bounds[i]:bounds[i+1]
    track_bounds: np.ndarray
    #: (k, 3) east, north, up (= -depth) metres from the origin
    track_enu_m: np.ndarray
    #: (n, ELLIPSE_VERTICES + 1) closed polygon of the UKF 3-sigma ellipse
    ellipse_lat_deg: np.ndarray
    ellipse_lon_deg: np.ndarray
    #: (n, 3) ENU centre (at the surface) and half sizes (major, minor, vertical) of the ellipsoid
    ellipsoid_center_enu_m: np.ndarray
    ellipsoid_half_size_m: np.ndarray
    #: (n, 4) x, y, z, w rotation of the ellipsoid's x axis onto the major-axis direction
    ellipsoid_quat_xyzw: np.ndarray
    #: (n, 9) row-major 1-sigma ENU position covariance (m^2) at the surfacing
    covariance_enu_m2: np.ndarray
    #: (m,) track-sample index of each current arrow; (m, 3) ENU origin and vector (m)
    arrow_index: np.ndarray
    arrow_vector_m: np.ndarray
    #: (n,) distance between A_glider and A_ocean (m)
    aim_separation_m: np.ndarray
    #: (n,) range_ocean_m - range_glider_m (m) and bearing_ocean - bearing_glider wrapped (deg)
    aim_range_difference_m: np.ndarray
    aim_bearing_difference_deg: np.ndarray
    #: (method, (n,) aim latitude, (n,) aim longitude) of every registered method with aims here
    aims: list[tuple[AimingMethod, np.ndarray, np.ndarray]] = field(default_factory=list)
    #: method -> (n,) realised miss (m) of every method with AIMS rows here, in registry order
    realised_miss_m: dict[str, np.ndarray] = field(default_factory=dict)


def _read(path: Path, names: list[str], what: str) -> pd.DataFrame:
    if not path.is_file():
        raise ReplayError(f"{path}: {what} not found; run `python -m pipeline replay {path.parents[1]}` first")
    df = read_table(path)
    missing = [n for n in names if n not in df.columns]
    if missing:
        raise ReplayError(f"{path}: columns {missing} missing; rewrite it with the current replay stage")
    return df


def load_mission(deployment_dir: Path, mission: str) -> MissionInputs:
    """Read and check the replay outputs of one mission.

    Raises
    ------
    ReplayError
        A table is missing, lacks columns, or the tracks name segments the replay has not.
    """
    deployment_dir = Path(deployment_dir)
    layout = DeploymentLayout(deployment_dir)
    rep_path, trk_path = layout.replay(mission), layout.tracks(mission)
    replay = _read(rep_path, REPLAY.names, "replay table")
    tracks = _read(trk_path, TRACKS.names, "replay tracks")
    surf = _read(layout.table(SURFACINGS), SURFACINGS.names, "surfacings table")
    replay = replay.sort_values("segment_id", kind="stable").reset_index(drop=True)
    tracks = tracks.sort_values(["segment_id", "time_utc"], kind="stable").reset_index(drop=True)
    surf = surf[surf["mission"] == mission].sort_values("surfacing_id", kind="stable").reset_index(drop=True)
    if replay["segment_id"].duplicated().any():
        raise ReplayError(f"{rep_path}: duplicated segment_id values; rerun the replay stage")
    stray = np.setdiff1d(tracks["segment_id"].to_numpy(), replay["segment_id"].to_numpy())
    if stray.size:
        raise ReplayError(f"{trk_path}: samples of segments {stray[:5].tolist()} that {rep_path.name} lacks; "
                          "rerun the replay stage so both files come from one run")
    deployment = str(replay["deployment"].iloc[0]) if len(replay) else deployment_dir.name
    fetched = layout.ocean_record(mission)
    aims_path = layout.aims(mission)
    aims = _read(aims_path, AIMS.names, "aims table") if aims_path.is_file() else None
    return MissionInputs(deployment, mission, replay, tracks, surf, read_json(fetched) if fetched.is_file() else {},
                         aims)


def _ellipse_frame(orientation_deg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit vectors (east, north) of the major and minor axes for bearings clockwise from north."""
    th = np.deg2rad(orientation_deg)
    major = np.stack([np.sin(th), np.cos(th)], axis=-1)
    minor = np.stack([np.cos(th), -np.sin(th)], axis=-1)
    return major, minor


def ellipse_polygon(lat_deg, lon_deg, semi_major_m, semi_minor_m, orientation_deg,
                    n_vertices: int = ELLIPSE_VERTICES) -> tuple[np.ndarray, np.ndarray]:
    """Closed lat/lon polygons (n, n_vertices + 1) of ellipses around (lat_deg, lon_deg).

    Parameters
    ----------
    lat_deg, lon_deg : array (n,)
        Centres (deg).
    semi_major_m, semi_minor_m : array (n,)
        Semi-axes (m).
    orientation_deg : array (n,)
        Major-axis direction, clockwise from true north (deg).
    """
    lat, lon, a, b, th = (np.asarray(x, float)[:, None] for x in
                          (lat_deg, lon_deg, semi_major_m, semi_minor_m, orientation_deg))
    t = np.linspace(0.0, 2.0 * np.pi, n_vertices + 1)[None, :]
    major, minor = _ellipse_frame(th[:, 0])
    x, y = a * np.cos(t), b * np.sin(t)
    east = x * major[:, None, 0] + y * minor[:, None, 0]
    north = x * major[:, None, 1] + y * minor[:, None, 1]
    plat, plon = geo.offset(lat, lon, east, north)
    plat[:, -1], plon[:, -1] = plat[:, 0], plon[:, 0]
    return plat, plon


def covariance_enu(semi_major_m, semi_minor_m, orientation_deg, vertical_m) -> np.ndarray:
    """Row-major 1-sigma ENU covariances (n, 9) in m^2 from 3-sigma ellipse axes (m)."""
    major, minor = _ellipse_frame(np.asarray(orientation_deg, float))
    sa2 = (np.asarray(semi_major_m, float) / 3.0) ** 2
    sb2 = (np.asarray(semi_minor_m, float) / 3.0) ** 2
    horiz = sa2[:, None, None] * major[:, :, None] * major[:, None, :] \
        + sb2[:, None, None] * minor[:, :, None] * minor[:, None, :]
    cov = np.zeros((len(sa2), 3, 3))
    cov[:, :2, :2] = horiz
    cov[:, 2, 2] = (np.asarray(vertical_m, float) / 3.0) ** 2
    return cov.reshape(-1, 9)


def _origin(inp: MissionInputs) -> tuple[float, float]:
    """The ENU origin: the first finite L, else the first GPS fix, else the first track sample."""
    cands = np.concatenate([
        inp.replay[["start_lat_deg", "start_lon_deg"]].to_numpy(float),
        inp.surfacings[["gps_lat_deg", "gps_lon_deg"]].to_numpy(float),
        inp.tracks[["lat_deg", "lon_deg"]].to_numpy(float)[:1]])
    ok = np.flatnonzero(np.isfinite(cands).all(axis=1))
    return (float(cands[ok[0], 0]), float(cands[ok[0], 1])) if ok.size else (0.0, 0.0)


def mission_geometry(inp: MissionInputs) -> MissionGeometry:
    """Everything both writers draw for one mission, vectorised over segments and samples."""
    rep, trk = inp.replay, inp.tracks
    lat0, lon0 = _origin(inp)
    seg_ids = rep["segment_id"].to_numpy()
    trk_seg = trk["segment_id"].to_numpy()
    bounds = np.r_[np.searchsorted(trk_seg, seg_ids, side="left"), len(trk)].astype(np.int64)
    east, north = geo.enu(lat0, lon0, trk["lat_deg"].to_numpy(), trk["lon_deg"].to_numpy())
    track_enu = np.stack([east, north, -trk["depth_m"].to_numpy(float)], axis=1)

    a, b = rep["ukf_semi_major_m"].to_numpy(float), rep["ukf_semi_minor_m"].to_numpy(float)
    th, vert = rep["ukf_orientation_deg"].to_numpy(float), rep["ukf_vertical_m"].to_numpy(float)
    plat, plon = rep["pred_ocean_lat_deg"].to_numpy(float), rep["pred_ocean_lon_deg"].to_numpy(float)
    elat, elon = ellipse_polygon(plat, plon, a, b, th)
    ce, cn = geo.enu(lat0, lon0, plat, plon)
    phi = np.deg2rad(90.0 - th)  # major axis counter-clockwise from east
    quat = np.stack([np.zeros_like(phi), np.zeros_like(phi), np.sin(phi / 2), np.cos(phi / 2)], axis=1)

    local = np.arange(len(trk)) - np.repeat(bounds[:-1], np.diff(bounds))
    arrows = np.flatnonzero((local % ARROW_STRIDE == 0)
                            & np.isfinite(trk["u_east_mps"].to_numpy(float))
                            & np.isfinite(trk["v_north_mps"].to_numpy(float)))
    vec = np.stack([trk["u_east_mps"].to_numpy(float)[arrows], trk["v_north_mps"].to_numpy(float)[arrows],
                    np.zeros(len(arrows))], axis=1) * ARROW_SCALE_S

    points = aim_points(rep, inp.aims)
    scored = [m.name for m, _, _ in points if inp.aims is not None and (inp.aims["method"] == m.name).any()]
    sep, _ = geo.inverse(rep["aim_glider_lat_deg"], rep["aim_glider_lon_deg"],
                         rep["aim_ocean_lat_deg"], rep["aim_ocean_lon_deg"])
    return MissionGeometry(
        origin_lat_deg=lat0, origin_lon_deg=lon0, track_bounds=bounds, track_enu_m=track_enu,
        ellipse_lat_deg=elat, ellipse_lon_deg=elon,
        ellipsoid_center_enu_m=np.stack([ce, cn, np.zeros_like(ce)], axis=1),
        ellipsoid_half_size_m=np.stack([a, b, vert], axis=1), ellipsoid_quat_xyzw=quat,
        covariance_enu_m2=covariance_enu(a, b, th, vert),
        arrow_index=arrows, arrow_vector_m=vec, aim_separation_m=sep,
        aim_range_difference_m=(rep["range_ocean_m"] - rep["range_glider_m"]).to_numpy(float),
        aim_bearing_difference_deg=geo.wrap180(rep["bearing_ocean_deg"] - rep["bearing_glider_deg"]),
        aims=points, realised_miss_m={m: values(rep, inp.aims, m, "realised_miss_m") for m in scored},
    )


def provenance(inp: MissionInputs) -> dict[str, str]:
    """Deployment, mission, code version and ocean source of a mission's replay (strings); with
    the fetched source's kind, location, path, sha256 and request key when the fetch stage ran."""
    src = sorted(set(inp.replay["ocean_source"].astype(str))) if len(inp.replay) else []
    syn = bool(inp.replay["ocean_synthetic"].any()) if len(inp.replay) else False
    source = inp.ocean_fetch.get("source", {})
    fetched = {"ocean_kind": source.get("kind"), "ocean_location": source.get("location"),
               "ocean_path": source.get("path"), "ocean_sha256": inp.ocean_fetch.get("sha256"),
               "ocean_request_key": inp.ocean_fetch.get("request_key")}
    return {
        "deployment": inp.deployment,
        "mission": inp.mission,
        "code_version": f"glider-replay {__version__}",
        "ocean_source": ";".join(src),
        "ocean_synthetic": str(syn).lower(),
        "segments": str(len(inp.replay)),
        "surfacings": str(len(inp.surfacings)),
        "track_samples": str(len(inp.tracks)),
    } | {k: str(v) for k, v in fetched.items() if v}

"""What a mission's ocean subset must hold: its segments (ingest's partitions), the time and room
its replayed flights may need beyond the real dives (:func:`flight_window`), the positions that
span its box (bogus waypoints left out), which segments a source covers and the source's index
box around them."""

from __future__ import annotations

from collections.abc import Collection
from pathlib import Path

import numpy as np
import pandas as pd

from pipeline import geo, io
from pipeline.config import MAX_WAYPOINT_RANGE_M, ReplayParams
from pipeline.errors import ConfigError, OutsideSpatialCoverageError, OutsideTemporalCoverageError
from pipeline.layout import DeploymentLayout
from pipeline.ocean.product import Box, SubsettableReader
from pipeline.schema import SEGMENTS, utc_ns

#: subsets are cut for the replayed flights, not only for the real dives: snapshots through the
#: start + the longest dive any method may fly (ReplayParams.max_dive_s), and the box padded by the
#: distance a flight covers in the extra time at U + this current, at most MAX_PAD_M
PAD_CURRENT_MPS = 0.5
MAX_PAD_M = 15_000.0
#: grid cells added around the box of the positions
_PAD_CELLS = 2


def flight_window(seg: pd.DataFrame, params: ReplayParams = ReplayParams()) -> dict:
    """The time and room the replayed flights of ``seg`` may need beyond the real dives: until
    the last start + ``max_dive_s``, and ``pad_deg``, the distance reachable in the extra time (in
    degrees of latitude, at most ``MAX_PAD_M``); ``why`` says so."""
    t0, t1 = utc_ns(seg["start_time_utc"]), utc_ns(seg["end_time_utc"])
    until = t0 + np.timedelta64(int(params.max_dive_s * 1e9), "ns")
    extra_s = (until - t1).astype("timedelta64[ns]").astype(np.int64) / 1e9
    reach_m = min(float(np.nanmax(np.clip((params.speed_mps + PAD_CURRENT_MPS) * extra_s, 0.0, None), initial=0.0)),
                  MAX_PAD_M)
    ok = ~np.isnat(until)
    return {"until": until[ok].max() if ok.any() else None, "pad_deg": reach_m / 111_000.0,
            "why": f"replayed flights of up to max_dive_s = {params.max_dive_s:.0f} s from each dive start, reaching "
                   f"{reach_m:.0f} m beyond the dives (U + {PAD_CURRENT_MPS} m/s, at most {MAX_PAD_M:.0f} m)"}


def mission_segments(deployment_dir: Path, missions: Collection[str] | None = None) -> dict[str, pd.DataFrame]:
    """Segments per mission from ingest's partitions (``segments/<mission>.parquet``)."""
    layout = DeploymentLayout(deployment_dir)
    ids = layout.select_missions(SEGMENTS, missions, error=ConfigError,
                                 hint="run `ingest` for this deployment first")
    return {m: io.read_table(layout.part(SEGMENTS, m)) for m in ids}


def positions(seg: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
    """(n, 3) latitudes and longitudes of L, W and the end fix; W is NaN where it lies farther than
    MAX_WAYPOINT_RANGE_M from L (a bogus goal must not blow up the subset's box)."""
    lat = seg[["start_lat_deg", "wpt_lat_deg", "end_lat_deg"]].to_numpy(float, copy=True)
    lon = seg[["start_lon_deg", "wpt_lon_deg", "end_lon_deg"]].to_numpy(float, copy=True)
    far = ~(geo.inverse(lat[:, 0], lon[:, 0], lat[:, 1], lon[:, 1])[0] <= MAX_WAYPOINT_RANGE_M)
    far &= np.isfinite(lat[:, 0]) & np.isfinite(lon[:, 0])  # without L, W is all there is
    lat[far, 1] = lon[far, 1] = np.nan
    return lat, lon


def points(seg: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
    """The finite positions of :func:`positions`, flat."""
    lat, lon = (a.ravel() for a in positions(seg))
    ok = np.isfinite(lat) & np.isfinite(lon)
    return lat[ok], lon[ok]


def coverage_status(reader: SubsettableReader, seg: pd.DataFrame) -> list[dict]:
    """Per segment: ok, or the NotCoveredError subclass that applies (vectorised over segments)."""
    t0, t1 = utc_ns(seg["start_time_utc"]), utc_ns(seg["end_time_utc"])
    late = np.isnat(t0) | np.isnat(t1) | (t0 < reader.times[0]) | (t1 > reader.times[-1])
    lat, lon = positions(seg)
    fin = np.isfinite(lat) & np.isfinite(lon)
    inside = reader.grid.locate(lat, lon)[4].reshape(lat.shape) | ~fin
    outside = ~inside.all(axis=1) | ~fin.any(axis=1)
    out = []
    for sid, a, b, is_late, is_out in zip(seg["segment_id"], t0, t1, late, outside):
        status = {"segment_id": int(sid), "error": "", "message": ""}
        if is_late:
            status.update(error=OutsideTemporalCoverageError.__name__,
                          message=f"{a}..{b} outside the source's {reader.times[0]}..{reader.times[-1]}")
        elif is_out:
            status.update(error=OutsideSpatialCoverageError.__name__,
                          message="start, waypoint or end position outside the source's grid")
        out.append(status)
    return out


def index_box(reader: SubsettableReader, lat, lon, margin_deg: float) -> Box:
    """The index box (j0, j1, i0, i1) of the reader's grid holding the points with ``margin_deg``
    around them, and two cells more."""
    g = reader.grid
    lon_c = lon.min() + 0.5 * (lon.max() - lon.min())  # compared wrapped: any longitude convention
    inbox = ((g.lat >= lat.min() - margin_deg) & (g.lat <= lat.max() + margin_deg)
             & (np.abs(geo.wrap180(g.lon - lon_c)) <= 0.5 * (lon.max() - lon.min()) + margin_deg))
    jj, ii = np.nonzero(inbox)
    if jj.size == 0:  # a box smaller than a cell: the cells around the located points
        j, i, *_ = g.locate(lat, lon)
        jj, ii = np.r_[j, j + 1], np.r_[i, i + 1]
    ny, nx = g.shape
    return (max(jj.min() - _PAD_CELLS, 0), min(jj.max() + _PAD_CELLS, ny - 1),
            max(ii.min() - _PAD_CELLS, 0), min(ii.max() + _PAD_CELLS, nx - 1))


def request_key(spec_dict: dict, params: ReplayParams, seg: pd.DataFrame) -> str:
    """What a mission's record was made for (the source, the flights' parameters, the segments'
    times and positions): a record with another key is fetched again."""
    return io.digest_json((spec_dict, params.max_dive_s, params.speed_mps,
                           seg[["segment_id", "start_time_utc", "end_time_utc", "start_lat_deg", "start_lon_deg",
                                "wpt_lat_deg", "wpt_lon_deg", "end_lat_deg", "end_lon_deg",
                                "max_depth_m"]].to_json(date_format="iso")))[:16]

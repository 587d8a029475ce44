"""Fetch the ocean-model subset each mission needs, once, into a local cache.

For every mission (its ``segments.parquet`` from ingest) the request is: the snapshots from one
at or before the first segment's start through one at or after the last segment's end, the
bounding box of the segments' start, waypoint and end positions plus ``spec.margin_deg``, and
depths from the surface to below the deepest dive: depth levels down to the first one at or below
it; ROMS s-levels down to one below the level that lies at or below it in every water column of
the box (all levels where a column is shallower, or where a segment's dive depth is unknown). A
subset that leaves out deeper levels says so (``glider_replay_levels_cut``) and samples below
them as ``outside_depth``. The subset is written once as NetCDF to
``cache_dir/<source>-<key>.nc`` (key: sha256 of source, variables, box, times and depths) and
described in ``deployment_dir/ocean/<mission>.json`` (what, from where, coverage, sha256,
per-segment coverage). A re-run with the same request reads nothing. Segments outside the
source get ``OutsideTemporalCoverageError`` /
``OutsideSpatialCoverageError`` in the record; the others are still fetched.
"""

from __future__ import annotations

import json
import os
import re
from collections.abc import Collection
from dataclasses import dataclass, field
from pathlib import Path

import netCDF4
import numpy as np
import pandas as pd
import xarray as xr

from pipeline import geo, io
from pipeline.config import MAX_WAYPOINT_RANGE_M, OceanSourceSpec, ReplayParams
from pipeline.errors import (ConfigError, NotCoveredError, OutsideSpatialCoverageError, OutsideTemporalCoverageError,
                             PipelineError)
from pipeline.layout import DeploymentLayout
from pipeline.log import get_logger
from pipeline.ocean import cache, zoo
from pipeline.ocean.base import LEVELS_CUT_ATTR
from pipeline.ocean.generator import write_roms
from pipeline.ocean.gridded import GriddedReader, Sigma
from pipeline.ocean.source import (files_for_times, is_remote, open_copernicus, open_dataset, open_reader,
                                   reader_from_dataset, source_paths, with_retries)
from pipeline.ocean.vertical import z_levels
from pipeline.schema import SEGMENTS, utc_ns

log = get_logger(__name__)

#: variables kept in ROMS subsets (those present)
_ROMS_VARS = ("u", "v", "u_sur", "v_sur", "ubar", "vbar", "zeta", "h", "angle", "mask_rho", "mask_u", "mask_v",
              "lat_rho", "lon_rho", "lat_u", "lon_u", "lat_v", "lon_v", "s_rho", "s_w", "Cs_r", "Cs_w", "hc",
              "Vtransform", "Vstretching", "theta_s", "theta_b", "ocean_time")
_PAD_CELLS = 2
#: variables that can legitimately be all zeros (not taken as a failed remote read)
_MAY_BE_ZERO = ("zeta", "angle")
#: extent of synthetic oceans beyond the segments (options ``margin_deg``, ``time_pad_h``)
SYNTHETIC_MARGIN_DEG = 0.15
SYNTHETIC_TIME_PAD_H = 12.0
#: subsets are cut for the replayed flights, not only for the real dives: snapshots through the
#: start + the longest dive any method may fly (ReplayParams.max_dive_s), and the box padded by the
#: distance a flight covers in the extra time at U + this current, at most MAX_PAD_M
PAD_CURRENT_MPS = 0.5
MAX_PAD_M = 15_000.0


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


@dataclass
class FetchResult:
    """What :func:`fetch` did: records written, cache files fetched now / reused, and the
    segments not covered per mission (``segment_id``, ``error``, ``message``)."""

    records: dict[str, Path] = field(default_factory=dict)
    fetched: list[Path] = field(default_factory=list)
    reused: list[Path] = field(default_factory=list)
    not_covered: dict[str, list[dict]] = field(default_factory=dict)


def mission_segments(deployment_dir: Path, missions: Collection[str] | None = None) -> dict[str, pd.DataFrame]:
    """Segments per mission from ingest's partitions (``segments/<mission>.parquet``)."""
    layout = DeploymentLayout(deployment_dir)
    ids = layout.ingested_missions()
    if not ids:
        raise ConfigError(f"{layout.part_dir(SEGMENTS)}: no <mission>.parquet; run `ingest` for this deployment first")
    out = {m: io.read_table(layout.part(SEGMENTS, m)) for m in ids}
    if missions is not None:
        unknown = sorted(set(missions) - set(out))
        if unknown:
            raise ConfigError(f"{deployment_dir}: missions {unknown} not found (have {sorted(out)})")
        out = {m: df for m, df in out.items() if m in missions}
    return out


def _positions(seg: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
    """(n, 3) latitudes and longitudes of L, W and the end fix; W is NaN where it lies farther than
    MAX_WAYPOINT_RANGE_M from L (a bogus goal must not blow up the subset's box)."""
    lat = seg[["start_lat_deg", "wpt_lat_deg", "end_lat_deg"]].to_numpy(float, copy=True)
    lon = seg[["start_lon_deg", "wpt_lon_deg", "end_lon_deg"]].to_numpy(float, copy=True)
    far = ~(geo.inverse(lat[:, 0], lon[:, 0], lat[:, 1], lon[:, 1])[0] <= MAX_WAYPOINT_RANGE_M)
    far &= np.isfinite(lat[:, 0]) & np.isfinite(lon[:, 0])  # without L, W is all there is
    lat[far, 1] = lon[far, 1] = np.nan
    return lat, lon


def _points(seg: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
    lat, lon = (a.ravel() for a in _positions(seg))
    ok = np.isfinite(lat) & np.isfinite(lon)
    return lat[ok], lon[ok]


def _key(*parts) -> str:
    return io.digest_json(parts)[:16]


def _safe(name: str) -> str:
    """``name`` usable in a file name."""
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("_.") or "ocean"


def _coverage_status(reader: GriddedReader, seg: pd.DataFrame) -> list[dict]:
    """Per segment: ok, or the NotCoveredError subclass that applies (vectorised over segments)."""
    t0, t1 = utc_ns(seg["start_time_utc"]), utc_ns(seg["end_time_utc"])
    late = np.isnat(t0) | np.isnat(t1) | (t0 < reader.times[0]) | (t1 > reader.times[-1])
    lat, lon = _positions(seg)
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


def index_box(reader: GriddedReader, lat, lon, margin_deg: float) -> tuple[int, int, int, int]:
    """Grid indices (j0, j1, i0, i1; inclusive, rho points) of the cells within ``margin_deg``
    of the points (``lat``, ``lon``: deg arrays), padded by a few cells."""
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


def subset(ds: xr.Dataset, reader: GriddedReader, kind: str, box, k0: int, k1: int, max_depth_m: float):
    """``ds`` cut to ``box`` (:func:`index_box`; ROMS: C-grid staggering kept), snapshots
    ``k0..k1`` and the levels down to ``max_depth_m`` (m; inf: all). Returns (subset, variables)."""
    j0, j1, i0, i1 = box
    if kind == "roms":
        sl = {"ocean_time": slice(k0, k1 + 1), "eta_rho": slice(j0, j1 + 1), "xi_rho": slice(i0, i1 + 1),
              "eta_u": slice(j0, j1 + 1), "xi_u": slice(i0, i1), "eta_v": slice(j0, j1), "xi_v": slice(i0, i1 + 1)}
        keep = [v for v in _ROMS_VARS if v in ds.variables]
        sub = ds[keep].isel({d: s for d, s in sl.items() if d in ds.dims})
        cut = _roms_levels_cut(sub, reader, box, max_depth_m)
        if cut:
            sub = sub.isel({d: slice(cut, None) for d in ("s_rho", "s_w") if d in sub.dims})
            sub.attrs[LEVELS_CUT_ATTR] = cut
        return sub, keep
    un, vn = reader.attrs["variables"]
    dims = reader.attrs["dims"]
    sl = {dims["time"]: slice(k0, k1 + 1), dims["y"]: slice(j0, j1 + 1), dims["x"]: slice(i0, i1 + 1)}
    levels = getattr(reader.vertical, "depths_m", None)
    if levels is not None and np.isfinite(max_depth_m):
        n_keep = min(int(np.searchsorted(levels, max_depth_m, side="left")) + 1, levels.size)
        depth_name = reader.attrs["coords"][1]
        values = np.abs(np.asarray(ds[depth_name].values, float))
        sl[dims["depth"]] = slice(0, n_keep) if values[0] <= values[-1] else slice(levels.size - n_keep, None)
    keep = [un, vn] + [c for c in reader.attrs["coords"] if c is not None]
    sub = ds[list(dict.fromkeys(keep))].isel(sl)
    if levels is not None and dims["depth"] in sl and n_keep < levels.size:
        sub.attrs[LEVELS_CUT_ATTR] = levels.size - n_keep
    return sub, keep


def _roms_levels_cut(sub: xr.Dataset, reader: GriddedReader, box, max_depth_m: float) -> int:
    """How many of the deepest s-levels a ROMS subset (``sub``: box and times selected) can leave
    out. Kept: in every water column of the box, the levels down to the first one at or below
    ``max_depth_m`` (m) under the lowest free surface of the times, and one more (the sampler
    interpolates between columns). 0 where a column is shallower than ``max_depth_m``, the depth
    is unknown (inf), or the file lacks ``s_rho``/``Cs_r`` (the subset must carry its levels)."""
    vert = reader.vertical
    if (not isinstance(vert, Sigma) or not np.isfinite(max_depth_m) or "s_rho" not in sub.variables
            or "Cs_r" not in sub.variables or "s_rho" not in sub[reader.attrs["variables"][0]].dims):
        return 0
    j0, j1, i0, i1 = box
    h, water = vert.h_m[j0:j1 + 1, i0:i1 + 1], reader.water[j0:j1 + 1, i0:i1 + 1]
    if not water.any():
        return 0
    # loaded in place: the subset's own read then reuses it (one remote read of zeta, not two)
    zeta = np.nan_to_num(sub["zeta"].load().min("ocean_time").values) if "zeta" in sub.variables else np.zeros(h.shape)
    zeta = np.where(water, zeta, 0.0)  # a lower surface puts every level less deep under it
    under_surface_m = zeta[..., None] - z_levels(vert.s, vert.cs, h, zeta, vert.hc_m, vert.vtransform)
    at_or_below = (under_surface_m >= max_depth_m).sum(axis=-1)[water]  # levels bottom first
    return int(max(at_or_below.min() - 2, 0))


def _check_remote_read(sub: xr.Dataset, paths: list[str], what: str) -> None:
    """netCDF-C's HTTP byte-range reads return zeros, without an error, for requests that fail:
    a variable (or one time step of it) that is all zeros, or a server that no longer answers
    after the read, fails the try (OSError: retried)."""
    for name, var in sub.variables.items():
        if name in _MAY_BE_ZERO or var.size < 2 or not np.issubdtype(var.dtype, np.number):
            continue
        values = np.asarray(var.values)
        slabs = values.reshape(values.shape[0], -1) if "ocean_time" in var.dims[:1] or var.ndim > 2 else values[None]
        if np.any(np.all(slabs == 0, axis=1)):
            raise OSError(f"{name} read as all zeros from {paths[0]}: a failed remote read")
    for p in paths:  # still there after the read (the header only)
        netCDF4.Dataset(p).close()


#: the encoding a subset keeps of its source: packed products (HYCOM's shorts with scale_factor)
#: stay packed with the same bits; without scale_factor the dtype would truncate the values
_KEPT_ENCODING = ("_FillValue", "missing_value", "dtype", "scale_factor", "add_offset")


def _write_subset(sub: xr.Dataset, path: Path) -> None:
    for name in sub.variables:
        enc = sub[name].encoding
        sub[name].encoding = {k: enc[k] for k in _KEPT_ENCODING if k in enc}
        if sub[name].ndim > 1:
            sub[name].encoding.update(zlib=True, complevel=1)
    with io.atomic_path(path) as tmp:
        sub.to_netcdf(tmp, engine="netcdf4", format="NETCDF4")


def _synthetic(spec: OceanSourceSpec, seg: pd.DataFrame, cache_dir: Path, mission: str, params: ReplayParams):
    lat, lon = _points(seg)
    opts = dict(spec.synthetic)
    # generated data costs nothing to extend: room for replayed flights that go further and last
    # longer than the real dives (an on-board aim point far from the waypoint)
    window = flight_window(seg, params)
    m = float(opts.get("margin_deg", max(spec.margin_deg, SYNTHETIC_MARGIN_DEG))) + window["pad_deg"]
    pad = np.timedelta64(int(float(opts.get("time_pad_h", SYNTHETIC_TIME_PAD_H)) * 3600), "s")
    lat_range, lon_range = (lat.min() - m, lat.max() + m), (lon.min() - m, lon.max() + m)
    t0, t1 = utc_ns(seg["start_time_utc"]).min(), max(utc_ns(seg["end_time_utc"]).max(), window["until"])
    hour = np.timedelta64(1, "h")
    times = np.arange(t0.astype("datetime64[h]") - hour, (t1 + pad).astype("datetime64[h]") + 2 * hour, hour)
    gen = {k: opts[k] for k in ("resolution_m", "n_levels", "vtransform", "vstretching", "angle_deg",
                                "angle_spread_deg") if k in opts}
    key = _key(spec.name, opts, [round(x, 4) for x in (*lat_range, *lon_range)], str(times[0]), str(times[-1]))
    path = cache_dir / f"{_safe(spec.name)}-{key}.nc"
    fresh = cache.verified(path) is None
    if fresh:
        fld = zoo.from_options(opts, lat_range=lat_range, lon_range=lon_range)
        write_roms(path, fld, lat_range=lat_range, lon_range=lon_range, times=times,
                   synthetic=f"synthetic ocean '{spec.name}' ({opts.get('field', 'coastal')}) generated by "
                             "glider-replay for this mission: not real model output", **gen)
        cache.seal(path)
    return path, fresh


def _check_expanded(spec: OceanSourceSpec, paths: list[str]) -> None:
    """A local template's expanded paths must stay in the folder before its first ``{``: a
    ``../`` in the expanded part (or a time format producing one) is refused."""
    head = spec.path.split("{", 1)[0]
    folder = Path(os.path.normpath(head if head.endswith("/") else os.path.dirname(head)))
    for p in paths:
        if not is_remote(p) and not Path(os.path.normpath(p)).is_relative_to(folder):
            raise ConfigError(f"ocean source {spec.name!r}: template {spec.path!r} expands to {p}, outside its "
                              f"folder {folder}; keep the {{time}} part inside the folder's file names")


def _fetch_real(spec: OceanSourceSpec, seg: pd.DataFrame, cache_dir: Path, mission: str, params: ReplayParams):
    t0, t1 = utc_ns(seg["start_time_utc"]).min(), utc_ns(seg["end_time_utc"]).max()
    until = flight_window(seg, params)["until"]
    t1 = max(t1, until) if until is not None and not np.isnat(until) else t1  # the files the flights need too
    if spec.location == "template":
        step_s = int(round(spec.template_step_h * 3600))
        s0 = (t0.astype("datetime64[s]").astype(np.int64) // step_s - 1) * step_s
        s1 = (t1.astype("datetime64[s]").astype(np.int64) // step_s + 2) * step_s
        stamps = np.arange(s0, s1, step_s).astype("datetime64[s]")
        paths = [spec.path.format(time=pd.Timestamp(s).to_pydatetime()) for s in stamps]
        _check_expanded(spec, paths)
        paths = [p for p in dict.fromkeys(paths) if is_remote(p) or Path(p).is_file()]
        if not paths:
            raise ConfigError(f"ocean source {spec.name!r}: no files of template {spec.path!r} for {t0}..{t1}")
    elif spec.location != "copernicusmarine":
        paths = files_for_times(source_paths(spec), t0, t1)
    what = f"fetch {spec.name} for mission {mission}"
    if spec.location == "copernicusmarine":
        ds, paths = open_copernicus(spec.path), [f"copernicusmarine:{spec.path}"]
    else:
        ds = open_dataset(paths, what, retry=False)
    reader = reader_from_dataset(ds, spec.name, spec.kind)
    status = _coverage_status(reader, seg)
    covered = seg[[s["error"] == "" for s in status]]
    if covered.empty:
        return None, False, status, paths
    lat, lon = _points(covered)
    window = flight_window(covered, params)
    c0, c1 = utc_ns(covered["start_time_utc"]).min(), max(utc_ns(covered["end_time_utc"]).max(), window["until"])
    k0 = int(np.searchsorted(reader.times, c0, side="right")) - 1
    k1 = min(int(np.searchsorted(reader.times, c1, side="left")), len(reader.times) - 1)
    box = index_box(reader, lat, lon, spec.margin_deg + window["pad_deg"])
    # a segment of unknown dive depth may have gone to the bottom: then every level is kept
    max_depth = float(covered["max_depth_m"].max()) if covered["max_depth_m"].notna().all() else np.inf
    kind = spec.kind if spec.kind else reader.attrs["kind"]
    key = _key(spec.path, kind, reader.attrs["variables"], box, str(reader.times[k0]), str(reader.times[k1]),
               max_depth)
    path = cache_dir / f"{_safe(spec.name)}-{key}.nc"
    if cache.verified(path) is not None:
        ds.close()
        return path, False, status, paths

    try:
        sub, _ = subset(ds, reader, kind, box, k0, k1, max_depth)
        sub.load()
    finally:
        ds.close()
    if any(is_remote(p) for p in paths):
        _check_remote_read(sub, paths, what)
    sub.attrs.update({"glider_replay_source": spec.path, "glider_replay_box": str(box)})
    if reader.attrs.get("assumed"):  # what the reader had to assume about the source, said in the subset
        sub.attrs["glider_replay_assumed"] = json.dumps(reader.attrs["assumed"], sort_keys=True, default=str)
    _write_subset(sub, path)
    cache.seal(path)
    return path, True, status, paths


def fetch(deployment_dir: Path, spec: OceanSourceSpec, cache_dir: Path,
          missions: Collection[str] | None = None, params: ReplayParams = ReplayParams()) -> FetchResult:
    """Fetch (or generate, for ``synthetic`` sources) each mission's ocean subset into
    ``cache_dir`` and write ``deployment_dir/ocean/<mission>.json``; see the module docstring.
    ``params``: the replay's, whose flights the subset must hold (:func:`flight_window`)."""
    deployment_dir, cache_dir = Path(deployment_dir), Path(cache_dir)
    cache_dir.mkdir(parents=True, exist_ok=True)
    result = FetchResult()
    for mission, seg in mission_segments(deployment_dir, missions).items():
        record_path = DeploymentLayout(deployment_dir).ocean_record(mission)
        request = _key(spec.to_dict(), params.max_dive_s, params.speed_mps, seg[["segment_id", "start_time_utc",
                                                                                 "end_time_utc", "start_lat_deg",
                                             "start_lon_deg", "wpt_lat_deg", "wpt_lon_deg", "end_lat_deg",
                                             "end_lon_deg", "max_depth_m"]].to_json(date_format="iso"))
        if record_path.exists():
            old = io.read_json(record_path)
            cached = old.get("cache_file")
            intact = cached is None or cache.verified(Path(cached)) == old.get("sha256")
            if old.get("request_key") == request and intact:
                log.info("fetch %s: %s up to date (%s)", mission, record_path, cached)
                result.records[mission] = record_path
                if cached:
                    result.reused.append(Path(cached))
                bad = [s for s in old["segments"] if s["error"]]
                if bad:
                    result.not_covered[mission] = bad
                continue
        if seg.empty or _points(seg)[0].size == 0:  # nothing to fetch for (no segments / positions)
            path, fresh, paths = None, False, []
            status = [{"segment_id": int(s), "error": OutsideSpatialCoverageError.__name__,
                       "message": "no finite start, waypoint or end position"} for s in seg["segment_id"]]
        elif spec.location == "synthetic":
            path, fresh = _synthetic(spec, seg, cache_dir, mission, params)
            status = [{"segment_id": int(s), "error": "", "message": ""} for s in seg["segment_id"]]
            paths = ["synthetic"]
        elif spec.location == "copernicusmarine" or (spec.location in ("opendap", "template") and is_remote(spec.path)):
            # a whole try reopens the source: a connection that broke mid-read stays broken
            path, fresh, status, paths = with_retries(lambda: _fetch_real(spec, seg, cache_dir, mission, params),
                                                      f"fetch {spec.name} for mission {mission}")
        else:
            path, fresh, status, paths = _fetch_real(spec, seg, cache_dir, mission, params)
        window = flight_window(seg, params) if len(seg) else {"until": None, "pad_deg": 0.0, "why": "no segments"}
        record = {"mission": mission, "source": spec.to_dict(), "paths": paths, "request_key": request,
                  "synthetic": spec.location == "synthetic", "segments": status, "cache_file": None,
                  "window": {"until": str(window["until"]), "pad_deg": window["pad_deg"], "why": window["why"]}}
        if path is not None:
            reader = open_reader(path, spec.kind)
            cov = reader.coverage()
            record.update(cache_file=str(path.resolve()), sha256=io.read_json(cache.sidecar(path))["sha256"],
                          variables=reader.attrs["variables"],
                          kind=reader.attrs["kind"], synthetic=record["synthetic"] or reader.synthetic,
                          time_coverage=[str(cov.time_start), str(cov.time_end)],
                          box={"lat_min_deg": cov.lat_min_deg, "lat_max_deg": cov.lat_max_deg,
                               "lon_min_deg": cov.lon_min_deg, "lon_max_deg": cov.lon_max_deg,
                               "max_depth_m": cov.max_depth_m},
                          levels_cut=reader.attrs.get("levels_cut", 0), assumed=reader.attrs.get("assumed", {}))
            reader.close()
            (result.fetched if fresh else result.reused).append(path)
        io.write_json(record, record_path)
        result.records[mission] = record_path
        bad = [s for s in status if s["error"]]
        if bad:
            result.not_covered[mission] = bad
            log.warning("fetch %s: %d of %d segments not covered by %s", mission, len(bad), len(status), spec.name)
    return result


def open_fetched(deployment_dir: Path, mission: str) -> GriddedReader:
    """A reader over the subset :func:`fetch` cached for ``mission``."""
    record_path = DeploymentLayout(deployment_dir).ocean_record(mission)
    if not record_path.exists():
        raise ConfigError(f"{record_path} not found: run `fetch` for this deployment first")
    rec = io.read_json(record_path)
    if not rec.get("cache_file"):
        if not rec["segments"]:
            raise NotCoveredError(f"mission {mission} has no segments: nothing was fetched (see {record_path})")
        errors = {s["error"] for s in rec["segments"]}
        cls = OutsideTemporalCoverageError if OutsideTemporalCoverageError.__name__ in errors else (
            OutsideSpatialCoverageError if errors else NotCoveredError)
        raise cls(f"mission {mission}: ocean source {rec['source']['name']!r} covers none of its segments "
                  f"(see {record_path}); use a source that covers them")
    path = Path(rec["cache_file"])
    if not path.exists():
        raise ConfigError(f"{record_path}: cached subset {path} is missing; re-run `fetch`")
    if rec.get("sha256") and io.sha256_file(path) != rec["sha256"]:
        raise ConfigError(f"cached subset {path} differs from the SHA-256 recorded in {record_path} (corrupt or "
                          "replaced): re-run `fetch` (it fetches it again), or delete both files")
    try:
        reader = open_reader(path, rec.get("kind"))
    except PipelineError:
        raise
    except Exception as exc:
        raise ConfigError(f"cached subset {path} cannot be read ({type(exc).__name__}: {exc}): delete it and "
                          f"{record_path}, then re-run `fetch`") from exc
    reader.name = rec["source"]["name"]
    reader.synthetic = bool(rec.get("synthetic")) or reader.synthetic
    reader.attrs.update(fetched_from=rec["paths"], sha256=rec.get("sha256"), record=str(record_path))
    return reader

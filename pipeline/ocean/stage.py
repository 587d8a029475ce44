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

The pieces: :mod:`~pipeline.ocean.plan` (what a mission needs), :mod:`~pipeline.ocean.open`
(the source's files, opened as its product), the product's ``subset`` (what is cut,
:mod:`pipeline.ocean.product`), :mod:`~pipeline.ocean.cache` (sealed files),
:mod:`~pipeline.ocean.synthetic` (generated sources), :mod:`~pipeline.ocean.record` (the JSON).
"""

from __future__ import annotations

import json
from collections.abc import Collection
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from pipeline import io
from pipeline.config import OceanSourceSpec, ReplayParams
from pipeline.errors import OutsideSpatialCoverageError
from pipeline.layout import DeploymentLayout
from pipeline.log import get_logger
from pipeline.ocean import cache, plan, record
from pipeline.ocean.open import files_for_times, open_copernicus, open_dataset, reader_from_dataset, source_paths
from pipeline.ocean.open import template_paths
from pipeline.ocean.remote import check_remote_read, is_remote, with_retries
from pipeline.ocean.synthetic import generate
from pipeline.schema import utc_ns

log = get_logger(__name__)


@dataclass
class FetchResult:
    """What :func:`fetch` did: records written, cache files fetched now / reused, and the
    segments not covered per mission (``segment_id``, ``error``, ``message``)."""

    records: dict[str, Path] = field(default_factory=dict)
    fetched: list[Path] = field(default_factory=list)
    reused: list[Path] = field(default_factory=list)
    not_covered: dict[str, list[dict]] = field(default_factory=dict)


@io.netcdf_locked  # open, subset, read and write: all NetCDF I/O
def _fetch_real(spec: OceanSourceSpec, seg: pd.DataFrame, cache_dir: Path, mission: str, params: ReplayParams):
    t0, t1 = utc_ns(seg["start_time_utc"]).min(), utc_ns(seg["end_time_utc"]).max()
    until = plan.flight_window(seg, params)["until"]
    t1 = max(t1, until) if until is not None and not np.isnat(until) else t1  # the files the flights need too
    what = f"fetch {spec.name} for mission {mission}"
    if spec.location == "copernicusmarine":
        ds, paths = open_copernicus(spec.path), [f"copernicusmarine:{spec.path}"]
    else:
        paths = template_paths(spec, t0, t1) if spec.location == "template" else files_for_times(
            source_paths(spec), t0, t1)
        ds = open_dataset(paths, what, retry=False)
    reader = reader_from_dataset(ds, spec.name, spec.kind)
    status = plan.coverage_status(reader, seg)
    covered = seg[[s["error"] == "" for s in status]]
    if covered.empty:
        return None, False, status, paths
    lat, lon = plan.points(covered)
    window = plan.flight_window(covered, params)
    c0, c1 = utc_ns(covered["start_time_utc"]).min(), max(utc_ns(covered["end_time_utc"]).max(), window["until"])
    k0 = int(np.searchsorted(reader.times, c0, side="right")) - 1
    k1 = min(int(np.searchsorted(reader.times, c1, side="left")), len(reader.times) - 1)
    box = plan.index_box(reader, lat, lon, spec.margin_deg + window["pad_deg"])
    # a segment of unknown dive depth may have gone to the bottom: then every level is kept
    max_depth = float(covered["max_depth_m"].max()) if covered["max_depth_m"].notna().all() else np.inf
    kind = spec.kind if spec.kind else reader.meta.kind
    path = cache.subset_path(cache_dir, spec.name, spec.path, kind, list(reader.meta.variables), box,
                             str(reader.times[k0]), str(reader.times[k1]), max_depth)
    if cache.verified(path) is not None:
        reader.close()
        return path, False, status, paths

    try:
        sub = reader.subset(box, slice(k0, k1 + 1), max_depth)
        sub.load()
    finally:
        reader.close()
    if any(is_remote(p) for p in paths):
        check_remote_read(sub, paths)
    sub.attrs.update({"glider_replay_source": spec.path, "glider_replay_box": str(box)})
    if reader.attrs.get("assumed"):  # what the reader had to assume about the source, said in the subset
        sub.attrs["glider_replay_assumed"] = json.dumps(reader.attrs["assumed"], sort_keys=True, default=str)
    cache.write_sealed(sub, path)
    return path, True, status, paths


def _reused(result: FetchResult, mission: str, record_path: Path, old: dict) -> None:
    log.info("fetch %s: %s up to date (%s)", mission, record_path, old.get("cache_file"))
    result.records[mission] = record_path
    if old.get("cache_file"):
        result.reused.append(Path(old["cache_file"]))
    bad = [s for s in old["segments"] if s["error"]]
    if bad:
        result.not_covered[mission] = bad


def fetch(deployment_dir: Path, spec: OceanSourceSpec, cache_dir: Path,
          missions: Collection[str] | None = None, params: ReplayParams = ReplayParams()) -> FetchResult:
    """Fetch (or generate, for ``synthetic`` sources) each mission's ocean subset into
    ``cache_dir`` and write ``deployment_dir/ocean/<mission>.json``; see the module docstring.
    ``params``: the replay's, whose flights the subset must hold (:func:`plan.flight_window`)."""
    deployment_dir, cache_dir = Path(deployment_dir), Path(cache_dir)
    cache_dir.mkdir(parents=True, exist_ok=True)
    result = FetchResult()
    for mission, seg in plan.mission_segments(deployment_dir, missions).items():
        record_path = DeploymentLayout(deployment_dir).ocean_record(mission)
        request = plan.request_key(spec.to_dict(), params, seg)
        old = record.up_to_date(record_path, request)
        if old is not None:
            _reused(result, mission, record_path, old)
            continue
        if seg.empty or plan.points(seg)[0].size == 0:  # nothing to fetch for (no segments / positions)
            path, fresh, paths = None, False, []
            status = [{"segment_id": int(s), "error": OutsideSpatialCoverageError.__name__,
                       "message": "no finite start, waypoint or end position"} for s in seg["segment_id"]]
        elif spec.location == "synthetic":
            path, fresh = generate(spec, seg, cache_dir, params)
            status = [{"segment_id": int(s), "error": "", "message": ""} for s in seg["segment_id"]]
            paths = ["synthetic"]
        elif spec.location == "copernicusmarine" or (spec.location in ("opendap", "template") and is_remote(spec.path)):
            # a whole try reopens the source: a connection that broke mid-read stays broken
            path, fresh, status, paths = with_retries(lambda: _fetch_real(spec, seg, cache_dir, mission, params),
                                                      f"fetch {spec.name} for mission {mission}")
        else:
            path, fresh, status, paths = _fetch_real(spec, seg, cache_dir, mission, params)
        window = plan.flight_window(seg, params) if len(seg) else {"until": None, "pad_deg": 0.0, "why": "no segments"}
        rec = {"mission": mission, "source": spec.to_dict(), "paths": paths, "request_key": request,
               "synthetic": spec.location == "synthetic", "segments": status, "cache_file": None,
               "window": {"until": str(window["until"]), "pad_deg": window["pad_deg"], "why": window["why"]}}
        if path is not None:
            record.describe(rec, path, spec.kind)
            (result.fetched if fresh else result.reused).append(path)
        io.write_json(rec, record_path)
        result.records[mission] = record_path
        bad = [s for s in status if s["error"]]
        if bad:
            result.not_covered[mission] = bad
            log.warning("fetch %s: %d of %d segments not covered by %s", mission, len(bad), len(status), spec.name)
    return result

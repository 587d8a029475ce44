"""The ingest stage: archives in, per-mission Parquet partitions and deployment tables out."""

from __future__ import annotations

import logging
import os
from collections.abc import Collection, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa

from pipeline.errors import MissingCacheError
from pipeline.ingest.build import SurfacingRules, binary_surfacings, finish_surfacings, order_surfacings, segments
from pipeline.ingest.dockserver import log_frames, read_log
from pipeline.ingest.files import (UNASSIGNED, CacheDir, archive_root, classify, discover, file_mission, find_cache_dirs,
                                   mission_order, relative_source,
                                   previous_missions)
from pipeline.ingest.firmware import carry_forward
from pipeline.ingest.frames import frame
from pipeline.ingest.merge import merge_dialogs, merge_stays
from pipeline.ingest.missions import parse_mission_file
from pipeline.ingest.navigation import navigation
from pipeline.ingest.slocum import read_binaries
from pipeline.ingest.steering import steering
from pipeline.io import ARCHIVE_ROOT_KEY, arrow_table, read_table, write_arrow
from pipeline.io import archive_root as recorded_root
from pipeline.layout import INGEST_PARTS, DeploymentLayout
from pipeline.schema import (NAVIGATION, REJECTS, SEGMENTS, SENSORS, SETTINGS, STEERING, SURFACINGS, WAYPOINTS, Table,
                             empty_frame)

log = logging.getLogger(__name__)

#: partition tables with a deployment-level concatenation (navigation has none: large, read per mission)
_PARTS = (SURFACINGS, SEGMENTS, REJECTS, SENSORS)


@dataclass
class IngestResult:
    """What :func:`ingest` did. ``missing_caches``: cache file (``<id>.cac``) -> the files
    needing it (those files are rejects; everything else was ingested)."""

    deployment_dir: Path
    missions: list[str] = field(default_factory=list)
    n_files: int = 0
    n_rejected_files: int = 0
    n_surfacings: int = 0
    n_segments: int = 0
    n_rejects: int = 0
    missing_caches: dict[str, list[str]] = field(default_factory=dict)
    cache_dirs: list[str] = field(default_factory=list)

    def missing_cache_error(self) -> MissingCacheError | None:
        """The error naming every missing cache and the files needing it, or None."""
        return MissingCacheError(self.missing_caches, self.cache_dirs) if self.missing_caches else None


def _frame(table: Table, rows: list[dict] | pd.DataFrame, **const) -> pd.DataFrame:
    """``table``'s frame of ``rows`` (dicts or a frame with the table's columns) with the columns
    ``const`` set to one value each."""
    n = len(rows)
    if not n:
        return empty_frame(table)
    if isinstance(rows, list):
        rows = {c: [r.get(c) for r in rows] for c in table.names if c not in const}
    return frame(table, {**{c: rows[c] for c in table.names if c not in const}, **const}, n)


def _lookup(src: np.ndarray, key: np.ndarray, map_src: np.ndarray, map_key: np.ndarray) -> np.ndarray:
    """Index of the first map entry (``map_src``, ``map_key``) equal to each (``src``, ``key``);
    -1 where none is."""
    def pack(a, b):
        return (a << 32) | (b & 0xFFFFFFFF)

    wanted = pack(src, key)
    uniq, first = np.unique(pack(map_src, map_key), return_index=True)
    if not len(uniq):
        return np.full(len(wanted), -1, np.int64)
    j = np.clip(np.searchsorted(uniq, wanted), 0, len(uniq) - 1)
    return np.where(uniq[j] == wanted, first[j], -1)


class _Collected:
    """Per-mission pieces gathered from every input, before they become tables."""

    def __init__(self) -> None:
        self.surf: dict[str, list[pd.DataFrame]] = {}
        self.sens: dict[str, list[pd.DataFrame]] = {}
        self.rejects: dict[str, list[dict]] = {}

    def add(self, mission: str, surf=None, sens=None, rejects=(), src: int | np.ndarray = 0) -> None:
        """``src``: the source of each row of ``surf`` / ``sens`` (one for all, or one per row)."""
        if surf is not None:
            self.surf.setdefault(mission, []).append(surf.assign(_src=src, _key=surf["surfacing_id"]))
        if sens is not None:
            self.sens.setdefault(mission, []).append(sens.assign(_src=src, _key=sens["surfacing_id"]))
        self.rejects.setdefault(mission, []).extend(rejects)


def _collect_logs(logs: list[Path], deployment: str, got: _Collected) -> None:
    """The Dockserver logs' surfacings, sensors and rejects, by mission (source ``_src``: the
    log's number in ``logs``, from 1; 0 is the binaries)."""
    records = [read_log(p, deployment) for p in logs]
    for lr in records:
        named = lr.missions()
        for r in lr.rejects:  # lines before the first MissionNum belong to the log's mission
            m = r["mission"] or (next(iter(named)) if len(named) == 1 else UNASSIGNED)
            got.add(m, rejects=[dict(r, mission=m)])
    surf, sens, surf_log, sens_log = log_frames(records, deployment)
    for mission, rows in surf.groupby("mission").indices.items():
        got.add(mission, surf=surf.iloc[rows], src=surf_log[rows] + 1)
    for mission, rows in sens.groupby("mission").indices.items():
        got.add(mission, sens=sens.iloc[rows], src=sens_log[rows] + 1)


def _mission_tables(mission: str, got: _Collected, series, deployment: str, rules: SurfacingRules,
                    start_current: tuple[float, float] | None = None, files: list[str] = (),
                    surfacings_only: bool = False) -> dict[str, pd.DataFrame | pa.Table]:
    """The partition tables of one mission: binary and dialog surfacings merged, time-ordered
    and renumbered, surfacings without a current of their own given the latest earlier one
    (``start_current``: what the glider held at the end of its previous mission); sensors
    pointed at the renumbered surfacings; segments; rejects; steering; navigation (an Arrow
    table: it is only written). ``files``: the binaries of ``series`` by index, relative to the
    archive root (NAVIGATION's ``source_file``)."""
    parts = got.surf.get(mission, [])
    binary = next((p for p in parts if (p["_src"] == 0).all()), pd.DataFrame())
    dialogs = pd.concat([p for p in parts if not (p["_src"] == 0).all()] or [pd.DataFrame()], ignore_index=True)
    sensors = pd.concat(got.sens.get(mission, []) or [empty_frame(SENSORS).assign(_src=0, _key=0)], ignore_index=True)
    src, key = sensors["_src"].to_numpy(np.int64, copy=True), sensors["_key"].to_numpy(np.int64, copy=True)
    sid = sensors["surfacing_id"].to_numpy(np.int64)
    if not dialogs.empty:
        dialogs, srej, keymap = merge_stays(dialogs, rules.min_dive_s)
        got.rejects.setdefault(mission, []).extend(srej)
        if len(keymap):  # sensor lines of a folded dialog belong to the stay it was folded into
            at = _lookup(src, key, keymap["_src"].to_numpy(np.int64), keymap["_key"].to_numpy(np.int64))
            moved = at >= 0
            src[moved] = keymap["_src_to"].to_numpy(np.int64)[at[moved]]
            key[moved] = keymap["_key_to"].to_numpy(np.int64)[at[moved]]
        dialogs = dialogs.sort_values("time_utc", kind="stable").reset_index(drop=True)
    both, mrej, merged = merge_dialogs(binary, dialogs)
    got.rejects.setdefault(mission, []).extend(mrej)
    s = order_surfacings(both) if not both.empty else empty_frame(SURFACINGS)
    if len(s):
        s["water_vx_mps"], s["water_vy_mps"], s["water_v_source"] = carry_forward(
            s["water_vx_mps"].to_numpy(float), s["water_vy_mps"].to_numpy(float),
            s["water_v_source"].to_numpy(object), start_current)
        s = finish_surfacings(s)
    if not both.empty:  # sensors point at the renumbered surfacings (merged dialogs: at what they merged into)
        new_id = np.empty(len(both), dtype=np.int64)
        new_id[np.argsort(both["time_utc"].to_numpy(), kind="stable")] = np.arange(len(both))
        k_src, k_key, k_new = both["_src"].to_numpy(np.int64), both["_key"].to_numpy(np.int64), new_id
        if merged:
            d = dialogs.loc[list(merged)]
            k_src = np.concatenate([k_src, d["_src"].to_numpy(np.int64)])
            k_key = np.concatenate([k_key, d["_key"].to_numpy(np.int64)])
            k_new = np.concatenate([k_new, new_id[list(merged.values())]])
        at = _lookup(src, key, k_src, k_key)
        sid = np.where((key >= 0) & (at >= 0), k_new[at], -1)
    if surfacings_only:  # a previous mission read for the current its glider held at the end
        return {SURFACINGS.name: s}
    seg = segments(s, series, rules) if len(s) > 1 else empty_frame(SEGMENTS)
    return {SURFACINGS.name: s, SEGMENTS.name: seg,
            REJECTS.name: _frame(REJECTS, got.rejects.get(mission, []), deployment=deployment),
            SENSORS.name: _frame(SENSORS, sensors.assign(surfacing_id=sid.astype(np.int32))),
            NAVIGATION.name: navigation(series, list(files), deployment, mission),
            STEERING.name: steering(series, seg, deployment, mission)}


def ingest(sources: Sequence[Path | str], deployment: str, out_dir: Path, cache_dirs: Sequence[Path | str] = (),
           missions: Collection[str] | None = None, rules: SurfacingRules = SurfacingRules(),
           root: Path | None = None, aggregate_tables: bool = True) -> IngestResult:
    """Ingest Slocum binaries, Dockserver logs and mission files into ``out_dir/deployment``.

    Parameters
    ----------
    sources : files and folders, any mix (see :func:`pipeline.ingest.files.discover`)
    deployment : deployment name (output folder)
    out_dir : output root
    cache_dirs : folders with .cac/.ccc caches; empty: search beside the data
    missions : only these missions (their partitions are rewritten, the others kept)
    rules : how fixes are grouped into surfacings
    root : the archive root that ``source_file`` is written relative to (recorded in each table's
        Parquet metadata, key ``glider_replay:archive_root``); default: the folder every source lies
        under. The driver passes the deployment's archive root, so one-mission ingests agree.
    aggregate_tables : rebuild the deployment tables afterwards (:func:`aggregate`). The driver
        says False: its mission tasks run side by side, and its aggregate stage follows them once
        (each of N tasks re-reading every partition made a deployment's ingest O(N^2)).

    Writes ``<table>/<mission>.parquet`` for surfacings, segments, rejects, sensors, navigation,
    ``waypoints.parquet`` / ``settings.parquet`` from the mission files (kept as they are when
    ``missions`` is given and no mission file is among the sources), then (``aggregate_tables``)
    :func:`aggregate`.
    Files needing a missing cache are rejects and are listed in ``IngestResult.missing_caches``
    (``missing_cache_error()``; the CLI exits with status 2 then).
    """
    dep_dir = Path(out_dir) / deployment
    layout = DeploymentLayout(dep_dir)
    root = Path(root) if root is not None else archive_root(sources)
    files = discover(sources)
    kinds = {p: classify(p) for p in files}
    slocum = [p for p in files if kinds[p] == "slocum"]
    of = {p: file_mission(p) or UNASSIGNED for p in slocum}
    previous = previous_missions(of.values())
    context: list[Path] = []  # the previous mission's files: the current the glider held when m began
    if missions is not None:
        before = {previous[m] for m in missions if m in previous} - set(missions)
        context = [p for p in slocum if of[p] in before]
        slocum = [p for p in slocum if of[p] in missions]
    dirs = find_cache_dirs(slocum + context, cache_dirs)
    res = IngestResult(dep_dir, cache_dirs=[str(d) for d in dirs])
    with CacheDir(dirs) as cache:
        read = read_binaries(slocum + context, cache)
    wanted = {str(p) for p in slocum}
    res.missing_caches = {c: fs for c, fs in read.missing.items() if any(f in wanted for f in fs)}
    got = _Collected()
    for r in read.rejects:
        if r["reason"].startswith("sensor-list cache"):
            r["reason"] += f" in {', '.join(res.cache_dirs) or '(no cache dir)'}; pass --cache-dir"
        got.add(r["mission"], rejects=[r])
    for mission, series in sorted(read.series.items()):
        sf, se, rj = binary_surfacings(series, read.files, deployment, mission, rules)
        got.add(mission, surf=sf, sens=se, rejects=rj)
    logs = [p for p in files if kinds[p] == "dockserver"]
    _collect_logs(logs, deployment, got)
    wpts, sets = [], []
    mission_files = [p for p in files if kinds[p] in ("mission_ma", "mission_mi")]
    for p in mission_files:
        w, st, rj = parse_mission_file(p, deployment)
        wpts.append(w)
        sets.append(st)
        got.add(UNASSIGNED, rejects=rj)
    res.n_files = len(slocum) + len(logs) + len(mission_files)
    todo = sorted(set(got.surf) | set(got.rejects) | set(got.sens), key=mission_order)
    previous.update(previous_missions(todo))
    built: dict[str, dict[str, pd.DataFrame]] = {}
    relative: dict[str, dict[str, pd.DataFrame]] = {}  # the fresh missions' tables as written
    nav_files = [relative_source(f, root) for f in read.files]  # NAVIGATION's many rows name these only
    with _Writes() as writes:  # each mission's tables are written while the next one is built
        for m in todo:  # in mission order: each mission starts with what the previous one ended with
            before = built.get(previous.get(m, ""), {}).get(SURFACINGS.name)
            start = tuple(before[["water_vx_mps", "water_vy_mps"]].iloc[-1]) if before is not None and len(before) else None
            built[m] = t = _mission_tables(m, got, read.series.get(m), deployment, rules, start, nav_files,
                                           surfacings_only=missions is not None and m not in missions)
            if missions is not None and m not in missions:
                continue
            relative[m] = {tab.name: t[tab.name] if tab is NAVIGATION else _relative(t[tab.name], root)
                           for tab in INGEST_PARTS}
            for tab in INGEST_PARTS:
                writes.submit(relative[m][tab.name], layout.part(tab, m), tab.schema, root)
            _count(res, m, t)
        if mission_files or missions is None:  # a one-mission ingest without mission files keeps them
            writes.submit(_relative(_frame(WAYPOINTS, pd.concat(wpts, ignore_index=True) if wpts else []), root),
                          layout.table(WAYPOINTS), WAYPOINTS.schema, root)
            writes.submit(_relative(_frame(SETTINGS, pd.concat(sets, ignore_index=True) if sets else []), root),
                          layout.table(SETTINGS), SETTINGS.schema, root)
    if aggregate_tables:
        _aggregate(layout, relative, root)
    _log_counts(res, relative, sum(len(w) for w in wpts), sum(len(s) for s in sets))
    return res


def _count(res: IngestResult, mission: str, tables: dict[str, pd.DataFrame]) -> None:
    """Add one fresh mission's rows to the counts of ``res``."""
    res.n_surfacings += len(tables[SURFACINGS.name])
    res.n_segments += len(tables[SEGMENTS.name])
    res.n_rejects += len(tables[REJECTS.name])
    res.n_rejected_files += int((tables[REJECTS.name]["kind"] == "file").sum())
    if mission != UNASSIGNED:
        res.missions.append(mission)


def _log_counts(res: IngestResult, fresh: dict[str, dict[str, pd.DataFrame]], n_waypoints: int,
                n_settings: int) -> None:
    if not res.missions:  # only mission files (.ma/.mi) and files of no mission: no surfacing to count
        log.info("ingest %s: %d mission files and files of no mission = %d read + %d rejected; %d waypoints, "
                 "%d settings, %d records rejected", res.deployment_dir.name, res.n_files,
                 res.n_files - res.n_rejected_files, res.n_rejected_files, n_waypoints, n_settings, res.n_rejects)
        return
    by_kind: dict[str, int] = {}
    for t in fresh.values():
        for kind, n in t[REJECTS.name]["kind"].value_counts().items():
            by_kind[kind] = by_kind.get(kind, 0) + int(n)
    log.info("ingest %s: %d input files = %d read + %d rejected; %d surfacings kept, %d surfacing records "
             "rejected (repeats / merged / no fix); %d fixes rejected; %d other records rejected; %d segments; "
             "%d missions", res.deployment_dir.name, res.n_files, res.n_files - res.n_rejected_files,
             res.n_rejected_files, res.n_surfacings, by_kind.get("surfacing", 0), by_kind.get("fix", 0),
             by_kind.get("record", 0), res.n_segments, len(res.missions))
    if res.missing_caches:
        log.warning("%s", res.missing_cache_error())


def _relative(df: pd.DataFrame, root: Path) -> pd.DataFrame:
    """``df`` with ``source_file`` relative to the archive ``root`` (absolute paths are machine-specific)."""
    if "source_file" not in df.columns or not len(df):
        return df
    codes, names = pd.factorize(df["source_file"].to_numpy(object))  # a few files, many rows: each path once
    rel = np.asarray([relative_source(n, root) if os.path.isabs(n) else n for n in names], dtype=object)
    return df.assign(source_file=rel[codes] if len(rel) else df["source_file"])


class _Writes:
    """Tables converted to Arrow at once, then written atomically in the background (Parquet
    encoding, fsync and rename release the GIL; converting in the background too made ingest
    slower, the threads fighting over the GIL) while the caller goes on; leaving the ``with``
    block waits for every write and raises the first error. A table with ``source_file`` records
    ``root`` as the archive root of its paths."""

    def __enter__(self) -> "_Writes":
        self._pool, self._futures = ThreadPoolExecutor(max_workers=4), []
        return self

    def submit(self, df: pd.DataFrame | pa.Table, path: Path, schema, root: Path | None) -> None:
        meta = {ARCHIVE_ROOT_KEY: str(root)} if root and "source_file" in schema.names else None
        self._futures.append(self._pool.submit(write_arrow, arrow_table(df, schema, meta, path), path))

    def __exit__(self, *exc) -> None:
        try:
            for f in self._futures:
                f.result()
        finally:
            self._pool.shutdown(wait=True, cancel_futures=True)


def aggregate(deployment_dir: Path) -> None:
    """Rebuild the deployment-level tables as the concatenation of the mission partitions
    (surfacings ordered in time); make sure waypoints / settings tables exist."""
    _aggregate(DeploymentLayout(deployment_dir), {}, None)


def _aggregate(layout: DeploymentLayout, fresh: dict[str, dict[str, pd.DataFrame]], root: Path | None) -> None:
    """:func:`aggregate`, taking the partitions just written (``fresh[mission][table]``, relative to
    ``root``) from memory. Partitions recorded under another root (the archive moved) are made
    relative to the one root of the deployment table."""
    jobs, recorded = [], []
    for table in _PARTS:
        parts = {m: (fresh[m][table.name], root) if m in fresh else (read_table(p), recorded_root(p))
                 for m, p in ((m, layout.part(table, m)) for m in sorted(set(layout.missions(table)) | set(fresh)))}
        roots = [Path(r) for _df, r in parts.values() if r is not None]
        common = Path(os.path.commonpath(roots)) if roots else root
        frames = [df if r is None or Path(r) == common else
                  df.assign(source_file=[relative_source(str(Path(r, s)), common) if s else s for s in df["source_file"]])
                  for df, r in parts.values() if len(df)]
        df = pd.concat(frames, ignore_index=True) if frames else empty_frame(table)
        if table is SURFACINGS and len(df):
            df = df.sort_values(["time_utc", "mission"], kind="stable").reset_index(drop=True)
        jobs.append((df, layout.table(table), table.schema, common))
        recorded += [common] if common is not None else []
    # an archive without mission files: empty tables, under the partitions' archive root too
    empty_root = Path(os.path.commonpath(recorded)) if recorded else root
    jobs += [(empty_frame(t), layout.table(t), t.schema, empty_root) for t in (WAYPOINTS, SETTINGS)
             if not layout.table(t).exists()]
    with _Writes() as writes:
        for job in jobs:
            writes.submit(*job)


__all__ = ["IngestResult", "aggregate", "ingest"]

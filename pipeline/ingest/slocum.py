"""Slocum binaries through dbdreader: one pass over the files, only the sensors ingest needs.

Every file is opened once with :class:`dbdreader.DBD` (which reads its header and sensor list)
and read once with a single ``DBD.get`` of the sensors it has (raw DDMM positions, bad positions
kept, so that the fix rules of :mod:`pipeline.ingest.build` can reject them with a reason).
Files that cannot be read become rejects with the decoder's reason; files whose sensor-list
cache is missing are collected (cache id -> files) for one :class:`MissingCacheError`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pipeline.ingest.files import UNASSIGNED, CacheDir, is_science, mission_from_full_filename, mission_from_name


#: engineering sensors read from flight files (.sbd .dbd .mbd and compressed); absent ones are NaN
ENG_SENSORS = (
    "m_gps_lat", "m_gps_lon", "m_gps_status", "m_gps_full_status",
    "c_wpt_lat", "c_wpt_lon", "m_water_vx", "m_water_vy",
    "m_lat", "m_lon", "m_depth", "m_pitch", "m_heading", "m_speed",
    # what the firmware did (pipeline.ingest.firmware): navigation state, switch, speed, arrivals
    "x_dr_state", "u_use_current_correction", "m_avg_speed", "x_hit_a_waypoint",
    "m_roll",  # navigation table only (pipeline.ingest.navigation)
    # the heading controller's command and frame (pipeline.ingest.steering)
    "c_heading", "m_x_lmc", "m_y_lmc", "c_wpt_x_lmc", "c_wpt_y_lmc",
)
#: science sensors read from science files (.tbd .ebd .nbd and compressed)
SCI_SENSORS = ("sci_water_pressure",)


#: one sensor's values over a mission: (time_s, value, file index), time-sorted
Series = tuple[np.ndarray, np.ndarray, np.ndarray]


@dataclass
class SlocumRead:
    """What :func:`read_binaries` got.

    ``series[mission][sensor]``: the sensor's updates over the mission's files as
    (time_s since 1970 UTC, raw value, index into ``files``), time-sorted; raw units (DDMM for
    positions, rad for angles, m, m/s, bar).
    """

    series: dict[str, dict[str, Series]] = field(default_factory=dict)
    files: list[str] = field(default_factory=list)
    rejects: list[dict] = field(default_factory=list)
    #: cache id -> files needing it
    missing: dict[str, list[str]] = field(default_factory=dict)


def _reject(path: Path, reason: str, mission: str | None = None) -> dict:
    return {"mission": mission or mission_from_name(path) or UNASSIGNED, "source_file": str(path),
            "position": "file", "kind": "file", "reason": reason}


def _readable_name(path: Path, cache_dir: Path) -> str:
    """dbdreader recognises lower-case extensions only: link upper-case names under the cache dir."""
    if path.suffix == path.suffix.lower():
        return str(path)
    link = cache_dir / "data" / (path.stem + path.suffix.lower())
    link.parent.mkdir(exist_ok=True)
    if not link.exists():
        link.symlink_to(path.resolve())
    return str(link)


def dbd_class(memo: dict[tuple[str, str], tuple[list, list]]) -> type:
    """A dbdreader.DBD that parses each factored sensor-list cache once (``memo``: (cache dir,
    cache id) -> (parameter list, all sensor names)): dbdreader re-parses the ~2000-line .cac
    for every file, the larger part of its time on sbd files."""
    import dbdreader
    from dbdreader.dbdreader import DBDHeader

    class SharedCacheDBD(dbdreader.DBD):
        def _read_header(self, cacheDir):
            try:
                header = DBDHeader()
                if header.read_header(self.fp) == 0 and header.factored == 1:
                    cid = header.info["sensor_list_crc"].lower()
                    known = memo.get((cacheDir, cid))
                    if known is not None:
                        header.info["parameter_list"] = known[1]
                        self.fp_binary_start = self.fp.tell()
                        return header.info, known[0], True, cid
            except Exception:
                pass  # dbdreader's own reading below gives the proper error
            info, parameter, found, cid = super()._read_header(cacheDir)
            if found and info.get("sensor_list_factored") == 1:
                memo[(cacheDir, cid)] = (parameter, info["parameter_list"])
            return info, parameter, found, cid

    return SharedCacheDBD


FileRead = tuple[dict[str, tuple[np.ndarray, np.ndarray]] | None, str, str | None, str | None]


def read_one(path: Path, cache_dir: Path, dbd_cls: type | None = None) -> FileRead:
    """Read one binary with the caches of ``cache_dir`` (``dbd_cls``: a :func:`dbd_class`, else
    plain dbdreader.DBD). Returns ({sensor: (time_s, value)} or None, mission, missing cache
    file name or None, reject reason or None)."""
    import dbdreader

    mission = mission_from_name(path)
    try:
        dbd = (dbd_cls or dbdreader.DBD)(_readable_name(path, cache_dir), cacheDir=str(cache_dir))
    except dbdreader.DbdError as exc:
        if exc.value == dbdreader.DBD_ERROR_CACHE_NOT_FOUND:
            cid = next(iter(exc.data.missing_cache_files))
            return None, mission or UNASSIGNED, f"{cid}.cac", f"sensor-list cache {cid}.cac not found"
        return None, mission or UNASSIGNED, None, f"dbdreader: {str(exc).strip() or exc.value}"
    except Exception as exc:  # truncated / garbage files fail inside the decoder
        return None, mission or UNASSIGNED, None, f"unreadable ({type(exc).__name__}: {exc})"
    mission = mission or mission_from_full_filename(dbd.headerInfo.get("full_filename", "")) or UNASSIGNED
    wanted = SCI_SENSORS if is_science(path) else ENG_SENSORS
    present = [s for s in wanted if s in dbd.parameterNames]
    if not present:
        return {}, mission, None, None
    try:
        got = dbd.get(*present, decimalLatLon=False, discardBadLatLon=False)
    except dbdreader.DbdError as exc:
        if exc.value == dbdreader.DBD_ERROR_NO_DATA_TO_INTERPOLATE_TO:
            return {}, mission, None, None
        return None, mission, None, f"dbdreader: {str(exc).strip() or exc.value}"
    except Exception as exc:
        return None, mission, None, f"unreadable data ({type(exc).__name__}: {exc})"
    finally:
        dbd.close()
    if len(present) == 1:
        got = [got]
    return dict(zip(present, got)), mission, None, None


def read_binaries(paths: Sequence[Path], cache: CacheDir) -> SlocumRead:
    """Read every Slocum binary of ``paths`` (one pass, the sensors of :data:`ENG_SENSORS` /
    :data:`SCI_SENSORS`). Unreadable files become rejects; missing caches are collected."""
    parts: dict[str, dict[str, list[tuple[np.ndarray, np.ndarray, int]]]] = {}
    out = SlocumRead()
    dbd_cls = dbd_class({})
    results = [read_one(p, cache.path, dbd_cls) for p in paths]
    for path, (cols, mission, missing, reason) in zip(paths, results):
        if missing is not None:
            out.missing.setdefault(missing, []).append(str(path))
        if cols is None:
            out.rejects.append(_reject(path, reason or "unreadable", mission))
            continue
        k = len(out.files)
        out.files.append(str(path))
        m = parts.setdefault(mission, {})
        for name, (t, v) in cols.items():
            if len(t):
                m.setdefault(name, []).append((t, v, k))
    for mission, sensors in parts.items():
        out.series[mission] = {}
        for name, chunks in sensors.items():
            t = np.concatenate([c[0] for c in chunks]).astype(float)
            v = np.concatenate([c[1] for c in chunks]).astype(float)
            f = np.concatenate([np.full(len(c[0]), c[2], dtype=np.int32) for c in chunks])
            o = np.argsort(t, kind="stable")
            out.series[mission][name] = (t[o], v[o], f[o])
    return out

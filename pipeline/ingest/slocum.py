"""Slocum binaries through dbdreader: one pass over the files, only the sensors ingest needs.

Every file is opened once with :class:`dbdreader.DBD` (which reads its header and sensor list)
and read once with a single ``DBD.get`` of the sensors it has (raw DDMM positions, bad positions
kept, so that the fix rules of :mod:`pipeline.ingest.build` can reject them with a reason).
Files that cannot be read become rejects with the decoder's reason; files whose sensor-list
cache is missing are collected (cache id -> files) for one :class:`MissingCacheError`.

Records are validated here, where they are decoded (:func:`check_cycles`, :func:`_validate`):
the file's cycle structure is walked (state bytes, the data they announce, then a ``d``
separator or the ``X`` end marker), so a truncated file or one whose structure breaks keeps the
cycles before the break and rejects the rest; a cycle whose ``m_present_time`` is not a time
between 1990 and 2100, and a value of absurd magnitude (:data:`MAX_ABS_VALUE`), are rejects with
the file and the cycle number. A header-only file is a file reject.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numba import njit

from pipeline.ingest.files import TIME_RANGE_S, UNASSIGNED, CacheDir, is_science, mission_from_full_filename, mission_from_name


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


#: a sensor value of at least this magnitude (or infinite) is not a measurement
MAX_ABS_VALUE = 1e30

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


def dbd_class(memo: dict[tuple[str, str, int], tuple[list, list]]) -> type:
    """A dbdreader.DBD that parses each sensor list once (``memo``: (cache dir, cache id,
    factored) -> (parameter list, all sensor names)): dbdreader re-parses the ~2000-line .cac of
    a factored file, or the same list carried in an unfactored one, for every file, the larger
    part of its time on sbd files. The list's CRC names it: an unfactored file with the CRC of an
    unfactored file read before carries that list, and its lines are skipped unparsed. Lists from
    .cac files and from the binaries are kept apart, so that a wrong .cac still fails its files."""
    import dbdreader
    from dbdreader.dbdreader import DBDHeader

    class SharedCacheDBD(dbdreader.DBD):
        def _read_header(self, cacheDir):
            try:
                header = DBDHeader()
                if header.read_header(self.fp) == 0 and header.factored in (0, 1):
                    cid = header.info["sensor_list_crc"].lower()
                    known = memo.get((cacheDir, cid, header.factored))
                    if known is not None:
                        if header.factored == 0 and not all(  # the list follows the header: skip it
                                self.fp.readline().startswith(b"s:") for _ in range(header.info["total_num_sensors"])):
                            raise ValueError("not a sensor line")  # a damaged list: dbdreader's reading names it
                        header.info["parameter_list"] = known[1]
                        self.fp_binary_start = self.fp.tell()
                        return header.info, known[0], True, cid
            except Exception:
                pass  # dbdreader's own reading below gives the proper error
            info, parameter, found, cid = super()._read_header(cacheDir)
            if found and info.get("sensor_list_factored") in (0, 1):
                memo[(cacheDir, cid, info["sensor_list_factored"])] = (parameter, info["parameter_list"])
            return info, parameter, found, cid

    return SharedCacheDBD


FileRead = tuple[dict[str, tuple[np.ndarray, np.ndarray]] | None, str, str | None, str | None, list[dict]]


@functools.lru_cache(maxsize=64)
def _chunk_table(n_state_bytes: int, byte_sizes: tuple[int, ...]) -> np.ndarray:
    """``[b, x]``: the data bytes announced by state byte ``b`` holding ``x`` (4 sensors of 2 bits
    each, most significant first; 2 = updated). One per sensor list (files of a mission share it)."""
    sizes = np.zeros(4 * n_state_bytes, dtype=np.int64)
    sizes[:len(byte_sizes)] = byte_sizes[:4 * n_state_bytes]
    updated = ((np.arange(256)[:, None] >> (6 - 2 * np.arange(4))) & 3) == 2  # (x, k)
    return sizes.reshape(n_state_bytes, 4) @ updated.T.astype(np.int64)


#: how :func:`_walk` stopped
_ENDED, _AT_END_MARK, _CUT_IN_STATE, _CUT_IN_CYCLE, _NO_SEPARATOR = range(5)


@njit(cache=True)
def _walk(data: np.ndarray, pos: int, lut: np.ndarray) -> tuple[int, int, int, int]:
    """The cycle walk of :func:`check_cycles`, compiled: (how it stopped, cycles, pos, end)."""
    size, n_state, n = data.size, lut.shape[0], 0
    while pos < size:
        if pos + n_state > size:
            return _CUT_IN_STATE, n, pos, 0
        c = 0
        for b in range(n_state):
            c += lut[b, data[pos + b]]
        end = pos + n_state + c
        if end > size:
            return _CUT_IN_CYCLE, n, pos, end
        if end == size or data[end] == 0x58:  # end of file, or 'X': end of data
            return _AT_END_MARK, n + 1, pos, end
        if data[end] != 0x64:  # 'd'
            return _NO_SEPARATOR, n, pos, end
        pos, n = end + 1, n + 1
    return _ENDED, n, pos, 0


def check_cycles(data: bytes, start: int, n_state_bytes: int, byte_sizes: Sequence[int]) -> tuple[int, str | None]:
    """Walk the data cycles of a decoded Slocum binary (``data``: its bytes, ``start``: where the
    binary part begins, i.e. the 17-byte known cycle).

    Returns
    -------
    (n_good, why)
        The number of data cycles (0-based, the initial one included) that end where a ``d``
        separator, the ``X`` end marker or the end of the file follows, and None; or, when the
        walk stops early, why (truncated inside a cycle, or no separator after a cycle: the
        structure is corrupt from there on). Linear in the file size (compiled: about 1 ns a byte).
    """
    size, pos = len(data), start + 17
    if size < pos:
        return 0, f"truncated inside the known cycle (file of {size} bytes)"
    how, n, pos, end = _walk(np.frombuffer(data, dtype=np.uint8), pos, _chunk_table(n_state_bytes, tuple(byte_sizes)))
    if how == _CUT_IN_STATE:
        return n, f"truncated: the file ends inside the state bytes of cycle {n} (byte {pos} of {size})"
    if how == _CUT_IN_CYCLE:
        return n, f"truncated: the file ends inside cycle {n} (it needs bytes {pos}..{end}, the file has {size})"
    if how == _NO_SEPARATOR:
        return n, (f"corrupt: no cycle separator after cycle {n} (byte {end} is {data[end]:#04x}, "
                   "not 'd' or 'X'); the cycles from there on do not parse")
    return n, None


def _file_bytes(name: str) -> bytes:
    from dbdreader.decompress import Decompressor, is_compressed

    if is_compressed(name):
        with Decompressor(name) as d:
            return d.decompress()
    return Path(name).read_bytes()


#: why a file whose one data cycle is the initial one gives no records
ONLY_INITIAL_CYCLE = ("the only data cycle is the initial one, which repeats the previous file's last values "
                      "(skipped, as dbdreader does): no new records")


def _record_reject(path: Path, mission: str, cycle: int, why: str) -> dict:
    return {"mission": mission, "source_file": str(path), "position": f"cycle {cycle}", "kind": "record", "reason": why}


def _validate(path: Path, mission: str, t: np.ndarray, cols: dict[str, np.ndarray], skip: int, n_good: int,
              broken: str | None) -> tuple[dict[str, tuple[np.ndarray, np.ndarray]], list[dict]]:
    """Per-cycle arrays (``t``: m_present_time of each cycle read, ``cols``: the sensors' values,
    NaN where not updated; row i is cycle i + ``skip``) -> each sensor's (time_s, value) updates
    of the valid cycles, and a reject dict per rejected cycle (structure, time, value)."""
    cycle = np.arange(len(t)) + skip
    rejects: list[dict] = []

    def rej(c: int, why: str) -> None:
        rejects.append(_record_reject(path, mission, c, why))

    lo, hi = TIME_RANGE_S
    parsed = cycle < n_good
    t_ok = np.isfinite(t) & (t >= lo) & (t < hi)
    bad_value = {name: (np.isinf(v) | (np.abs(np.nan_to_num(v)) >= MAX_ABS_VALUE)) & parsed & t_ok
                 for name, v in cols.items()}
    for i in np.flatnonzero(~parsed):
        rej(int(cycle[i]), broken or "beyond the parsed cycles")
    for i in np.flatnonzero(parsed & ~t_ok):
        rej(int(cycle[i]), f"m_present_time {float(t[i])!r} s is not a time between 1990 and 2100 (corrupt record)")
    for i in np.flatnonzero(np.logical_or.reduce([b for b in bad_value.values()] or [np.zeros(len(t), bool)])):
        names = ", ".join(f"{n} = {cols[n][i]:g}" for n, b in bad_value.items() if b[i])
        rej(int(cycle[i]), f"{names}: not a value a sensor records (|value| >= {MAX_ABS_VALUE:g}); value dropped")
    if skip and n_good == skip and len(t) == 0:
        rej(0, ONLY_INITIAL_CYCLE)
    if broken and n_good > 0 and not (~parsed).any():  # the partial last cycle was not decoded at all
        rej(n_good, broken)
    out = {}
    for name, v in cols.items():
        keep = parsed & t_ok & np.isfinite(v) & ~bad_value[name]
        out[name] = (t[keep], v[keep])
    return out, rejects


def _get(dbd, sensors: list[str], *, every_cycle: bool) -> list:
    """dbdreader's (time_s, value) per sensor: its updates, or (``every_cycle``) every cycle's
    row with NaN where the sensor was not updated."""
    got = dbd.get(*sensors, decimalLatLon=False, discardBadLatLon=False, return_nans=every_cycle)
    return [got] if len(sensors) == 1 else list(got)


def _sane(t: np.ndarray, v: np.ndarray) -> bool:
    """Every time in :data:`TIME_RANGE_S` and no value of absurd magnitude (NaN values pass)."""
    t, v = np.asarray(t, float), np.asarray(v, float)
    return bool(((t >= TIME_RANGE_S[0]) & (t < TIME_RANGE_S[1])).all()
                and not (np.abs(v) >= MAX_ABS_VALUE).any())


def read_one(path: Path, cache_dir: Path, dbd_cls: type | None = None) -> FileRead:
    """Read and validate one binary with the caches of ``cache_dir`` (``dbd_cls``: a
    :func:`dbd_class`, else plain dbdreader.DBD). Returns ({sensor: (time_s, value)} or None,
    mission, missing cache file name or None, file reject reason or None, record rejects)."""
    import dbdreader

    mission = mission_from_name(path)
    try:
        dbd = (dbd_cls or dbdreader.DBD)(_readable_name(path, cache_dir), cacheDir=str(cache_dir))
    except dbdreader.DbdError as exc:
        if exc.value == dbdreader.DBD_ERROR_CACHE_NOT_FOUND:
            cid = next(iter(exc.data.missing_cache_files))
            return None, mission or UNASSIGNED, f"{cid}.cac", f"sensor-list cache {cid}.cac not found", []
        return None, mission or UNASSIGNED, None, f"dbdreader: {str(exc).strip() or exc.value}", []
    except Exception as exc:  # truncated / garbage files fail inside the decoder
        return None, mission or UNASSIGNED, None, f"unreadable ({type(exc).__name__}: {exc})", []
    mission = mission or mission_from_full_filename(dbd.headerInfo.get("full_filename", "")) or UNASSIGNED
    wanted = SCI_SENSORS if is_science(path) else ENG_SENSORS
    present = [s for s in wanted if s in dbd.parameterNames]
    try:
        n_good, broken = check_cycles(_file_bytes(dbd.filename), dbd.fp_binary_start, dbd.n_state_bytes,
                                      dbd.byteSizes)
        if n_good == 0:
            if broken is None or broken.startswith("truncated inside the known cycle"):
                return None, mission, None, "header only: no data cycle after the header", []
            if broken.startswith("truncated"):
                return None, mission, None, f"no complete data cycle: {broken}", []
            return None, mission, None, (f"no data cycle parses ({broken}); when every file using it fails so, the "
                                         f"sensor-list cache {dbd.cacheID}.cac is wrong or damaged for these files"), []
        if not present:
            return {}, mission, None, None, []
        if n_good == 1 and broken is None and dbd.skip_initial_line:  # dbdreader skips that cycle: nothing to get
            return {}, mission, None, None, [_record_reject(path, mission, 0, ONLY_INITIAL_CYCLE)]
        got = _get(dbd, present, every_cycle=False)
        if broken is None and n_good > 1 and all(_sane(t, v) for t, v in got):  # the usual case: all valid
            return {name: (np.asarray(t, float), np.asarray(v, float)) for name, (t, v) in zip(present, got)}, \
                mission, None, None, []
        got = _get(dbd, present, every_cycle=True)  # something to reject: align the sensors by cycle
    except dbdreader.DbdError as exc:
        if exc.value == dbdreader.DBD_ERROR_NO_DATA_TO_INTERPOLATE_TO:
            return {}, mission, None, None, []
        return None, mission, None, f"dbdreader: {str(exc).strip() or exc.value}", []
    except Exception as exc:
        return None, mission, None, f"unreadable data ({type(exc).__name__}: {exc})", []
    finally:
        dbd.close()
    t = np.asarray(got[0][0], float)
    cols = {name: np.asarray(v, float) for name, (_, v) in zip(present, got)}
    series, rejects = _validate(path, mission, t, cols, 1 if dbd.skip_initial_line else 0, n_good, broken)
    return series, mission, None, None, rejects


def read_binaries(paths: Sequence[Path], cache: CacheDir) -> SlocumRead:
    """Read every Slocum binary of ``paths`` (one pass, the sensors of :data:`ENG_SENSORS` /
    :data:`SCI_SENSORS`). Unreadable files become rejects; missing caches are collected."""
    parts: dict[str, dict[str, list[tuple[np.ndarray, np.ndarray, int]]]] = {}
    out = SlocumRead()
    dbd_cls = dbd_class({})
    results = [read_one(p, cache.path, dbd_cls) for p in paths]
    for path, (cols, mission, missing, reason, record_rejects) in zip(paths, results):
        out.rejects += record_rejects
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

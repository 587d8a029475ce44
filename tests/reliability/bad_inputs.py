"""A generator of bad inputs: each case writes one hostile file (or change) into a copy of a real
archive and says what ingest must make of it (the reject it gives, with its kind and reason).

The base archive is a real one: ramses-20170905T1728 (Slocum sbd/tbd, 25 surfacings) and the
rusalka Dockserver log of ``../shared/data``. Binary cases edit a real file's bytes where the
format puts them (a cycle's ``m_present_time``, a sensor value), found by walking the file's
cycles with dbdreader's own header reading.
"""

from __future__ import annotations

import random
import shutil
import struct
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from tests.conftest import SHARED_DATA, SLOCUM

RAMSES = SLOCUM / "gutils_mod" / "real" / "binary" / "ramses-20170905T1728"
CAC = SLOCUM / "gutils_mod" / "real" / "cac"
RUSALKA_LOG = SHARED_DATA / "dockserver" / "rusalka_modem_20120719T154158.log"
#: the binary every Slocum case damages (one mission's sbd with about 200 cycles and a surfacing)
VICTIM = "ramses-2017-247-6-0.sbd"


@dataclass(frozen=True)
class Case:
    """One bad input: ``make(archive)`` writes it into ``archive`` and returns the damaged file;
    ingest must give a reject of ``kind`` for that file whose reason matches ``reason``."""

    name: str
    klass: str
    make: Callable[[Path], Path]
    kind: str
    reason: str
    #: the damage is to something every file needs (a cache): all of them are rejects
    costs_all: bool = False


def base_archive(dest: Path) -> Path:
    """A copy of the real archive (Slocum binaries + the Dockserver log) in ``dest``."""
    dest.mkdir(parents=True, exist_ok=True)
    for p in RAMSES.iterdir():
        shutil.copyfile(p, dest / p.name)
    shutil.copyfile(RUSALKA_LOG, dest / RUSALKA_LOG.name)
    return dest


def _cycle_offsets(path: Path, sensor: str) -> tuple[list[int | None], str, int]:
    """Byte offset of ``sensor``'s value in every cycle of a Slocum binary (None when not updated
    in that cycle), the byte order and the value's size; walks the cycles as the format defines."""
    import dbdreader

    d = dbdreader.DBD(str(path), cacheDir=str(CAC))
    nsb, sizes, start, names = d.n_state_bytes, d.byteSizes, d.fp_binary_start, d.parameterNames
    d.close()
    idx = list(names).index(sensor)
    data = path.read_bytes()
    order = "<" if struct.unpack_from("<H", data, start + 2)[0] == 0x1234 else ">"
    pos, out = start + 17, []
    while pos + nsb <= len(data):
        fields = [(data[pos + i // 4] >> (6 - 2 * (i % 4))) & 3 for i in range(len(sizes))]
        updated = [i for i, f in enumerate(fields) if f == 2]
        off = pos + nsb
        out.append(off + sum(sizes[i] for i in updated if i < idx) if idx in updated else None)
        pos = off + sum(sizes[i] for i in updated)
        if pos >= len(data) or data[pos] != ord("d"):
            break
        pos += 1
    return out, order, sizes[idx]


def _edit(change: Callable[[Path, bytes], bytes]) -> Callable[[Path], Path]:
    """A case that rewrites the victim binary's bytes with ``change(path, data)``."""
    def make(archive: Path) -> Path:
        p = archive / VICTIM
        p.write_bytes(change(p, p.read_bytes()))
        return p
    return make


def _set_value(sensor: str, cycle: int, value: float) -> Callable[[Path], Path]:
    def change(p: Path, data: bytes) -> bytes:
        offsets, order, size = _cycle_offsets(p, sensor)
        b = bytearray(data)
        struct.pack_into(order + {4: "f", 8: "d"}[size], b, offsets[cycle], value)
        return bytes(b)
    return _edit(change)


def _flip(seed: int) -> Callable[[Path], Path]:
    def change(_p: Path, data: bytes) -> bytes:
        b, rnd = bytearray(data), random.Random(seed)
        for _ in range(200):  # in the body, after the header
            b[rnd.randrange(len(b) // 3, len(b))] = rnd.randrange(256)
        return bytes(b)
    return _edit(change)


def _cut(fraction: float) -> Callable[[Path], Path]:
    return _edit(lambda _p, data: data[: int(len(data) * fraction)])


def _keep_header(_p: Path, data: bytes) -> bytes:
    lines = data.split(b"\n")
    n = int(next(x for x in lines if x.startswith(b"num_ascii_tags")).split(b":")[1])
    return b"\n".join(lines[:n]) + b"\n"


_header_only = _edit(_keep_header)


def _write(name: str, data: bytes) -> Callable[[Path], Path]:
    def make(archive: Path) -> Path:
        p = archive / name
        p.write_bytes(data)
        return p
    return make


def _log_edit(old: bytes, new: bytes) -> Callable[[Path], Path]:
    def make(archive: Path) -> Path:
        p = archive / RUSALKA_LOG.name
        text = p.read_bytes()
        assert old in text, old
        p.write_bytes(text.replace(old, new, 1))
        return p
    return make


def _wrong_cache(archive: Path) -> Path:
    """A copy of the caches in ``archive/cac`` whose sensor list for the victim's cache id says
    c_wpt_lat takes 4 bytes instead of 8 (a cache of another sensor list under the same id)."""
    import dbdreader

    cac = archive / "cac"
    shutil.copytree(CAC, cac)
    d = dbdreader.DBD(str(archive / VICTIM), cacheDir=str(CAC))
    p = cac / f"{d.cacheID}.cac"
    d.close()
    p.chmod(0o644)
    text = p.read_text()
    assert " 8 c_wpt_lat " in text
    p.write_text(text.replace(" 8 c_wpt_lat ", " 4 c_wpt_lat ", 1))
    return archive / VICTIM


_RANDOM = bytes(random.Random(3).randrange(256) for _ in range(4096))

CASES: list[Case] = [
    Case("sbd-flipped-bytes-1", "corrupt binary", _flip(1), "record", r"corrupt|not a time|not a value"),
    Case("sbd-flipped-bytes-2", "corrupt binary", _flip(2), "record", r"corrupt|not a time|not a value"),
    Case("sbd-flipped-bytes-3", "corrupt binary", _flip(3), "record", r"corrupt|not a time|not a value"),
    Case("sbd-time-1e300", "absurd time", _set_value("m_present_time", 5, 1e300), "record",
         r"m_present_time 1e\+300 s is not a time between 1990 and 2100"),
    Case("sbd-time-nan", "absurd time", _set_value("m_present_time", 6, float("nan")), "record",
         r"m_present_time nan s is not a time"),
    Case("sbd-time-year-1900", "absurd time", _set_value("m_present_time", 7, -2.2e9), "record",
         r"not a time between 1990 and 2100"),
    Case("sbd-depth-1e35", "absurd value", _set_value("m_depth", 8, 1e35), "record",
         r"m_depth = 1e\+35: not a value a sensor records"),
    Case("sbd-cut-in-half", "truncated", _cut(0.5), "record", r"truncated: the file ends inside cycle"),
    Case("sbd-cut-in-first-cycle", "truncated", _cut(0.1), "file", r"no complete data cycle: truncated"),
    Case("sbd-header-only", "header only", _header_only, "file", r"header only: no data cycle"),
    Case("sbd-empty", "empty", _write("ramses-2017-250-0-0.sbd", b""), "file", r"."),
    Case("sbd-random-bytes", "unreadable", _write("ramses-2017-250-0-1.sbd", _RANDOM), "file", r"."),
    Case("cac-wrong-sensor-sizes", "wrong cache", _wrong_cache, "file", r"sensor-list cache \w+\.cac is wrong",
         costs_all=True),
    Case("log-curr-time-2300", "absurd time", _log_edit(b"Jul 19 15:41:50 2012", b"Jul 19 15:41:50 2300"),
         "record", r"Curr Time .* is not between 1990 and 2100"),
    Case("log-curr-time-0001", "absurd time", _log_edit(b"Jul 19 15:41:50 2012", b"Jul 19 15:41:50 0001"),
         "record", r"Curr Time .* is not between 1990 and 2100"),
    Case("log-fix-age-1e15", "absurd age", _log_edit(b"54.489 secs ago", b"1e15 secs ago"), "fix",
         r"fix age 1e\+15 s puts the fix before 1990"),
    Case("log-sensor-age-1e15", "absurd age", _log_edit(b"56.085 secs ago", b"1e15 secs ago"), "record",
         r"age 1e\+15 s puts the update before 1990"),
    Case("log-gps-30000-digits", "huge number", _log_edit(b"GPS Location:  3330.319 N", b"GPS Location:  " + b"1" * 30000 + b" N"), "fix",
         r"not a DDMM position on Earth"),
    Case("log-sensor-30000-digits", "huge number", _log_edit(b"=13.0056513455484 ", b"=" + b"9" * 30000 + b"x "),
         "record", r"malformed sensor line"),
    Case("log-empty", "empty", _write("empty.log", b""), "file", r"empty file"),
    Case("log-random-bytes", "unreadable", _write("noise.log", _RANDOM), "file", r"not a Dockserver log"),
    Case("ma-random-bytes", "unreadable", _write("goto_l10.ma", _RANDOM), "file", r"not a Slocum mission file"),
    Case("mi-empty", "empty", _write("lastgasp.mi", b""), "file", r"empty file"),
]

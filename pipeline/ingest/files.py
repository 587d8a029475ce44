"""Input discovery: which files an ingest reads, what kind each is, which mission it belongs to,
and where the Slocum sensor-list caches are.

Missions are ``<glider>-<year>-<yday>-<mission>`` (the Slocum file name
``<glider>-<year>-<yday>-<mission>-<segment>.<ext>`` without its segment). 8.3 names such as
``01600000.dcd`` carry no mission: it is read from the binary header's ``full_filename``.
"""

from __future__ import annotations

import os
import re
import shutil
import tempfile
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from pipeline.errors import IngestError
from pipeline.layout import UNASSIGNED
from pipeline.types import SourceKind

#: Slocum binary extensions (lower case): engineering (flight) and science files, plain and compressed
ENG_EXT = frozenset({"sbd", "dbd", "mbd", "scd", "dcd", "mcd"})
SCI_EXT = frozenset({"tbd", "ebd", "nbd", "tcd", "ecd", "ncd"})
SLOCUM_EXT = ENG_EXT | SCI_EXT
CACHE_EXT = frozenset({"cac", "ccc"})

#: mission key of deployment-level files (.ma / .mi); files of no mission are under ``UNASSIGNED``
DEPLOYMENT_KEY = ""

_LONG_NAME = re.compile(r"^(?P<mission>[A-Za-z0-9_][A-Za-z0-9_\-]*-\d{4}-\d{1,3}-\d+)-\d+$")
_MISSION_NUM = re.compile(r"(?<![A-Za-z0-9_\-])([A-Za-z0-9_][A-Za-z0-9_\-]*-\d{4}-\d{1,3}-\d+)(?:-\d+)?")
#: record times outside [1990-01-01, 2100-01-01) UTC (s since 1970) are corrupt, in every input
TIME_RANGE_S = (631152000.0, 4102444800.0)
#: a number in a text record: unambiguous, so that matching is linear in the line's length
NUMBER_RE = r"[-+]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?"
#: directories, relative to a data file's folder, searched for caches when none are given
CACHE_NEIGHBOURS = (".", "cac", "cache", "../cac", "../cache", "../../cac", "../../cache")


def utc_from_s(seconds) -> pd.DatetimeIndex:
    """s since 1970 -> UTC timestamps; NaN or a time pandas cannot hold (outside 1677..2262) is
    NaT, never an overflow (the readers reject records outside :data:`TIME_RANGE_S` first)."""
    s = np.asarray(seconds, float)
    ok = np.isfinite(s) & (np.abs(s) < 9.2e9)
    ns = np.where(ok, np.round(np.where(ok, s, 0.0) * 1e9), float(np.iinfo(np.int64).min))
    return pd.DatetimeIndex(ns.astype("int64").view("datetime64[ns]"), tz="UTC")  # int64 min is NaT


def classify(path: Path) -> SourceKind | None:
    """Kind of an input file from its extension (case-insensitive); None for files ingest ignores."""
    name = path.name.lower()
    ext = name.rsplit(".", 1)[-1] if "." in name else ""
    if ext in SLOCUM_EXT:
        return "slocum"
    if ext == "log":
        return "dockserver"
    if ext == "ma" or name == "goto_list":
        return "mission_ma"
    if ext == "mi":
        return "mission_mi"
    if ext in CACHE_EXT:
        return "cache"
    return None


def is_science(path: Path) -> bool:
    """True for Slocum science-computer files (.tbd .ebd .nbd and compressed forms)."""
    return path.suffix.lower().lstrip(".") in SCI_EXT


def discover(sources: Sequence[Path | str]) -> list[Path]:
    """Every input file under ``sources`` (files, or directories searched recursively) that ingest
    reads: Slocum binaries, Dockserver logs and mission files (caches are found separately).

    Parameters
    ----------
    sources : sequence of path
        Files and directories, in any mix.

    Returns
    -------
    list of Path
        Sorted, de-duplicated absolute paths (symbolic links are kept as named).

    Raises
    ------
    IngestError
        When a source does not exist.
    """
    found: set[Path] = set()
    for src in map(Path, sources):
        if src.is_dir():
            for root, _dirs, names in os.walk(src):
                for n in names:
                    p = Path(root) / n
                    if classify(p) not in (None, "cache"):
                        found.add(Path(os.path.abspath(p)))
        elif src.is_file():
            if classify(src) not in (None, "cache"):
                found.add(Path(os.path.abspath(src)))
        else:
            raise IngestError(f"{src}: no such file or directory; pass existing files or folders as SOURCE")
    return sorted(found, key=lambda p: p.parts)  # Path order, without Path's slow comparisons


def archive_root(sources: Sequence[Path | str]) -> Path:
    """The one folder that every source lies under (a folder source itself, a file source's
    folder): the root that tables' ``source_file`` paths are written relative to."""
    dirs = [os.path.abspath(s) if Path(s).is_dir() else os.path.dirname(os.path.abspath(s)) for s in sources]
    return Path(os.path.commonpath(dirs)) if dirs else Path(os.getcwd())


def relative_source(path: str, root: Path) -> str:
    """``path`` relative to the archive ``root``, with ``/`` separators ("" stays "")."""
    return os.path.relpath(path, root).replace(os.sep, "/") if path else path


def mission_from_name(path: Path) -> str | None:
    """Mission id from a long Slocum file name (``modena-2016-252-7-1.sbd`` -> ``modena-2016-252-7``)."""
    m = _LONG_NAME.match(path.name.rsplit(".", 1)[0])
    return m.group("mission") if m else None


def mission_from_full_filename(full_filename: str) -> str | None:
    """Mission id from a header's ``full_filename`` or a dialog's ``MissionNum`` (segment dropped)."""
    m = _MISSION_NUM.search(full_filename.strip())
    return m.group(1) if m else None


def glider_of(mission: str) -> str:
    """Glider name: the mission id's prefix."""
    return mission.rsplit("-", 3)[0] if mission.count("-") >= 3 else mission


def mission_order(mission: str) -> tuple[str, int, int, int]:
    """Sort key of a mission id: glider, then year, day of year and mission number (ids that do
    not have that shape sort first)."""
    parts = mission.rsplit("-", 3)
    if len(parts) == 4 and all(p.isdigit() for p in parts[1:]):
        return parts[0], int(parts[1]), int(parts[2]), int(parts[3])
    return mission, -1, -1, -1


def previous_missions(missions: Iterable[str]) -> dict[str, str]:
    """Each mission's predecessor of the same glider (the current a glider holds is carried from
    it, docs/ingest.md); missions that are the first of their glider are left out."""
    ordered = sorted({m for m in missions if m and m != UNASSIGNED}, key=mission_order)
    return {b: a for a, b in zip(ordered, ordered[1:]) if glider_of(a) == glider_of(b)}


def read_header(path: Path) -> dict[str, str]:
    """The ASCII header of a Slocum binary (plain or compressed) as a dict of strings.

    Raises
    ------
    IngestError
        When the file has no readable Slocum header (empty, stub, garbage).
    """
    from dbdreader import decompress

    info: dict[str, str] = {}
    try:
        opener = decompress.CompressedFile if _is_compressed(path) else (lambda p: open(p, "rb"))
        with opener(str(path)) as fp:
            n_tags = None
            for i in range(64):
                line = fp.readline()
                if not line:
                    break
                key, _, value = line.decode("ascii").rstrip().partition(":")
                if i == 0 and key != "dbd_label":
                    break
                info[key] = value.strip()
                if key == "num_ascii_tags":
                    n_tags = int(value)
                if n_tags is not None and len(info) >= n_tags:
                    break
    except Exception as exc:  # the decoder's reason goes to the caller's reject
        raise IngestError(f"{path}: unreadable Slocum header ({type(exc).__name__}: {exc})") from exc
    if "dbd_label" not in info:
        raise IngestError(f"{path}: not a Slocum binary (no dbd_label header line)")
    return info


def _is_compressed(path: Path) -> bool:
    return re.fullmatch(r"\.[demnst]c[dg]", path.suffix.lower()) is not None


def file_mission(path: Path, header: dict[str, str] | None = None) -> str | None:
    """Mission of a Slocum binary: its long name, else its header's ``full_filename``."""
    m = mission_from_name(path)
    if m is not None:
        return m
    if header is None:
        try:
            header = read_header(path)
        except IngestError:
            return None
    return mission_from_full_filename(header.get("full_filename", ""))


def group_by_mission(sources: Sequence[Path | str], cache_dirs: Sequence[Path | str] = ()) -> dict[str, list[Path]]:
    """Group the input files by mission, cheaply (file names; headers only for 8.3 names;
    the first ``MissionNum:`` / ``Vehicle Name`` of a Dockserver log).

    Mission files (.ma / .mi) are under the key ``""`` (deployment level); files whose mission
    cannot be told are under ``UNASSIGNED``. ``cache_dirs`` is accepted for symmetry with
    :func:`pipeline.ingest.ingest` (headers are plain text and need no cache).
    """
    from pipeline.ingest.dockserver import log_missions

    groups: dict[str, list[Path]] = {}
    for p in discover(sources):
        kind = classify(p)
        if kind in ("mission_ma", "mission_mi"):
            keys = [DEPLOYMENT_KEY]
        elif kind == "dockserver":
            keys = log_missions(p) or [UNASSIGNED]
        else:
            keys = [file_mission(p) or UNASSIGNED]
        for k in keys:
            groups.setdefault(k, []).append(p)
    return dict(sorted(groups.items()))


def find_cache_dirs(files: Iterable[Path], cache_dirs: Sequence[Path | str] = ()) -> list[Path]:
    """Cache folders to search: ``cache_dirs`` when given (each must exist), else the folders
    beside the data (``.``, ``cac/``, ``cache/``, ``../cac`` ... of every data file's folder)."""
    if cache_dirs:
        dirs = [Path(d) for d in cache_dirs]
        for d in dirs:
            if not d.is_dir():
                raise IngestError(f"--cache-dir {d}: not a directory; pass the folder holding the .cac/.ccc files")
        return dirs
    seen: dict[Path, None] = {}
    for parent in sorted({f.parent for f in files}):
        for rel in CACHE_NEIGHBOURS:
            d = (parent / rel).resolve()
            if d.is_dir():
                seen.setdefault(d, None)
    return list(seen)


class CacheDir:
    """A private, writable folder holding every cache of ``dirs`` under its lower-case name
    (links to .cac files, decompressed .ccc files): dbdreader reads one folder, lower-case
    names, and writes the sensor list of unfactored files into it. Use as a context manager."""

    def __init__(self, dirs: Sequence[Path]):
        self.dirs = list(dirs)
        self.path = Path(tempfile.mkdtemp(prefix="glider-replay-cac-"))
        from dbdreader import decompress

        for d in self.dirs:
            for f in sorted(d.iterdir()):
                ext = f.suffix.lower()
                target = self.path / (f.stem.lower() + ".cac")
                if ext == ".cac" and not target.exists():
                    target.symlink_to(f.resolve())
                elif ext == ".ccc" and not target.exists():
                    try:
                        with decompress.Decompressor(str(f)) as dc, open(target, "wb") as out:
                            for block in dc.decompressed_blocks():
                                out.write(block)
                    except Exception:
                        target.unlink(missing_ok=True)  # an unreadable .ccc counts as missing

    def __enter__(self) -> CacheDir:
        return self

    def __exit__(self, *exc) -> None:
        shutil.rmtree(self.path, ignore_errors=True)

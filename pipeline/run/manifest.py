"""The deployment manifest (``DIR/<deployment>/manifest.json``): what each stage of each mission
was computed from and what it wrote, so a re-run recomputes only what is stale.

An entry's ``key`` is the SHA-256 of its input files' contents, its parameters, the code version
of the stage (SHA-256 of the source files of the packages it runs, see :data:`STAGE_CODE`) and the
versions of the tools that shape its outputs (:data:`STAGE_TOOLS`). A stage is fresh when its
entry succeeded, its key is unchanged and every output it recorded is still there with the same
content, verified by hashing it again at every run (outputs are never trusted by their mtime).
Input files are hashed by content; their hashes are cached by ``(size, mtime_ns)`` in
``DIR/<deployment>/.hashcache.json`` so a no-op run reads only the outputs (``touch`` costs one
re-hash and changes nothing). Only the driver writes these files, atomically (:mod:`pipeline.io`).
"""

from __future__ import annotations

import functools
import hashlib
import importlib.metadata
import json
import os
import time
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from pipeline.io import digest_json as digest
from pipeline.io import read_json, sha256_file, write_json
from pipeline.layout import DeploymentLayout

PACKAGE = Path(__file__).resolve().parents[1]
#: shared modules every stage's code version includes
CORE = ("__init__.py", "types.py", "errors.py", "config.py", "schema.py", "geo.py", "io.py", "layout.py")
#: sub-packages of ``pipeline`` whose source makes up each stage's code version
STAGE_CODE: dict[str, tuple[str, ...]] = {
    "simulate": ("sim", "ocean", "replay", "glider"),
    "ingest": ("ingest",),
    "aggregate": ("ingest",),
    "forecast": ("aiming",),
    "fetch": ("ocean",),
    "replay": ("replay", "ocean", "glider", "aiming"),
    "report": ("reports", "replay", "aiming"),
    "export": ("export", "aiming"),
    "og1": ("export",),
    "verify": ("export",),
}
#: distributions whose versions shape each stage's outputs
STAGE_TOOLS: dict[str, tuple[str, ...]] = {
    "simulate": ("numpy", "netCDF4", "pyproj"),
    "ingest": ("dbdreader", "numpy", "pandas", "pyarrow"),
    "aggregate": ("pandas", "pyarrow"),
    "forecast": ("numpy", "pandas", "pyarrow"),
    "fetch": ("xarray", "netCDF4", "numpy"),
    "replay": ("numpy", "scipy", "numba", "pyproj", "pandas", "pyarrow"),
    "report": ("pandas", "matplotlib"),
    "export": ("rerun-sdk", "foxglove-sdk", "mcap"),
    "og1": ("netCDF4", "pandas"),
    "verify": ("rerun-sdk", "mcap"),
}
MANIFEST_VERSION = 1



@functools.cache
def code_version(stage: str) -> str:
    """SHA-256 over the relative paths and contents of the stage's source files."""
    files = [PACKAGE / f for f in CORE] + sorted(
        p for pkg in STAGE_CODE[stage] for p in (PACKAGE / pkg).rglob("*.py"))
    h = hashlib.sha256()
    for f in files:
        if f.is_file():
            h.update(str(f.relative_to(PACKAGE)).encode() + b"\0" + f.read_bytes() + b"\0")
    return h.hexdigest()


@functools.cache
def tool_versions(stage: str) -> dict[str, str]:
    """Installed versions of the stage's tools (``"absent"`` when not installed)."""
    out = {}
    for dist in STAGE_TOOLS[stage]:
        try:
            out[dist] = importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            out[dist] = "absent"
    return out


class HashCache:
    """Content hashes of files, reused while a file's ``(size, mtime_ns)`` is unchanged."""

    def __init__(self, path: Path):
        self.path = Path(path)
        try:
            self._table: dict[str, list] = read_json(self.path)
        except (FileNotFoundError, ValueError):
            self._table = {}
        self._dirty = False

    def sha256(self, path: Path, *, verify: bool = False) -> str | None:
        """Hex SHA-256 of ``path``'s content, or None when it is not a file (``verify``: read the
        content even when ``(size, mtime_ns)`` are unchanged)."""
        try:
            st = os.stat(path)
        except FileNotFoundError:
            return None
        key = str(path)
        hit = self._table.get(key)
        if not verify and hit and hit[0] == st.st_size and hit[1] == st.st_mtime_ns:
            return hit[2]
        sha = sha256_file(Path(path))
        self._table[key] = [st.st_size, st.st_mtime_ns, sha]
        self._dirty = True
        return sha

    def save(self) -> None:
        if self._dirty:
            write_json(self._table, self.path)
            self._dirty = False


class Manifest:
    """``manifest.json`` of one deployment: ``missions[<mission>][<stage>]`` and
    ``deployment[<stage>]`` entries (``key``, ``inputs``, ``params``, ``code``, ``tools``,
    ``outputs``, ``status``, ``error``, ``seconds``, ``finished_utc``)."""

    def __init__(self, deployment_dir: Path, deployment: str):
        self.root = Path(deployment_dir)
        self.path = DeploymentLayout(self.root).manifest
        try:
            doc = read_json(self.path)
        except (FileNotFoundError, ValueError):
            doc = {}
        if doc.get("version") != MANIFEST_VERSION:
            doc = {}
        self.doc: dict[str, Any] = {"version": MANIFEST_VERSION, "deployment": deployment,
                                    "missions": doc.get("missions", {}), "deployment_stages": doc.get("deployment_stages", {})}

    def rel(self, path: Path) -> str:
        """``path`` relative to the deployment folder when it lies in the output folder (``../``
        for a generated archive beside it: the tree can move as a whole), else absolute."""
        p = Path(os.path.normpath(path))
        return os.path.relpath(p, self.root) if p.is_relative_to(self.root.parent) else str(p)

    def _table(self, mission: str | None) -> dict[str, Any]:
        if mission is None:
            return self.doc["deployment_stages"]
        return self.doc["missions"].setdefault(mission, {})

    def get(self, mission: str | None, stage: str) -> dict[str, Any] | None:
        return (self.doc["deployment_stages"] if mission is None else self.doc["missions"].get(mission, {})).get(stage)

    def plan(self, stage: str, inputs: Iterable[Path], params: Mapping[str, Any], hashes: HashCache) -> dict[str, Any]:
        """A not-yet-run entry: the input hashes (missing inputs hash as None) and the key."""
        entry = {
            "inputs": {self.rel(p): hashes.sha256(p) for p in sorted(set(map(Path, inputs)))},
            "params": json.loads(json.dumps(dict(params), default=str)),
            "code": code_version(stage),
            "tools": tool_versions(stage),
        }
        entry["key"] = digest(entry)
        return entry

    def fresh(self, mission: str | None, stage: str, planned: Mapping[str, Any], hashes: HashCache,
              *, check_content: bool = True) -> bool:
        """True when the recorded entry succeeded with the same key and its outputs are intact:
        their content is read and hashed again (an output changed in place with its mtime kept is
        stale), ``check_content=False``: present, whatever their content."""
        old = self.get(mission, stage)
        if not old or old.get("status") != "ok" or old.get("key") != planned["key"]:
            return False
        for rel, sha in old.get("outputs", {}).items():
            p = Path(os.path.normpath(self.root / rel))
            if not p.is_file() or (check_content and hashes.sha256(p, verify=True) != sha):
                return False
        return True

    def record(self, mission: str | None, stage: str, planned: Mapping[str, Any], outputs: Iterable[Path],
               hashes: HashCache, *, seconds: float, error: str = "", info: Mapping[str, Any] | None = None) -> None:
        """Store the outcome of a stage and write the manifest (atomically)."""
        entry = dict(planned)
        entry.update(
            status="failed" if error else "ok", error=error, seconds=round(seconds, 3), info=dict(info or {}),
            finished_utc=time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
            outputs={} if error else {self.rel(p): hashes.sha256(p) for p in sorted(set(map(Path, outputs)))},
        )
        self._table(mission)[stage] = entry
        self.save()

    def missions(self) -> list[str]:
        return sorted(self.doc["missions"])

    def forget(self, mission: str) -> list[Path]:
        """Drop a mission's entries; returns the outputs they recorded (for the caller to delete)."""
        entries = self.doc["missions"].pop(mission, {})
        self.save()
        return [Path(os.path.normpath(self.root / rel)) for e in entries.values() for rel in e.get("outputs", {})]

    def save(self) -> None:
        write_json(self.doc, self.path)

"""An ocean source from a command-line argument (:func:`spec_from_argument`): an ocean
descriptor (``catalog/ocean/*.toml``), a URL, a URL/path template, a glob, a directory or a file."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

from pipeline.config import OceanSourceSpec
from pipeline.errors import ConfigError
from pipeline.ocean.remote import is_remote


def spec_from_argument(text: str, kind: str | None = None, name: str | None = None) -> OceanSourceSpec:
    """An :class:`OceanSourceSpec` from a command-line argument: an ocean descriptor
    (``catalog/ocean/*.toml``: an ``[ocean]`` table of OceanSourceSpec fields, relative paths
    against the file's folder), a URL (``opendap``; ``{time:...}`` in it: ``template``), a glob
    pattern, a directory or a file."""
    if text.endswith(".toml"):
        path = Path(text)
        if not path.is_file():
            raise ConfigError(f"ocean descriptor {text} not found")
        with open(path, "rb") as fh:
            table = tomllib.load(fh).get("ocean")
        if not isinstance(table, dict) or "location" not in table:
            raise ConfigError(f"{text}: expected an [ocean] table with at least 'location' (and 'path')")
        table = dict(table)
        table.setdefault("name", path.stem)
        if kind:
            table["kind"] = kind
        if table["location"] in ("file", "glob", "directory", "template") and not is_remote(table.get("path", "")):
            table["path"] = str(path.parent / table.get("path", ""))
        try:
            return OceanSourceSpec(**table)
        except TypeError as exc:
            raise ConfigError(f"{text}: unknown [ocean] key ({exc}); allowed: name, location, path, kind, "
                              "template_step_h, margin_deg, synthetic") from exc
    base = Path(text.split("#")[0].split("{")[0])
    stem = name or re.sub(r"[^A-Za-z0-9_.-]+", "_", base.stem).strip("_.") or base.parent.name or "ocean"
    if "{time" in text:
        location = "template"
    elif is_remote(text):
        location = "opendap"
    elif any(c in text for c in "*?["):
        location = "glob"
    elif Path(text).is_dir():
        location = "directory"
    else:
        location = "file"
    return OceanSourceSpec(name=stem, location=location, path=text, kind=kind or "roms")

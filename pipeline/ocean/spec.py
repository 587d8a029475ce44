"""An ocean source from a command-line argument (:func:`spec_from_argument`): an ocean
descriptor (``catalog/ocean/*.toml``), a URL, a URL/path template, a glob, a directory or a file."""

from __future__ import annotations

from pathlib import Path

from pipeline.config import OceanSourceSpec
from pipeline.config_reader import ConfigReader, ocean_spec, read_toml
from pipeline.ocean import product
from pipeline.ocean.cache import safe_name
from pipeline.ocean.remote import is_remote


def spec_from_argument(text: str, kind: str | None = None, name: str | None = None) -> OceanSourceSpec:
    """An :class:`OceanSourceSpec` from a command-line argument: an ocean descriptor
    (``catalog/ocean/*.toml``: an ``[ocean]`` table of OceanSourceSpec fields, checked as the
    catalog's are, :func:`pipeline.config_reader.ocean_spec`; relative paths against the file's
    folder; ``kind`` overrides its kind), a URL (``opendap``; ``{time:...}`` in it: ``template``), a glob
    pattern, a directory or a file."""
    if text.endswith(".toml"):
        path = Path(text)
        doc = read_toml(path, "ocean descriptor")
        reader = ConfigReader(path)
        reader.unknown("", doc, ("ocean",))
        table = doc.get("ocean")
        if not isinstance(table, dict):
            raise reader.fail("ocean", "missing: an ocean descriptor holds an [ocean] table (location, path, kind ...)")
        table = {**table, "kind": kind} if kind else table
        return ocean_spec(reader, table, path.stem, product.names())
    base = Path(text.split("#")[0].split("{")[0])
    stem = name or safe_name(base.stem) or base.parent.name or "ocean"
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

"""Cached ocean subsets are verified, not trusted: each is sealed with the SHA-256 of its content
when it is written (``<file>.sha256`` beside it) and reused only while its content still has it.
A subset's file is named by its source and the hash of its request (:func:`subset_path`)."""

from __future__ import annotations

import re
from pathlib import Path

import xarray as xr

from pipeline import io
from pipeline.log import get_logger

log = get_logger(__name__)


def sidecar(path: Path) -> Path:
    """Where the seal of a cached subset lies."""
    return path.with_name(path.name + ".sha256")


def seal(path: Path) -> None:
    """Record the SHA-256 of a subset just written beside it (``<file>.sha256``)."""
    io.write_json({"sha256": io.sha256_file(path)}, sidecar(path))


def verified(path: Path) -> str | None:
    """The SHA-256 of a cached subset when it exists and its content still has the SHA-256
    recorded when it was written, else None: a subset that differs (or has no record) is
    deleted, so that it is fetched again."""
    if not path.exists():
        return None
    sha = io.sha256_file(path)
    try:
        ok = io.read_json(sidecar(path)).get("sha256") == sha
    except (OSError, ValueError, AttributeError):
        ok = False
    if ok:
        return sha
    log.warning("cached ocean subset %s differs from the SHA-256 recorded when it was written "
                "(or has no record): deleted, fetched again", path)
    path.unlink(missing_ok=True)
    sidecar(path).unlink(missing_ok=True)
    return None


def safe_name(name: str) -> str:
    """``name`` usable in a file name (runs of other characters as ``_``; may be empty)."""
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("_.")


def subset_path(cache_dir: Path, source_name: str, *request) -> Path:
    """``cache_dir/<source>-<key>.nc``: the file of one subset, ``key`` the first 16 hex digits of
    the SHA-256 of the ``request`` (source, variables, box, times, depths ...)."""
    return Path(cache_dir) / f"{safe_name(source_name) or 'ocean'}-{io.digest_json(request)[:16]}.nc"


#: the encoding a subset keeps of its source: packed products (HYCOM's shorts with scale_factor)
#: stay packed with the same bits; without scale_factor the dtype would truncate the values
_KEPT_ENCODING = ("_FillValue", "missing_value", "dtype", "scale_factor", "add_offset")


def write_sealed(sub: xr.Dataset, path: Path) -> None:
    """Write a subset (loaded) atomically as NetCDF-4 (fields compressed, the source's packing
    kept) and seal it (:func:`seal`)."""
    for name in sub.variables:
        enc = sub[name].encoding
        sub[name].encoding = {k: enc[k] for k in _KEPT_ENCODING if k in enc}
        if sub[name].ndim > 1:
            sub[name].encoding.update(zlib=True, complevel=1)
    with io.atomic_path(path) as tmp:
        sub.to_netcdf(tmp, engine="netcdf4", format="NETCDF4")
    seal(path)

"""Opening ocean sources: a file, a glob or directory of files, an OPeNDAP URL (or an HTTP URL
read by byte ranges, ``url#mode=bytes``), or an opened ``xarray.Dataset``, as an
:class:`~pipeline.ocean.base.OceanReader`. Remote opens retry with exponential backoff."""

from __future__ import annotations

import glob as globlib
import os
import re
import tomllib
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TypeVar

import netCDF4
import numpy as np
import xarray as xr

from pipeline.config import OceanSourceSpec
from pipeline.errors import ConfigError, FetchError
from pipeline.log import get_logger
from pipeline.ocean.gridded import GriddedReader
from pipeline.ocean.products import open_product
from pipeline.ocean.roms import decode_times, open_roms
from pipeline.types import OceanKind

log = get_logger(__name__)
T = TypeVar("T")

#: attempts and first delay (s) of the retries of remote reads; the delay doubles each time
RETRY_ATTEMPTS = 4
RETRY_DELAY_S = 0.25
#: seconds netCDF-C waits for a remote server's answer (its HTTP.TIMEOUT; by default it waits
#: forever on a server that accepts the connection and never answers)
REMOTE_TIMEOUT_S = 60


def is_remote(path: str) -> bool:
    return "://" in str(path)


def with_retries(fn: Callable[[], T], what: str, *, attempts: int | None = None,
                 delay_s: float | None = None) -> T:
    """Call ``fn`` up to ``attempts`` times (default :data:`RETRY_ATTEMPTS`), sleeping
    ``delay_s``, 2 ``delay_s``, ... (default :data:`RETRY_DELAY_S`) between tries; raise
    :class:`FetchError` naming ``what`` and the last error when all fail."""
    attempts = RETRY_ATTEMPTS if attempts is None else attempts
    delay_s = RETRY_DELAY_S if delay_s is None else delay_s
    last: Exception | None = None
    for attempt in range(attempts):
        try:
            return fn()
        except (OSError, RuntimeError, ValueError, KeyError) as exc:  # netCDF4 raises OSError/RuntimeError
            last = exc
            log.warning("%s: attempt %d/%d failed: %s", what, attempt + 1, attempts, exc)
            if attempt + 1 < attempts:
                time.sleep(delay_s * 2**attempt)
    raise FetchError(f"{what}: failed after {attempts} attempts ({type(last).__name__}: {last}); "
                     "check that the server or file is reachable and re-run (cached subsets are kept)")


def source_paths(spec: OceanSourceSpec) -> list[str]:
    """The files/URLs of a file, glob, directory or opendap source."""
    if spec.location in ("file", "opendap"):
        if spec.location == "file" and not Path(spec.path).is_file():
            raise ConfigError(f"ocean source {spec.name!r}: file {spec.path!r} not found")
        return [spec.path]
    if spec.location == "glob":
        paths = sorted(globlib.glob(spec.path))
    elif spec.location == "directory":
        paths = sorted(str(p) for p in Path(spec.path).glob("*.nc"))
    else:
        raise ConfigError(f"ocean source {spec.name!r}: location {spec.location!r} needs times; use "
                          "pipeline.ocean.fetch (it expands templates and generates synthetic sources)")
    if not paths:
        raise ConfigError(f"ocean source {spec.name!r}: no files match {spec.path!r}")
    return paths


#: the Copernicus Marine toolbox reads these (or the file of ``copernicusmarine login``)
COPERNICUS_ENV = ("COPERNICUSMARINE_SERVICE_USERNAME", "COPERNICUSMARINE_SERVICE_PASSWORD")


def open_copernicus(dataset_id: str) -> xr.Dataset:
    """A Copernicus Marine dataset (``uo``/``vo``) opened lazily through the ``copernicusmarine``
    toolbox (optional dependency: ``pip install 'glider-replay[copernicus]'``), with the
    credentials of the user's environment (``COPERNICUS_ENV``) or of ``copernicusmarine login``.
    Its times come decoded (datetime64), which the readers take as they are."""
    try:
        import copernicusmarine
    except ImportError:
        raise ConfigError(f"Copernicus Marine dataset {dataset_id!r}: the copernicusmarine toolbox is not "
                          "installed; pip install 'glider-replay[copernicus]' (or download a subset with "
                          "`copernicusmarine subset` and use location = 'file')") from None
    user, password = (os.environ.get(k) for k in COPERNICUS_ENV)
    return copernicusmarine.open_dataset(dataset_id=dataset_id, variables=["uo", "vo"], username=user,
                                         password=password)


def _time_name(variables, path: str) -> str:
    """The time variable of one of several files of a source (``ocean_time`` or ``time``)."""
    name = next((n for n in ("ocean_time", "time") if n in variables), None)
    if name is None:
        raise ConfigError(f"{path}: no 'ocean_time' or 'time' variable to join files on")
    return name


def _file_times(path: str) -> np.ndarray:
    """The decoded times (datetime64[ns]) of one local NetCDF file, read with netCDF4 alone
    (cheaper than opening it with xarray)."""
    with netCDF4.Dataset(path) as nc:
        name = _time_name(nc.variables, path)
        var = nc[name]
        attrs = {k: var.getncattr(k) for k in ("units", "calendar") if k in var.ncattrs()}
        return decode_times(xr.DataArray(np.ma.filled(var[:], np.nan).astype(float), name=name, attrs=attrs), path)


def files_for_times(paths: Sequence[str], t0: np.datetime64, t1: np.datetime64) -> list[str]:
    """Of local files that each hold some snapshots of one source, those holding the snapshots
    from the last one at or before ``t0`` through the first one at or after ``t1`` (all of them
    when ``t0``/``t1`` lie outside; the coverage check then reports the segments). Opening only
    these keeps a mission's fetch from opening a whole archive's files."""
    if len(paths) < 2 or any(is_remote(p) for p in paths):
        return list(paths)
    times = [_file_times(p) for p in paths]
    every = np.sort(np.concatenate(times))
    if every.size == 0 or t0 < every[0] or t1 > every[-1]:
        return list(paths)
    lo = every[np.searchsorted(every, t0, side="right") - 1]
    hi = every[np.searchsorted(every, t1, side="left")]
    return [p for p, t in zip(paths, times) if t.size and t.max() >= lo and t.min() <= hi]


def open_dataset(paths: Sequence[str], what: str, retry: bool = True) -> xr.Dataset:
    """Open one or several NetCDF files/URLs lazily (times undecoded), with retries of remote
    opens unless ``retry`` is False (the caller retries a larger step)."""
    def one(p: str) -> xr.Dataset:
        return xr.open_dataset(p, engine="netcdf4", decode_times=False, chunks=None)

    def many() -> xr.Dataset:
        # decode each file's times (files may use different units), concatenate lazily (dask),
        # sort and drop times repeated where files overlap
        parts = []
        for p in paths:
            d = xr.open_dataset(p, engine="netcdf4", decode_times=False, chunks={})
            tname = _time_name(d.variables, p)
            secs = (decode_times(d[tname], p) - np.datetime64("1970-01-01", "ns")) / np.timedelta64(1, "s")
            attrs = {**d[tname].attrs, "units": "seconds since 1970-01-01 00:00:00", "calendar": "proleptic_gregorian"}
            parts.append(d.assign_coords({tname: (d[tname].dims, secs, attrs)}))
        tdim = parts[0][tname].dims[0]
        ds = xr.concat(parts, dim=tdim, data_vars="minimal", coords="minimal", compat="override", join="override")
        _, first = np.unique(ds[tname].values, return_index=True)
        return ds.isel({tdim: first})

    opener = (lambda: one(paths[0])) if len(paths) == 1 else many
    if not any(is_remote(p) for p in paths):
        return opener()
    netCDF4.rc_set("HTTP.TIMEOUT", str(int(REMOTE_TIMEOUT_S)))
    return with_retries(opener, what) if retry else opener()


def detect_kind(ds: xr.Dataset) -> OceanKind:
    """``roms`` when the dataset has ROMS grid variables, ``cf`` when currents carry CF
    standard names, else ``depth_level``."""
    if "lat_rho" in ds.variables or "xi_rho" in ds.dims:
        return "roms"
    if any(ds[v].attrs.get("standard_name", "").startswith(("eastward_sea_water", "surface_eastward_sea_water"))
           for v in ds.data_vars):
        return "cf"
    return "depth_level"


def reader_from_dataset(ds: xr.Dataset, name: str, kind: OceanKind | None = None,
                        options: dict | None = None) -> GriddedReader:
    kind = kind or detect_kind(ds)
    if kind == "roms":
        return open_roms(ds, name, options)
    if kind in ("depth_level", "cf"):
        return open_product(ds, name, kind, options)
    raise ConfigError(f"{name}: unknown ocean kind {kind!r} (roms, depth_level, cf)")


def open_reader(source: str | Path | OceanSourceSpec | xr.Dataset, kind: OceanKind | None = None,
                options: dict | None = None) -> GriddedReader:
    """Open an ocean source for sampling.

    Parameters
    ----------
    source : a path (file, glob pattern or directory), a URL (OPeNDAP, or ``http...#mode=bytes``),
        an :class:`OceanSourceSpec` (file / glob / directory / opendap), or an xarray Dataset.
    kind : ``roms``, ``depth_level`` or ``cf``; detected from the variables when None.
    options : reader parameters (ROMS: Vtransform, Vstretching, theta_s, theta_b, hc; variable names).
    """
    if isinstance(source, xr.Dataset):
        return reader_from_dataset(source, str(source.encoding.get("source", "dataset")), kind, options)
    if isinstance(source, OceanSourceSpec):
        ds = open_dataset(source_paths(source), f"ocean source {source.name!r}")
        return reader_from_dataset(ds, source.name, kind or source.kind, options)
    text = str(source)
    if is_remote(text):
        paths = [text]
    elif Path(text).is_dir():
        paths = sorted(str(p) for p in Path(text).glob("*.nc"))
    elif any(c in text for c in "*?["):
        paths = sorted(globlib.glob(text))
    else:
        if not Path(text).is_file():
            raise ConfigError(f"ocean source {text!r} not found (a NetCDF file, glob, directory or URL)")
        paths = [text]
    if not paths:
        raise ConfigError(f"ocean source {text!r}: no NetCDF files found")
    return reader_from_dataset(open_dataset(paths, text), Path(text.split("#")[0]).stem or text, kind, options)


def spec_from_argument(text: str, kind: OceanKind | None = None, name: str | None = None) -> OceanSourceSpec:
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

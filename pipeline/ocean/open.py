"""Opening ocean sources: a file, a glob or directory of files, a URL/path template, an OPeNDAP
URL (or an HTTP URL read by byte ranges, ``url#mode=bytes``), a Copernicus Marine dataset, or an
opened ``xarray.Dataset``, as the reader of its product (:mod:`pipeline.ocean.product`). Remote
opens retry (:mod:`pipeline.ocean.remote`)."""

from __future__ import annotations

import glob as globlib
import os
from collections.abc import Sequence
from pathlib import Path

import netCDF4
import numpy as np
import pandas as pd
import xarray as xr

from pipeline.config import OceanSourceSpec
from pipeline.errors import ConfigError, OceanDataError
from pipeline.io import netcdf_locked
from pipeline.ocean import product
from pipeline.ocean.product import SubsettableReader
from pipeline.ocean.remote import is_remote, set_timeout, with_retries
from pipeline.ocean.roms import decode_times

#: the Copernicus Marine toolbox reads these (or the file of ``copernicusmarine login``)
COPERNICUS_ENV = ("COPERNICUSMARINE_SERVICE_USERNAME", "COPERNICUSMARINE_SERVICE_PASSWORD")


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
                          "pipeline.ocean.fetch() (it expands templates and generates synthetic sources)")
    if not paths:
        raise ConfigError(f"ocean source {spec.name!r}: no files match {spec.path!r}")
    return paths


def check_expanded(spec: OceanSourceSpec, paths: list[str]) -> None:
    """A local template's expanded paths must stay in the folder before its first ``{``: a
    ``../`` in the expanded part (or a time format producing one) is refused."""
    head = spec.path.split("{", 1)[0]
    folder = Path(os.path.normpath(head if head.endswith("/") else os.path.dirname(head)))
    for p in paths:
        if not is_remote(p) and not Path(os.path.normpath(p)).is_relative_to(folder):
            raise ConfigError(f"ocean source {spec.name!r}: template {spec.path!r} expands to {p}, outside its "
                              f"folder {folder}; keep the {{time}} part inside the folder's file names")


def template_paths(spec: OceanSourceSpec, t0: np.datetime64, t1: np.datetime64) -> list[str]:
    """The existing files (or URLs) of a ``template`` source, one per ``template_step_h``, from
    one step before ``t0`` through two after ``t1``."""
    step_s = int(round(spec.template_step_h * 3600))
    s0 = (t0.astype("datetime64[s]").astype(np.int64) // step_s - 1) * step_s
    s1 = (t1.astype("datetime64[s]").astype(np.int64) // step_s + 2) * step_s
    stamps = np.arange(s0, s1, step_s).astype("datetime64[s]")
    paths = [spec.path.format(time=pd.Timestamp(s).to_pydatetime()) for s in stamps]
    check_expanded(spec, paths)
    paths = [p for p in dict.fromkeys(paths) if is_remote(p) or Path(p).is_file()]
    if not paths:
        raise ConfigError(f"ocean source {spec.name!r}: no files of template {spec.path!r} for {t0}..{t1}")
    return paths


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
        raise OceanDataError(f"{path}: no 'ocean_time' or 'time' variable to join files on")
    return name


#: (path, size, modification time) -> the file's decoded times: each mission's fetch looks at the
#: times of every file of its source; a file is read again when its size or time changed
_FILE_TIMES: dict[tuple[str, int, int], np.ndarray] = {}


def _file_times(path: str) -> np.ndarray:
    """The decoded times (datetime64[ns]) of one local NetCDF file, read with netCDF4 alone
    (cheaper than opening it with xarray), once per process while the file is unchanged."""
    st = os.stat(path)
    key = (str(path), st.st_size, st.st_mtime_ns)
    if key not in _FILE_TIMES:
        times = _read_file_times(path)
        times.setflags(write=False)
        _FILE_TIMES[key] = times
    return _FILE_TIMES[key]


@netcdf_locked
def _read_file_times(path: str) -> np.ndarray:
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


#: the local files of a multi-file source are read into memory whole while their variables come to
#: at most this much in all (bytes, uncompressed): a mission's few small files (a fleet's
#: hindcast: under 1 MB each) then cost no dask task per on-disk chunk (a fleet mission's fetch
#: took 0.3 s instead of 0.6 s); the other files stay lazy, in their on-disk chunks
LOAD_WHOLE_BYTES = 128 * 2**20


@netcdf_locked
def open_dataset(paths: Sequence[str], what: str, retry: bool = True) -> xr.Dataset:
    """Open one or several NetCDF files/URLs lazily (times undecoded), with retries of remote
    opens unless ``retry`` is False (the caller retries a larger step)."""
    def one(p: str) -> xr.Dataset:
        return xr.open_dataset(p, engine="netcdf4", decode_times=False, chunks=None)

    def many() -> xr.Dataset:
        # decode each file's times (files may use different units), concatenate (lazily: dask,
        # but for the local files read whole, LOAD_WHOLE_BYTES), sort and drop times repeated
        # where files overlap
        parts, loaded = [], 0
        for p in paths:
            d = xr.open_dataset(p, engine="netcdf4", decode_times=False, chunks=None)
            if not is_remote(p) and loaded + d.nbytes <= LOAD_WHOLE_BYTES:
                loaded += d.nbytes
                d.load().close()
            else:
                d.close()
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
    set_timeout()
    return with_retries(opener, what) if retry else opener()


@netcdf_locked
def reader_from_dataset(ds: xr.Dataset, name: str, kind: str | None = None,
                        options: dict | None = None) -> SubsettableReader:
    """The reader of the product ``kind`` (detected from the variables when None) over ``ds``."""
    found = product.get(kind, name) if kind else product.detect(ds)
    return found.open(ds, name, options)


def open_reader(source: str | Path | OceanSourceSpec | xr.Dataset, kind: str | None = None,
                options: dict | None = None) -> SubsettableReader:
    """Open an ocean source for sampling.

    Parameters
    ----------
    source : a path (file, glob pattern or directory), a URL (OPeNDAP, or ``http...#mode=bytes``),
        an :class:`OceanSourceSpec` (file / glob / directory / opendap), or an xarray Dataset.
    kind : a registered product (:func:`pipeline.ocean.product.names`: ``roms``, ``depth_level``,
        ``cf``, ...); detected from the variables when None.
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

"""Atomic writes: every output appears at its final path complete, or not at all; the process's
one lock on NetCDF work (:data:`NETCDF_LOCK`)."""

from __future__ import annotations

import contextlib
import functools
import hashlib
import json
import os
import tempfile
import threading
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from pipeline.errors import CorruptFileError


_UMASK = os.umask(0)
os.umask(_UMASK)

#: held for all NetCDF work of the process (opening, reading, writing, closing files through
#: xarray or netCDF4): neither netCDF-C nor HDF5 is thread-safe, netCDF4-python releases the GIL
#: in its calls, and xarray's own lock leaves its opens unguarded (pydata/xarray#9779), so two
#: mission stages in threads of one process (the ``threads`` scheduler) crashed the process
#: when both opened or wrote a file. Re-entrant; taken by :func:`netcdf_locked` functions.
NETCDF_LOCK = threading.RLock()


def netcdf_locked(fn: Callable) -> Callable:
    """``fn`` run holding :data:`NETCDF_LOCK` (a function that does NetCDF I/O)."""

    @functools.wraps(fn)
    def locked(*args, **kwargs):
        with NETCDF_LOCK:
            return fn(*args, **kwargs)

    return locked


@contextlib.contextmanager
def atomic_path(final: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path beside ``final``; on success it is fsynced and renamed onto
    ``final``, on any error (or interruption) it is removed and ``final`` is untouched."""
    final = Path(final)
    final.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{final.name}.", suffix=".tmp", dir=final.parent)
    os.fchmod(fd, 0o666 & ~_UMASK)  # mkstemp makes 0600; outputs get the usual permissions
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        with open(tmp_path, "rb") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp_path, final)
    finally:
        tmp_path.unlink(missing_ok=True)


def remove_stale_tmp(folder: str | os.PathLike) -> list[Path]:
    """Delete the temporary files :func:`atomic_path` leaves when its process is killed mid-write
    (``.<name>.<random>.tmp``) anywhere under ``folder``; returns them. Call it only while holding
    the lock of whoever writes there (no write can be in progress)."""
    found = sorted(p for p in Path(folder).rglob(".*.tmp") if p.is_file()) if Path(folder).is_dir() else []
    for p in found:
        p.unlink(missing_ok=True)
    return found




#: Parquet key-value metadata: the archive folder that a table's ``source_file`` paths are relative to
ARCHIVE_ROOT_KEY = "glider_replay:archive_root"


def write_table(df: pd.DataFrame, path: str | os.PathLike, schema: pa.Schema,
                metadata: dict[str, str] | None = None) -> Path:
    """Write ``df`` as Parquet with exactly ``schema`` (columns in schema order), atomically;
    ``metadata`` goes into the file's key-value metadata beside pandas' own."""
    return write_arrow(arrow_table(df, schema, metadata, path), path)


def arrow_table(df: pd.DataFrame | pa.Table, schema: pa.Schema, metadata: dict[str, str] | None = None,
                path: str | os.PathLike = "") -> pa.Table:
    """The Arrow table :func:`write_table` writes (``path``: named in the error for a missing
    column). ``df`` may already be an Arrow table of ``schema`` (with pandas' metadata)."""
    if isinstance(df, pa.Table):
        if not df.schema.equals(schema):
            raise ValueError(f"table for {path} has schema {df.schema}, not {schema}")
        table = df
    else:
        missing = [n for n in schema.names if n not in df.columns]
        if missing:
            raise ValueError(f"table for {path} lacks columns {missing}")
        table = _arrow_table(df, schema)
    if metadata:
        table = table.replace_schema_metadata({**(table.schema.metadata or {}),
                                               **{k.encode(): v.encode() for k, v in metadata.items()}})
    return table


def write_arrow(table: pa.Table, path: str | os.PathLike) -> Path:
    """Write an :func:`arrow_table` as Parquet, atomically. The encoding, fsync and rename release
    the GIL: the writes that ingest runs in the background (the conversion from pandas does not)."""
    path = Path(path)
    # dictionary-encode the text columns only: numbers and times rarely repeat, and trying costs
    # more than a third of the write on the long NAVIGATION tables
    text = [f.name for f in table.schema if pa.types.is_string(f.type) or pa.types.is_large_string(f.type)]
    with atomic_path(path) as tmp:
        pq.write_table(table, tmp, compression="zstd", use_dictionary=text)
    return path


def _arrow_table(df: pd.DataFrame, schema: pa.Schema) -> pa.Table:
    """``df`` as an Arrow table of ``schema`` with pandas' metadata (what ``to_pandas`` restores
    the dtypes from). That metadata depends only on the columns' names and dtypes (and, for
    object columns, on their values, unless there are none), so it is made once per table
    layout, then the columns are converted one by one (:func:`_values`): pandas' per-frame
    bookkeeping was most of the cost of ingest's many small partitions."""
    by_name = dict(zip(df.columns, df.dtypes))
    dtypes = tuple(by_name[n] for n in schema.names)
    key = (schema, tuple(map(str, dtypes)))
    cacheable = not len(df) or not any(d == object for d in dtypes)  # no values, nothing to infer
    meta = _PANDAS_METADATA.get(key) if cacheable else None
    if meta is None:
        table = pa.Table.from_pandas(df[schema.names], schema=schema, preserve_index=False)
        if cacheable:
            _PANDAS_METADATA[key] = table.schema.metadata
        return table
    if not len(df):
        return schema.empty_table().replace_schema_metadata(meta)
    arrays = [pa.array(_values(df[f.name]), type=f.type, from_pandas=True) for f in schema]
    return pa.Table.from_arrays(arrays, schema=schema.with_metadata(meta))


_PANDAS_METADATA: dict = {}


def _values(col: pd.Series):
    """A column in the form Arrow converts fastest: a numeric or boolean numpy column as its
    ndarray (a quarter of the cost of converting the Series; NaN still becomes null), the others
    (strings, UTC times, nullable) as the Series."""
    return col.to_numpy() if isinstance(col.dtype, np.dtype) and col.dtype.kind in "fiub" else col


def read_table(path: str | os.PathLike) -> pd.DataFrame:
    """Read a Parquet table written by :func:`write_table`.

    Raises
    ------
    CorruptFileError
        When the file exists but is not a readable Parquet table (named, with what to do).
    """
    try:
        return pq.read_table(path).to_pandas()
    except (pa.ArrowException, OSError) as exc:
        if not Path(path).is_file():
            raise
        raise CorruptFileError(f"{path}: not a readable Parquet table ({type(exc).__name__}: {exc}); delete it "
                               "and run again (`run` recomputes what wrote it)") from None


def archive_root(path: str | os.PathLike) -> str | None:
    """The archive root recorded in a table written by ingest (``ARCHIVE_ROOT_KEY``), or None."""
    meta = pq.read_schema(path).metadata or {}
    value = meta.get(ARCHIVE_ROOT_KEY.encode())
    return value.decode() if value is not None else None


def write_json(obj, path: str | os.PathLike) -> Path:
    """Write ``obj`` as indented, key-sorted JSON, atomically."""
    path = Path(path)
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(obj, indent=2, sort_keys=True, default=str) + "\n")
    return path


def read_json(path: str | os.PathLike):
    return json.loads(Path(path).read_text())


def digest_json(obj) -> str:
    """Hex SHA-256 of ``obj`` as canonical (key-sorted) JSON."""
    return hashlib.sha256(json.dumps(obj, sort_keys=True, default=str).encode()).hexdigest()


def sha256_file(path: str | os.PathLike) -> str:
    """Hex SHA-256 of a file's contents, read in 1 MiB blocks."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()

"""Building ingest's tables in one step each.

Under pandas 3 text is stored as Arrow strings, and most of ingest's time went into pandas'
per-operation costs around them: text columns built from one Python string per row, scalars
broadcast to Arrow, columns selected by name list, frames copied by ``astype``. These helpers
build a table once, in schema order, with each text column made in Arrow from its few distinct
values (a mission name, a handful of source files) and the rows' codes.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd
import pyarrow as pa

from pipeline.io import arrow_table
from pipeline.schema import Table, empty_frame

#: pandas' default text dtype (what a frame read back from Parquet holds)
TEXT = pd.StringDtype("pyarrow", na_value=np.nan)


def text_array(values: Sequence[str] | str, codes: np.ndarray | None = None, n: int | None = None,
               type: pa.DataType = pa.large_string()) -> pa.Array:
    """A text column in Arrow from its distinct ``values`` and each row's index into them
    (``codes``; a negative code is missing), or one value repeated ``n`` times."""
    if isinstance(values, str):
        values, codes = [values], np.zeros(int(n or 0), np.int32)
    codes = np.asarray(codes)
    index = pa.array(codes.astype(np.int32, copy=False), mask=codes < 0 if codes.size and codes.min() < 0 else None)
    return pa.DictionaryArray.from_arrays(index, pa.array(list(values), type)).cast(type)


def text(values: Sequence[str] | str, codes: np.ndarray | None = None, n: int | None = None) -> pd.api.extensions.ExtensionArray:
    """:func:`text_array` as a pandas text column."""
    return pd.arrays.ArrowStringArray(text_array(values, codes, n), dtype=TEXT)


def frame(table: Table, cols: Mapping[str, object], n: int) -> pd.DataFrame:
    """A ``table`` frame of ``n`` rows from ``cols`` (arrays or Series of length ``n``, taken by
    position, or scalars: text scalars become :func:`text` columns), in the table's column order;
    extra keys are ignored. The frame shares the arrays it is given (not copied, not consolidated
    into blocks: five times faster to build), so give it arrays that nothing writes to later."""
    missing = [c for c in table.names if c not in cols]
    if missing:
        raise KeyError(f"{table.name}: no values for columns {missing}")
    out = {}
    for name in table.names:
        v = cols[name]
        out[name] = text(v, n=n) if isinstance(v, str) else v.array if isinstance(v, pd.Series) else v
    return pd.DataFrame(out, index=pd.RangeIndex(n), copy=False)


def arrow(table: Table, cols: Mapping[str, object], n: int) -> pa.Table:
    """:func:`frame`'s table built in Arrow directly, for a long table that is only written (no
    pandas frame in between): ``cols`` holds arrays, text scalars or :func:`text_array` columns;
    the pandas metadata is the table's empty frame's (the dtypes it is read back with: use it for
    tables of text, floats and times only)."""
    meta = arrow_table(empty_frame(table), table.schema).schema.metadata
    if not n:
        return table.schema.empty_table().replace_schema_metadata(meta)
    arrays = []
    for f in table.schema:
        v = cols[f.name]
        v = text_array(v, n=n, type=f.type) if isinstance(v, str) else v
        arrays.append(v.cast(f.type) if isinstance(v, pa.Array) else pa.array(v, type=f.type))
    return pa.Table.from_arrays(arrays, schema=table.schema.with_metadata(meta))


__all__ = ["TEXT", "arrow", "frame", "text", "text_array"]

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

from pipeline.schema import Table

#: pandas' default text dtype (what a frame read back from Parquet holds)
TEXT = pd.StringDtype("pyarrow", na_value=np.nan)


def text(values: Sequence[str] | str, codes: np.ndarray | None = None, n: int | None = None) -> pd.api.extensions.ExtensionArray:
    """A text column from its distinct ``values`` and each row's index into them (``codes``; a
    negative code is missing), or one value repeated ``n`` times."""
    if isinstance(values, str):
        values, codes = [values], np.zeros(int(n or 0), np.int32)
    codes = np.asarray(codes)
    index = pa.array(codes.astype(np.int32, copy=False), mask=codes < 0 if codes.size and codes.min() < 0 else None)
    arr = pa.DictionaryArray.from_arrays(index, pa.array(list(values), pa.large_string())).cast(pa.large_string())
    return pd.arrays.ArrowStringArray(arr, dtype=TEXT)


def frame(table: Table, cols: Mapping[str, object], n: int) -> pd.DataFrame:
    """A ``table`` frame of ``n`` rows from ``cols`` (arrays or Series of length ``n``, taken by
    position, or scalars: text scalars become :func:`text` columns), in the table's column order;
    extra keys are ignored."""
    missing = [c for c in table.names if c not in cols]
    if missing:
        raise KeyError(f"{table.name}: no values for columns {missing}")
    out = {}
    for name in table.names:
        v = cols[name]
        out[name] = text(v, n=n) if isinstance(v, str) else v.array if isinstance(v, pd.Series) else v
    return pd.DataFrame(out, index=pd.RangeIndex(n))


__all__ = ["TEXT", "frame", "text"]

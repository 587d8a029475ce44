"""Ocean models: the products (:mod:`pipeline.ocean.product`: native ROMS, depth-level, CF, and
any registered) opened as readers (:func:`open_reader`), analytic fields
(:mod:`pipeline.ocean.zoo`), the ROMS file generator (:func:`write_roms`), fetch + cache of
per-mission subsets (:func:`fetch`, :func:`open_fetched`) and sawtooth depth averages.

The names load on first use, so that importing the product registry (the CLI's ``--help``)
does not import xarray.
"""

from __future__ import annotations

import importlib
from typing import Any

#: public name -> the module defining it
_NAMES = {
    "AnalyticField": "base", "Coverage": "base", "OceanReader": "base", "Sample": "base",
    "depth_averaged": "average", "FetchResult": "stage", "fetch": "stage", "open_fetched": "record",
    "write_roms": "generator", "open_reader": "open",
}


def __getattr__(name: str) -> Any:
    if name not in _NAMES:
        raise AttributeError(f"module 'pipeline.ocean' has no attribute {name!r}")
    return getattr(importlib.import_module(f"pipeline.ocean.{_NAMES[name]}"), name)


__all__ = sorted(_NAMES)

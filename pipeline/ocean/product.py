"""Ocean-model products behind one interface, found through one registry (``docs/ocean.md``).

A product is the shape of a model's files (native ROMS, depth levels, CF currents, ...), in the
shape of xarray's ``BackendEntrypoint``: :meth:`OceanProduct.guess_can_open` says whether an
opened (lazy) dataset is one of its files, :meth:`OceanProduct.open` makes the reader, whose
``subset(box, times, max_depth_m)`` cuts what a mission needs for the cache and whose ``close()``
releases the files. What fetch needs to know of an opened product is its typed
:class:`ProductMetadata`, not untyped ``attrs`` keys.

A new product is one module defining a subclass, and a call of :func:`register` (the built-in
modules of :data:`BUILTIN` list theirs in ``PRODUCTS``, registered on first use); ``--kind`` of the CLI, the catalog's
``[ocean] kind`` and the detection of a file's kind all read :func:`names` / :func:`detect`.
This module imports no reader (``--help`` stays fast): the built-ins load on first use.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol, get_args, runtime_checkable

from pipeline.errors import ConfigError, OceanDataError
from pipeline.types import OceanKind, VerticalKind

if TYPE_CHECKING:  # nothing heavy at run time: the CLI lists the products for --help
    import numpy as np
    import xarray as xr

    from pipeline.ocean.base import Coverage, Sample
    from pipeline.ocean.sampler import CurvilinearGrid

#: the built-in products (pipeline.types.OceanKind) and the module registering each
BUILTIN: dict[str, str] = dict(zip(get_args(OceanKind), ("pipeline.ocean.roms", "pipeline.ocean.products",
                                                          "pipeline.ocean.products")))
#: a subset's index box in the product's rho grid: (j0, j1, i0, i1), inclusive
Box = tuple[int, int, int, int]


@dataclass(frozen=True)
class ProductMetadata:
    """What an opened product is, for fetch and the records: the registered product ``kind``,
    the (east, north) current ``variables`` of the source, its time / y / x / depth dimensions
    (``depth_dim`` None without levels), the coordinate variables a subset keeps, its vertical
    coordinate, and how many of the source's deepest levels a fetched subset left out."""

    kind: str
    variables: tuple[str, str]
    time_dim: str
    y_dim: str
    x_dim: str
    depth_dim: str | None
    coords: tuple[str, ...]
    vertical: VerticalKind
    levels_cut: int = 0


@runtime_checkable
class SubsettableReader(Protocol):
    """An opened gridded product: an :class:`~pipeline.ocean.base.OceanReader` with its snapshot
    ``times`` (datetime64[ns]), rho ``grid`` and sea points ``water``, that fetch can cut."""

    name: str
    synthetic: bool
    attrs: dict[str, Any]
    meta: ProductMetadata
    times: np.ndarray
    grid: CurvilinearGrid
    water: np.ndarray

    def coverage(self) -> Coverage: ...

    def sample(self, times: np.ndarray, lats: np.ndarray, lons: np.ndarray, depths: np.ndarray) -> Sample: ...

    def subset(self, box: Box, times: slice, max_depth_m: float) -> xr.Dataset:
        """The source's variables over the index ``box``, the snapshots ``times`` (a slice of
        indices) and the levels down to below ``max_depth_m`` (m, positive down; inf: all),
        lazily; a subset that leaves deeper levels out says how many in ``LEVELS_CUT_ATTR``."""
        ...

    def close(self) -> None: ...


class OceanProduct:
    """Base of the products: ``name`` (what ``kind`` names), ``description`` (one line, shown in
    ``--help``), ``catch_all`` (asked last by :func:`detect`: it takes what no other claims)."""

    name: str = ""
    description: str = ""
    catch_all: bool = False

    def guess_can_open(self, ds: xr.Dataset) -> bool:
        """True when the opened (lazy) dataset of a path or URL is one of this product's files;
        from its variables and attributes only (nothing is read)."""
        raise NotImplementedError

    def open(self, ds: xr.Dataset, name: str, options: dict | None = None) -> SubsettableReader:
        """A reader over ``ds`` named ``name``; ``options``: the product's reader parameters."""
        raise NotImplementedError


_REGISTRY: dict[str, OceanProduct] = {}


def register(product: OceanProduct) -> OceanProduct:
    """Add (or replace) a product; its ``name`` must be an identifier (it names cache files)."""
    if not product.name.isidentifier():
        raise ValueError(f"ocean product name {product.name!r} must be an identifier")
    _REGISTRY[product.name] = product
    return product


def names() -> tuple[str, ...]:
    """The products' names, the built-ins first (without importing any reader)."""
    return tuple(dict.fromkeys((*BUILTIN, *_REGISTRY)))


def products() -> tuple[OceanProduct, ...]:
    """Every registered product, the built-ins first in :data:`BUILTIN` order."""
    for module in dict.fromkeys(BUILTIN.values()):
        for found in importlib.import_module(module).PRODUCTS:
            if found.name not in _REGISTRY:
                register(found)
    return tuple(_REGISTRY[n] for n in names())


def get(name: str, where: str = "ocean source") -> OceanProduct:
    """The registered product ``name``; ConfigError naming ``where`` and the products if none."""
    found = {p.name: p for p in products()}
    if name not in found:
        raise ConfigError(f"{where}: unknown ocean kind {name!r}; registered: {', '.join(found)}")
    return found[name]


def detect(ds: xr.Dataset) -> OceanProduct:
    """The first product whose :meth:`~OceanProduct.guess_can_open` takes ``ds`` (the catch-all
    ones last)."""
    ordered = sorted(products(), key=lambda p: p.catch_all)
    found = next((p for p in ordered if p.guess_can_open(ds)), None)
    if found is None:
        raise OceanDataError(f"{ds.encoding.get('source', 'dataset')}: no ocean product recognises it "
                             f"(registered: {', '.join(names())}); give its kind")
    return found


def check_kind(kind: str, fail: Callable[[str], Exception]) -> str:
    """``kind`` when a product of that name is registered, else ``fail(problem)`` is raised."""
    if kind not in names():
        raise fail(f"expected one of {', '.join(names())}, got {kind!r}")
    return kind

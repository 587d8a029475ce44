"""Every benchmark module of ``make bench`` imports and has a ``main``: the benchmarks are not
run by the tests (timings belong in ``make bench``), so this is what keeps them from rotting
when an API they use moves."""

from __future__ import annotations

import importlib
import pkgutil

import pytest

import bench

NAMES = sorted(m.name for m in pkgutil.iter_modules(bench.__path__) if not m.name.startswith("_"))


def test_every_area_has_a_benchmark():
    assert {"export", "ingest", "ocean", "replay", "run", "sim", "ukf"} <= set(NAMES)


@pytest.mark.parametrize("name", NAMES)
def test_benchmark_module_imports(name):
    assert callable(importlib.import_module(f"bench.{name}").main)

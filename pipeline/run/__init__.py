"""Orchestration: deployment descriptors (catalog), the stage registry, the manifest of content
hashes, the lock, the executor (sync | threads | local dask | tcp://) and the stage-by-stage driver.

The names below are imported on first use, so that ``pipeline.run.registry`` (the stage names of
``glider-replay run --help``) loads without the driver and the catalog."""

from __future__ import annotations

import importlib

_NAMES = {"Deployment": "catalog", "find_descriptors": "catalog", "load_descriptor": "catalog",
          "DeploymentSummary": "summary", "RunSummary": "summary", "run": "driver"}


def __getattr__(name: str):
    if name in _NAMES:
        return getattr(importlib.import_module(f"pipeline.run.{_NAMES[name]}"), name)
    raise AttributeError(f"module 'pipeline.run' has no attribute {name!r}")


__all__ = ["Deployment", "DeploymentSummary", "RunSummary", "find_descriptors", "load_descriptor", "run"]

"""Orchestration: deployment descriptors (catalog), the manifest of content hashes, the lock,
the executor (sync | threads | local dask | tcp://) and the stage-by-stage driver."""

from pipeline.run.catalog import Deployment, find_descriptors, load_descriptor
from pipeline.run.driver import DeploymentSummary, RunSummary, run

__all__ = ["Deployment", "DeploymentSummary", "RunSummary", "find_descriptors", "load_descriptor", "run"]

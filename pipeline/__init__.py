"""glider-replay: replay Slocum glider navigation with on-board and ocean-model aiming.

Stages (each a plain typed function, see ``docs/architecture.md``):
ingest -> fetch -> replay (aiming + UKF) -> report / export, driven by ``pipeline.run``.
"""

from pathlib import Path

__version__ = "0.1.0"

#: the folder holding the package: the project checkout when run from one (tests, ../shared). The
#: defaults a user meets (catalog/deployments, out/) come from the working directory instead.
PROJECT_ROOT = Path(__file__).resolve().parents[1]

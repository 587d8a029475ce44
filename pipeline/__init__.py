"""glider-replay: replay Slocum glider navigation with on-board and ocean-model aiming.

Stages (each a plain typed function, see ``docs/architecture.md``):
ingest -> fetch -> replay (aiming + UKF) -> report / export, driven by ``pipeline.run``.
"""

__version__ = "0.1.0"

"""Error classes. Every message names the file (or key) and the problem, and how to fix it."""

from __future__ import annotations


class PipelineError(Exception):
    """Base class of every error the pipeline raises on purpose (the CLI prints these
    without a traceback and exits with status 2)."""


class ConfigError(PipelineError):
    """A catalog descriptor, scenario or parameter is invalid."""


class IngestError(PipelineError):
    """An input file cannot be read or makes no sense."""


class MissingCacheError(IngestError):
    """Slocum binaries with factored headers need sensor-list cache files that are missing.

    Attributes
    ----------
    missing : dict[str, list[str]]
        Cache file name (e.g. ``8d3aed90.cac``) -> the data files that need it.
    """

    def __init__(self, missing: dict[str, list[str]], cache_dirs: list[str]):
        self.missing = missing
        lines = [f"  {cac}: needed by {', '.join(sorted(files))}" for cac, files in sorted(missing.items())]
        super().__init__(
            f"{len(missing)} Slocum sensor-cache file(s) not found in {', '.join(cache_dirs) or '(no cache dir)'}:\n"
            + "\n".join(lines)
            + "\nCopy them from the glider's dockserver (from-glider/cache) and pass --cache-dir."
        )


class NotCoveredError(PipelineError):
    """An ocean source does not cover a requested point or segment."""


class OutsideTemporalCoverageError(NotCoveredError):
    """Requested times lie outside the ocean source's time coverage."""


class OutsideSpatialCoverageError(NotCoveredError):
    """Requested positions lie outside the ocean source's grid (or on land)."""


class FetchError(PipelineError):
    """A remote or local ocean source could not be read after the retries."""


class ReplayError(PipelineError):
    """A replay input is missing or inconsistent."""


class CorruptFileError(PipelineError):
    """A file the pipeline wrote (a table, a record) cannot be read back: the message names it
    and says what to delete so that the stage that writes it runs again."""


class LockedError(PipelineError):
    """Another run holds the deployment's lock."""

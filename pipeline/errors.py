"""Error classes. Every message names the file (or key) and the problem, and how to fix it."""

from __future__ import annotations


class PipelineError(Exception):
    """Base class of every error the pipeline raises on purpose (the CLI prints these
    without a traceback and exits with status 2).

    Two families say what failed: :class:`ConfigError` (what the user wrote: a descriptor,
    scenario, option or parameter) and :class:`DataError` (what a data file holds: an archive
    file, an ocean product, a table or record the pipeline wrote). The stages' own classes
    (:class:`ReplayError`, :class:`ExportError`, :class:`ReportError`) say which stage found
    its inputs missing or inconsistent.
    """


class ConfigError(PipelineError):
    """A catalog descriptor, scenario, option or parameter is invalid."""


class DataError(PipelineError):
    """A data file cannot be read or makes no sense (the message names the file and the record)."""


class IngestError(DataError):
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


class OceanDataError(DataError, ConfigError):
    """An ocean product's file lacks what its kind needs (a variable, an attribute, decodable
    times). Also a :class:`ConfigError`: the catalog entry that names the file is what to fix
    when the file is not the product the entry says it is."""


class FetchError(PipelineError):
    """A remote or local ocean source could not be read after the retries."""


class ReplayError(PipelineError):
    """A replay input is missing or inconsistent."""


class ExportError(ReplayError):
    """An export input (the replay's outputs) is missing or inconsistent, or an export file fails
    its check. A :class:`ReplayError` too: the replay stage's outputs are what is missing."""


class ReportError(ReplayError):
    """A report input (the replay's outputs) is missing or inconsistent. A :class:`ReplayError`
    too: the replay stage's outputs are what is missing."""


class CorruptFileError(DataError):
    """A file the pipeline wrote (a table, a record) cannot be read back: the message names it
    and says what to delete so that the stage that writes it runs again."""


class LockedError(PipelineError):
    """Another run holds the deployment's lock."""

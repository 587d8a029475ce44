"""The export-format registry: every file format the export writes, declared once.

A :class:`ExportFormat` names its format, the file suffix of its per-mission file (its path is
``DeploymentLayout.export_file(mission, suffix)``), its writer and its verifier, each as
``"module:function"`` so that listing the formats (``glider-replay export --help``) imports no
writer. A ``mission`` format's writer is ``write(inputs, geometry, path) -> Written`` (the
mission's :class:`pipeline.export.frames.MissionInputs` and ``MissionGeometry``, computed once
for every format), its verifier ``check(path) -> str | None`` (the problem, None when the file
passes). A ``deployment`` format (OG1) is ``write(deployment_dir, metadata) -> list[Path]``.

The export stage writes every ``mission`` format, the verify stage checks each file with its
format's verifier. A new format is one module that calls :func:`register`
(``docs/architecture.md``, "How to add an export format").
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from pipeline.errors import ConfigError
from pipeline.types import StageScope


@dataclass(frozen=True)
class ExportFormat:
    """One export format (see the module's docstring for the writer and verifier signatures)."""

    name: str
    #: the per-mission file's suffix (``.rrd``); '' for a deployment format
    suffix: str
    #: ``"module:function"`` of the writer
    writer: str
    #: ``"module:function"`` of the verifier ('' when there is none)
    verifier: str = ""
    scope: StageScope = "mission"
    #: one line for ``--help``
    summary: str = ""


def resolve(ref: str) -> Callable:
    """The function ``"module:function"`` names (importing its module)."""
    module, _, attr = ref.partition(":")
    return getattr(importlib.import_module(module), attr)


_FORMATS: dict[str, ExportFormat] = {}


def register(fmt: ExportFormat) -> ExportFormat:
    """Add ``fmt`` (replacing a format of the same name); returns it."""
    clash = [f.name for f in _FORMATS.values() if f.suffix and f.suffix == fmt.suffix and f.name != fmt.name]
    if clash:
        raise ConfigError(f"export format {fmt.name!r}: suffix {fmt.suffix!r} is already format {clash[0]!r}'s")
    _FORMATS[fmt.name] = fmt
    return fmt


def unregister(name: str) -> None:
    """Remove a format (a format a test registered, when the test ends)."""
    _FORMATS.pop(name, None)


def formats(scope: StageScope | None = None) -> list[ExportFormat]:
    """The registered formats (of ``scope``), in registration order."""
    return [f for f in _FORMATS.values() if scope is None or f.scope == scope]


def get(name: str) -> ExportFormat:
    """The format called ``name``; :class:`ConfigError` naming the known ones otherwise."""
    if name not in _FORMATS:
        raise ConfigError(f"unknown export format {name!r} (formats: {', '.join(_FORMATS)})")
    return _FORMATS[name]


def for_file(path: Path) -> ExportFormat | None:
    """The mission format whose files ``path``'s name ends like (the longest suffix that matches;
    None: no format writes such files)."""
    name = path.name.lower()
    return max((f for f in formats("mission") if name.endswith(f.suffix)), key=lambda f: len(f.suffix), default=None)


def writer_modules() -> list[str]:
    """The modules of every mission format's writer (the code the export stage runs), not imported."""
    return [f.writer.partition(":")[0] for f in formats("mission")]


def verifier_modules() -> list[str]:
    """The modules of every mission format's verifier (the code the verify stage runs), not imported."""
    return [f.verifier.partition(":")[0] for f in formats("mission") if f.verifier]


register(ExportFormat("rrd", ".rrd", "pipeline.export.rerun_writer:write_rrd", "pipeline.export.verify:check_rrd",
                      summary="Rerun recording, blueprint embedded (replays/<mission>.rrd)"))
register(ExportFormat("mcap", ".mcap", "pipeline.export.mcap_writer:write_mcap", "pipeline.export.verify:check_mcap",
                      summary="MCAP for Foxglove (replays/<mission>.mcap, replays/foxglove_layout.json)"))
register(ExportFormat("og1", "", "pipeline.export.og1:export_og1", scope="deployment",
                      summary="OceanGliders OG1 1.0 trajectory with the per-segment replay results and IOOS "
                              "Glider DAC depth-averaged current, per glider (netcdf/)"))

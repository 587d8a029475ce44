"""The export stage: per mission, one file per registered export format (:mod:`pipeline.export.formats`:
a Rerun recording and an MCAP file built in) from the replay outputs."""

from __future__ import annotations

from collections.abc import Collection
from pathlib import Path

from pipeline.errors import ConfigError, ExportError
from pipeline.export.formats import ExportFormat, formats, get, resolve
from pipeline.export.frames import Written, load_mission, mission_geometry
from pipeline.export.layout import layout_json
from pipeline.io import atomic_path
from pipeline.layout import DeploymentLayout
from pipeline.log import get_logger, progress
from pipeline.schema import REPLAY

log = get_logger(__name__)


def _chosen(names: Collection[str] | None) -> list[ExportFormat]:
    """The mission formats named (all when None), in registration order."""
    if names is None:
        return formats("mission")
    chosen = [get(n) for n in names]
    wrong = [f.name for f in chosen if f.scope != "mission"]
    if wrong:
        raise ConfigError(f"export format {wrong[0]!r} is written per deployment, not per mission "
                          f"(per-mission formats: {', '.join(f.name for f in formats('mission'))})")
    return [f for f in formats("mission") if f in chosen]


def export_mission(deployment_dir: Path, mission: str, names: Collection[str] | None = None) -> tuple[Written, ...]:
    """Write one mission's file of each registered mission format (``names``: only these), in
    registration order: ``replays/<mission>.rrd``, ``replays/<mission>.mcap``, ...

    The mission's geometry (ENU, ellipses, covariances, arrows) is computed once for every file.
    """
    deployment_dir = Path(deployment_dir)
    inp = load_mission(deployment_dir, mission)
    geom = mission_geometry(inp)
    layout = DeploymentLayout(deployment_dir)
    written = tuple(resolve(f.writer)(inp, geom, layout.export_file(mission, f.suffix)) for f in _chosen(names))
    log.info("%s: %s", mission, ", ".join(f"{w.path.name} ({w.messages} messages)" for w in written))
    return written


def export(deployment_dir: Path, missions: Collection[str] | None = None,
           names: Collection[str] | None = None) -> list[Path]:
    """Export the replays of a deployment's missions (all with a replay table when None) in every
    registered mission format (``names``: only these).

    Writes ``DIR/<dep>/replays/<mission><suffix>`` per mission and registered format
    (``.rrd``, ``.mcap``, ...) and the Foxglove layout ``replays/foxglove_layout.json``; returns
    the files, mission by mission in format order.

    Raises
    ------
    ExportError
        No replay outputs, a requested mission without them, or inconsistent tables.
    ConfigError
        An unknown format name, or a deployment format (og1) among ``names``.
    """
    deployment_dir = Path(deployment_dir)
    layout = DeploymentLayout(deployment_dir)
    _chosen(names)  # an unknown name fails before anything is written
    chosen = layout.select_missions(REPLAY, missions, error=ExportError,
                                    hint=f"run `python -m pipeline replay {deployment_dir}` for them first")
    paths: list[Path] = []
    for mission in progress(chosen, desc="export", unit="mission"):
        paths += [w.path for w in export_mission(deployment_dir, mission, names)]
    with atomic_path(layout.foxglove_layout) as tmp:
        tmp.write_text(layout_json())
    return paths

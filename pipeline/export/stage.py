"""The export stage: per mission, a Rerun recording and an MCAP file from the replay outputs."""

from __future__ import annotations

from collections.abc import Collection
from pathlib import Path

from pipeline.errors import ReplayError
from pipeline.export.frames import Written, load_mission, mission_geometry
from pipeline.export.layout import layout_json
from pipeline.export.mcap_writer import write_mcap
from pipeline.export.rerun_writer import write_rrd
from pipeline.io import atomic_path
from pipeline.layout import DeploymentLayout
from pipeline.log import get_logger, progress
from pipeline.schema import REPLAY

log = get_logger(__name__)
LAYOUT_NAME = "foxglove_layout.json"


def export_mission(deployment_dir: Path, mission: str) -> tuple[Written, Written]:
    """Write ``replays/<mission>.rrd`` and ``replays/<mission>.mcap`` of one mission.

    The mission's geometry (ENU, ellipses, covariances, arrows) is computed once for both files.
    """
    deployment_dir = Path(deployment_dir)
    inp = load_mission(deployment_dir, mission)
    geom = mission_geometry(inp)
    layout = DeploymentLayout(deployment_dir)
    rrd = write_rrd(inp, geom, layout.rrd(mission))
    mcap = write_mcap(inp, geom, layout.mcap(mission))
    log.info("%s: %s (%d rows), %s (%d messages)", mission, rrd.path.name, rrd.messages, mcap.path.name, mcap.messages)
    return rrd, mcap


def export(deployment_dir: Path, missions: Collection[str] | None = None) -> list[Path]:
    """Export the replays of a deployment's missions (all with a replay table when None).

    Writes ``DIR/<dep>/replays/<mission>.rrd`` and ``<mission>.mcap`` per mission and the Foxglove
    layout ``replays/foxglove_layout.json``; returns the .rrd and .mcap paths.

    Raises
    ------
    ReplayError
        No replay outputs, a requested mission without them, or inconsistent tables.
    """
    deployment_dir = Path(deployment_dir)
    layout = DeploymentLayout(deployment_dir)
    available = layout.missions(REPLAY)
    if missions is None:
        chosen = available
        if not chosen:
            raise ReplayError(f"{layout.part_dir(REPLAY)}: no <mission>.parquet replay tables; "
                              f"run `python -m pipeline replay {deployment_dir}` first")
    else:
        chosen = sorted(set(missions))
        lacking = [m for m in chosen if m not in available]
        if lacking:
            raise ReplayError(f"{layout.part_dir(REPLAY)}: no replay tables for missions {lacking} "
                              f"(available: {available or 'none'}); run the replay stage for them first")
    paths: list[Path] = []
    for mission in progress(chosen, desc="export", unit="mission"):
        rrd, mcap = export_mission(deployment_dir, mission)
        paths += [rrd.path, mcap.path]
    with atomic_path(layout.replays_dir / LAYOUT_NAME) as tmp:
        tmp.write_text(layout_json())
    return paths

"""Reports of a replayed deployment: the paper's Tables 1-3 (CSV, Markdown, LaTeX) and figures."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pandas as pd

from pipeline.config import ReportParams, UkfNoise
from pipeline.errors import ReportError
from pipeline.io import read_table
from pipeline.layout import DeploymentLayout
from pipeline.log import get_logger
from pipeline.reports.tables import tables, write_tables
from pipeline.schema import AIMS, REPLAY, TRACKS

log = get_logger(__name__)

__all__ = ["report", "tables"]


def report(deployment_dir: Path, noise: UkfNoise = UkfNoise(), params: ReportParams = ReportParams(),
           fan_out: Callable[[Callable, list[tuple]], list] | None = None) -> list[Path]:
    """Tables and figures of every replayed mission of a deployment.

    Reads ``DIR/<dep>/replay/<mission>.parquet`` (+ ``tracks/<mission>.parquet``, ``aims/``), writes
    ``DIR/<dep>/reports/tables.{csv,md,tex}``, ``reports/figures/*.png`` (with the UKF
    figures of :mod:`pipeline.reports.ukf_figures` for the deployment's UKF ``noise``) and the
    HTML pages ``reports/index.html``, ``reports/missions/<mission>.html``
    (:mod:`pipeline.reports.html`), which link the replays of ``replays/`` that exist. The
    tables also hold Tables 1-3's statistics for every method pair of ``params.pairs``.

    ``fan_out(fn, calls)`` draws the figures (:func:`pipeline.reports.figures.figures`; the run
    hands its workers', :attr:`pipeline.run.registry.StageContext.fan_out`); default: in turn here.

    Returns
    -------
    list of Path
        The files written.
    """
    from pipeline.reports.figures import figures  # matplotlib only when figures are made
    from pipeline.reports.html import write_html
    from pipeline.reports.ukf_figures import ukf_figures

    deployment_dir = Path(deployment_dir)
    layout = DeploymentLayout(deployment_dir)
    files = layout.parts(REPLAY)
    if not files:
        raise ReportError(f"{layout.part_dir(REPLAY)}: no replay/<mission>.parquet files; run the replay stage first "
                          f"(python -m pipeline replay {deployment_dir})")
    frames = [read_table(p) for p in files]
    for p, df in zip(files, frames):
        missing = [c for c in REPLAY.names if c not in df.columns]
        if missing:
            raise ReportError(f"{p}: columns {missing} missing (written by an older version?); re-run "
                              f"the replay stage (python -m pipeline replay {deployment_dir})")
    replay_df = pd.concat(frames, ignore_index=True)
    tracks = {p.stem: p for p in layout.parts(TRACKS)}  # read by the figure jobs
    sources = ", ".join(sorted({f"{s}{' (synthetic)' if syn else ''}" for s, syn in
                                zip(replay_df["ocean_source"], replay_df["ocean_synthetic"]) if s})) or "none"
    aim_files = layout.parts(AIMS)
    aims = pd.concat([read_table(p) for p in aim_files], ignore_index=True) if aim_files else None
    stats = tables(replay_df, aims, params.pairs)
    paths = write_tables(stats, layout.reports_dir, sources, replay_df)
    paths += figures(replay_df, tracks, layout.figures_dir, aims, fan_out)
    paths += list(ukf_figures(layout.figures_dir, noise))
    paths += write_html(deployment_dir, replay_df, stats, sources)  # after the figures it shows
    return paths

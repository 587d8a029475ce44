"""A toy stage, registered by the registry test only: per mission, after replay, a JSON summary
of the replay table (segments, mean actual error). It is this one module plus the test's
``registry.register(STAGE)``; nothing in ``pipeline`` names it."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pipeline.io import read_table, write_json
from pipeline.run.registry import Stage, StageContext, StageResult
from pipeline.schema import REPLAY

NAME = "toy_summary"


def summary_path(ctx: StageContext) -> Path:
    return ctx.layout.stage_file(NAME, ctx.mission, ".json")


def run(ctx: StageContext) -> StageResult:
    rep = read_table(ctx.layout.part(REPLAY, ctx.mission))
    err = rep["actual_error_m"].to_numpy(dtype=float)
    doc = {"mission": ctx.mission, "segments": len(rep),
           "mean_actual_error_m": float(np.nanmean(err)) if np.isfinite(err).any() else None}
    return StageResult((write_json(doc, summary_path(ctx)),), {"segments": len(rep)})


STAGE = Stage(NAME, "mission", run, after=("replay",), summary="toy: a JSON summary of each mission's replay",
              inputs=lambda ctx: [ctx.layout.part(REPLAY, ctx.mission)],
              outputs=lambda ctx: [p for p in [summary_path(ctx)] if p.is_file()])

"""Where a run's time goes, per stage (issue 19, item 1): from the manifests a ``run`` wrote and
its console summary, the stage's wall time over every deployment, the seconds its tasks took,
and which part grows with what: a deployment-level stage's cost per deployment, a mission
stage's fixed cost per mission and cost per segment (least squares over the missions:
``task s = fixed + per_segment x segments``; segments from the mission's ingest record).
"""

from __future__ import annotations

import re
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pipeline.io import read_json

_STAGE_TIME = re.compile(r"(\w+) ([\d.]+) s")


@dataclass
class StageCost:
    stage: str
    level: str  # "deployment" or "mission"
    runs: int  # deployments or missions that ran it
    wall_s: float  # the stage's wall time summed over the deployments (console summary)
    task_s: float  # its tasks' own seconds, summed
    fixed_s: float  # per deployment (deployment stage) or per mission (mission stage)
    per_segment_ms: float  # NaN for deployment stages


def wall_by_stage(summary: str) -> dict[str, float]:
    """``stage -> s`` summed over the summary's per-deployment lines
    (``  name: ingest 2.0 s, aggregate 0.2 s, ...``)."""
    out: dict[str, float] = defaultdict(float)
    for line in summary.splitlines():
        head, _, rest = line.strip().partition(": ")
        if line.startswith("  ") and rest and all(_STAGE_TIME.fullmatch(p) for p in rest.split(", ")):
            for m in _STAGE_TIME.finditer(rest):
                out[m.group(1)] += float(m.group(2))
    return dict(out)


def stage_costs(out_dir: Path, summary: str) -> list[StageCost]:
    """The costs of every stage of the run that wrote ``out_dir`` (its ``*/manifest.json``)."""
    wall = wall_by_stage(summary)
    dep_s: dict[str, list[float]] = defaultdict(list)
    tasks: dict[str, list[tuple[int, float]]] = defaultdict(list)
    for path in sorted(Path(out_dir).glob("*/manifest.json")):
        doc = read_json(path)
        for stage, e in doc["deployment_stages"].items():
            if e.get("status") == "ok":
                dep_s[stage].append(float(e["seconds"]))
        for entries in doc["missions"].values():
            segments = int((entries.get("ingest", {}).get("info") or {}).get("segments", 0))
            for stage, e in entries.items():
                if e.get("status") == "ok":
                    tasks[stage].append((segments, float(e["seconds"])))
    rows = []
    for stage in sorted(set(dep_s) | set(tasks), key=lambda s: -wall.get(s, 0.0)):
        if stage in tasks:
            n, s = (np.array(x, float) for x in zip(*tasks[stage]))
            fixed, per_seg = _fit(n, s)
            rows.append(StageCost(stage, "mission", len(s), wall.get(stage, 0.0), float(s.sum()), fixed,
                                  per_seg * 1e3))
        else:
            s = np.array(dep_s[stage])
            rows.append(StageCost(stage, "deployment", len(s), wall.get(stage, 0.0), float(s.sum()),
                                  float(s.mean()), float("nan")))
    return rows


def _fit(segments: np.ndarray, seconds: np.ndarray) -> tuple[float, float]:
    """(fixed s, s per segment) of the least-squares line. Missions all of about one size (the
    largest under twice the smallest, e.g. the fleet's 100 dives each) do not tell the two
    apart: then (NaN, the mean cost per segment); with no segments at all, (the mean, NaN)."""
    if segments.max() <= 0:
        return float(seconds.mean()), float("nan")
    if segments.max() < 2 * max(segments.min(), 1):
        return float("nan"), float(seconds.sum() / segments.sum())
    per_segment, fixed = np.polyfit(segments, seconds, 1)
    return float(fixed), float(per_segment)


def print_costs(rows: list[StageCost], title: str) -> None:
    print(f"{title}: where the time goes, per stage (fixed: per deployment for deployment stages, per "
          "mission for mission stages, the intercept of task s = fixed + per-segment x segments)")
    print(f"  {'stage':10s} {'level':10s} {'runs':>5s} {'wall s':>7s} {'task s':>7s} {'fixed s':>8s} {'ms/segment':>10s}")
    for r in rows:
        per = "" if np.isnan(r.per_segment_ms) else f"{r.per_segment_ms:.1f}"
        fixed = "n/a" if np.isnan(r.fixed_s) else f"{r.fixed_s:.3f}"
        print(f"  {r.stage:10s} {r.level:10s} {r.runs:5d} {r.wall_s:7.1f} {r.task_s:7.1f} {fixed:>8s} {per:>10s}")
    mission = [r for r in rows if r.level == "mission"]
    if any(np.isnan(r.fixed_s) for r in mission):
        print("  (n/a: the missions are all of about one size, so fixed and per-segment costs cannot be told "
              "apart; ms/segment is then the mean)")
    fixed = sum(r.fixed_s for r in mission)
    print(f"  fixed cost per mission, all mission stages: {'n/a' if np.isnan(fixed) else f'{fixed:.2f} s'}; per "
          f"deployment, its stages: {sum(r.fixed_s for r in rows if r.level == 'deployment'):.2f} s")

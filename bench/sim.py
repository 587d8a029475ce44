"""Simulator benchmark: the demo deployment (both gliders, 26 days, archive + truth + model
hindcast) must simulate in under 30 s on 2 cores (issue 6). Baseline: the same missions flown
one at a time (no vectorisation across gliders/missions)."""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from pipeline.sim import fields, load_scenario, simulate
from pipeline.sim.glider import fly_missions, runs_of

BUDGET_S = 30.0


def _timed(fn):
    w0, c0 = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - w0, time.process_time() - c0


def main() -> None:
    sc = load_scenario("demo")
    with tempfile.TemporaryDirectory() as tmp:
        res, wall, cpu = _timed(lambda: simulate(sc, sc.seed, Path(tmp)))
    print(f"simulate(demo): {res.n_surfacings} surfacings, {len(res.logs)} logs, {len(res.ocean_files)} ocean files: "
          f"{wall:.1f} s wall, {cpu:.1f} s CPU (budget {BUDGET_S:.0f} s) -> {'OK' if wall < BUDGET_S else 'OVER BUDGET'}")
    model = fields.model_field(sc)
    truth = fields.truth_field(sc, model)
    runs = runs_of(sc)
    _, wall_b, cpu_b = _timed(lambda: fly_missions(runs, truth, model, sc.seed))
    print(f"  flight only, {len(runs)} missions batched: {wall_b:.1f} s wall, {cpu_b:.1f} s CPU")
    _, wall_1, cpu_1 = _timed(lambda: [fly_missions([r], truth, model, sc.seed) for r in runs])
    print(f"  baseline, one mission at a time:     {wall_1:.1f} s wall, {cpu_1:.1f} s CPU "
          f"(batching: x{cpu_1 / max(cpu_b, 1e-9):.2f} CPU)")

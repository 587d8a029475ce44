"""Where the replay stage's time goes (issue 19, items 1 and 2): per deployment, the fixed cost
per mission and the cost per segment of ``pipeline.replay.replay`` with every registered aiming
method, and the segments per second per core, each beside its target.

Inputs are made untimed: the demo (simulated from ``catalog/deployments/demo.toml``) and
:data:`SHARED` of ``catalog/shared`` are ingested, fetched (their synthetic ROMS subsets) and
forecast into a temporary folder. Then every mission is replayed alone, in order, in this
process, as a run's worker does (the UKF nodes in the output's node store, empty at the start,
and the memory cache emptied before each deployment); wall and CPU time (this process, all its threads) per mission are fitted
with ``time = fixed + per_segment * segments`` (least squares over the missions). Per core is
segments per CPU second. The load average at start and end says how busy the machine was.
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

import numpy as np

from bench._baseline import ROOT

#: real deployments timed beside the demo: many missions with few segments, and the largest
SHARED = ("salacia-20160919T2028", "modena-20160909T1758", "ramses-20160909T2028")
#: issue 19 targets
TARGET_SEGMENTS_PER_CORE_S = 50.0
TARGET_FIXED_S = 0.3


def _prepare(out: Path) -> list[tuple[str, Path, object]]:
    """(name, deployment dir, ReplayParams) of the demo and :data:`SHARED`, ingested, fetched, forecast."""
    from pipeline.aiming.stage import forecast
    from pipeline.ingest import ingest
    from pipeline.ocean import fetch
    from pipeline.run.catalog import load_descriptor
    from pipeline.sim import load_scenario, simulate

    demo = load_descriptor(ROOT / "catalog" / "deployments" / "demo.toml").with_output(out)
    simulate(load_scenario(demo.simulate.scenario_path), demo.simulate.seed, demo.generated_dir)
    deps = [demo] + [load_descriptor(ROOT / "catalog" / "shared" / f"{n}.toml").with_output(out) for n in SHARED]
    made = []
    for dep in deps:
        res = ingest(list(dep.archive), dep.name, out, cache_dirs=list(dep.cache_dirs))
        if res.n_segments:
            fetch(dep.deployment_dir, dep.ocean, out / "_cache")
            forecast(dep.deployment_dir, dep.replay)
            made.append((dep.name, dep.deployment_dir, dep.replay))
    return made


def _per_mission(dep_dir: Path, params) -> list[tuple[str, int, float, float]]:
    """(mission, segments, wall s, CPU s) of replaying each mission alone."""
    import pipeline.replay.ukf as ukf
    from pipeline.io import read_table
    from pipeline.layout import DeploymentLayout, ukf_cache_dir
    from pipeline.replay import replay

    layout = DeploymentLayout(dep_dir)
    ukf.clear_node_cache()
    rows = []
    for mission in layout.ingested_missions():
        w, c = time.perf_counter(), time.process_time()
        replay(dep_dir, params, missions=[mission], ukf_cache=ukf_cache_dir(dep_dir.parent))
        rows.append((mission, len(read_table(layout.replay(mission))), time.perf_counter() - w, time.process_time() - c))
    return rows


def _fit(segments: np.ndarray, seconds: np.ndarray) -> tuple[float, float]:
    """(fixed s per mission, s per segment) of the least-squares line through the missions."""
    if np.unique(segments).size < 2:
        return float(np.mean(seconds)), float("nan")
    per_segment, fixed = np.polyfit(segments.astype(float), seconds, 1)
    return float(fixed), float(per_segment)


def _mark(ok: bool) -> str:
    return "met" if ok else "NOT met"


def main() -> None:
    import logging

    logging.getLogger("pipeline").setLevel(logging.WARNING)
    load0 = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        deps = _prepare(Path(tmp))
        prep_s = time.perf_counter() - t0
        from pipeline.layout import DeploymentLayout
        from pipeline.replay import replay
        # warm-up: imports, numba kernels loaded from their cache (one mission, untimed)
        replay(deps[0][1], deps[0][2], missions=DeploymentLayout(deps[0][1]).ingested_missions()[:1])
        results = [(name, _per_mission(d, params)) for name, d, params in deps]
    load1 = os.getloadavg()
    print(f"replay stage, every registered aiming method, {os.cpu_count()} cores "
          f"(inputs made in {prep_s:.0f} s, untimed); load average at start {load0[0]:.1f} {load0[1]:.1f} {load0[2]:.1f}")
    print(f"  {'deployment':24s} {'missions':>8s} {'segments':>8s} {'wall s':>7s} {'CPU s':>6s} "
          f"{'seg/s/core':>10s} {'fixed s/mission':>15s} {'ms/segment':>10s}")
    print("  (fixed: the deployment's own fit, its mean when its missions are all of one size; ms/segment: "
          "CPU beyond the pooled fixed cost)")
    sizes = np.concatenate([[r[1] for r in rows] for _, rows in results])
    fixed, per_segment = _fit(sizes, np.concatenate([[r[3] for r in rows] for _, rows in results]))
    for name, rows in results:
        n = np.array([r[1] for r in rows])
        wall = np.array([r[2] for r in rows])
        cpu = np.array([r[3] for r in rows])
        own_fixed, _ = _fit(n, cpu)
        # cost per segment beyond the pooled fixed cost of its missions
        per_seg = (cpu.sum() - fixed * len(rows)) / max(n.sum(), 1)
        print(f"  {name:24s} {len(rows):8d} {int(n.sum()):8d} {wall.sum():7.2f} {cpu.sum():6.2f} "
              f"{n.sum() / cpu.sum():10.1f} {own_fixed:15.3f} {per_seg * 1e3:10.1f}")
    rate = sizes.sum() / sum(r[3] for _, rows in results for r in rows)
    print(f"  all missions pooled: fixed {fixed:.3f} CPU s per mission (target < {TARGET_FIXED_S}) -> "
          f"{_mark(fixed < TARGET_FIXED_S)}, {per_segment * 1e3:.1f} CPU ms per segment; "
          f"{rate:.1f} segments/s per core (target >= {TARGET_SEGMENTS_PER_CORE_S:.0f}) -> "
          f"{_mark(rate >= TARGET_SEGMENTS_PER_CORE_S)}")
    print(f"  load average at end {load1[0]:.1f} {load1[1]:.1f} {load1[2]:.1f} (CPU time, not wall, is "
          "fitted: the other work on the machine stretches wall time)")

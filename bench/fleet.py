"""Fleet scale (issue 19): the simulator's ``fleet`` scenario (20 gliders x 5 missions x 100 dives,
10,000 segments, Dockserver dialogs + mission files + a ROMS hindcast) through ``python -m pipeline
run`` end to end, with 1 and then 2 dask workers, and a no-op re-run.

Each run generates the archive in its ``simulate`` stage (the same files: same scenario and seed),
which the run's summary times on its own and the figures leave out: the pipeline's time is the
run's less its simulate stage. Each run is a fresh process; peak memory is that of the whole
process tree (driver + workers, :class:`bench.run.Peak`).

Targets on 2 cores: the run < 300 s, peak < 2 GiB, the no-op re-run < 5 s.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from bench._stages import print_costs, stage_costs, wall_by_stage
from bench.run import ROOT, timed_run

FLEET = ROOT / "catalog" / "fleet" / "fleet.toml"
TARGET_S, TARGET_NOOP_S, TARGET_MIB = 300.0, 5.0, 2048


def main() -> None:
    load0 = os.getloadavg()
    with tempfile.TemporaryDirectory(prefix="bench-fleet-") as tmp:
        runs, costs = {}, {}
        for workers in (1, 2):
            out = Path(tmp) / f"w{workers}"
            wall_s, peak, text = timed_run([str(FLEET), "--out", str(out), "--workers", str(workers)])
            runs[workers] = (wall_s, peak, wall_by_stage(text))
            costs[workers] = stage_costs(out, text)
        noop_s, noop_peak, _ = timed_run([str(FLEET), "--out", str(Path(tmp) / "w2"), "--workers", "2"])
    load1 = os.getloadavg()
    print(f"load average at start {load0[0]:.2f}, at end {load1[0]:.2f} (1 min)")
    n = 10_000
    for workers, (wall_s, peak, stages) in runs.items():
        sim_s = stages.get("simulate", 0.0)
        pipe_s = wall_s - sim_s
        print(f"{workers} worker(s): {wall_s:6.1f} s in all; generating the archive {sim_s:5.1f} s; the pipeline "
              f"{pipe_s:6.1f} s = {n / pipe_s:5.1f} segments/s (target < {TARGET_S:.0f} s: "
              f"{'met' if pipe_s < TARGET_S else 'NOT met'}); peak {peak} "
              f"(target < {TARGET_MIB} MiB: {'met' if peak.mib < TARGET_MIB else 'NOT met'})")
        print("   stages: " + ", ".join(f"{k} {v:.1f} s" for k, v in stages.items()))
        print_costs(costs[workers], f"   fleet, {workers} worker(s)")
    (w1, _, s1), (w2, _, s2) = runs[1], runs[2]
    p1, p2 = w1 - s1.get("simulate", 0.0), w2 - s2.get("simulate", 0.0)
    print(f"speed-up of 2 workers over 1 (the pipeline, archive generation left out): {p1 / p2:.2f}x")
    print(f"no-op re-run: {noop_s:.1f} s (target < {TARGET_NOOP_S:.0f} s: {'met' if noop_s < TARGET_NOOP_S else 'NOT met'}); "
          f"peak {noop_peak}")

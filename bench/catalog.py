"""The whole shared catalog from nothing (issue 19, item 3): ``python -m pipeline run
catalog/shared`` (16 real deployments, about 810 segments) in a fresh process and output folder,
then a no-op re-run; wall time, peak memory of the process tree (driver + dask workers;
:class:`bench.run.Peak`)
and, per stage, where the time goes (``bench/_stages.py``).

Targets on 2 cores: the run < 90 s, the fixed cost per mission (all mission stages) < 0.3 s, peak
memory < 2 GiB. Skipped when ``../shared/data`` is not there.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from bench._stages import print_costs, stage_costs
from bench.run import ROOT, SHARED, timed_run

TARGET_S, TARGET_FIXED_S, TARGET_MIB = 90.0, 0.3, 2048


def _mark(ok: bool) -> str:
    return "met" if ok else "NOT met"


def main() -> None:
    if not (ROOT.parent / "shared" / "data").is_dir():
        print("../shared/data is not there: skipped")
        return
    load0 = os.getloadavg()
    with tempfile.TemporaryDirectory(prefix="bench-catalog-") as tmp:
        out = Path(tmp) / "out"
        wall_s, peak, text = timed_run([str(SHARED), "--out", str(out)])
        noop_s, noop_peak, _ = timed_run([str(SHARED), "--out", str(out)])
        rows = stage_costs(out, text)
    load1 = os.getloadavg()
    print(f"load average at start {load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f}, at end {load1[0]:.2f} {load1[1]:.2f} "
          f"{load1[2]:.2f}; {os.cpu_count()} cores")
    print(text.strip().splitlines()[-1])
    print_costs(rows, "shared catalog")
    fixed = sum(r.fixed_s for r in rows if r.level == "mission")
    print(f"shared catalog from nothing: {wall_s:6.1f} s (target < {TARGET_S:.0f} s: {_mark(wall_s < TARGET_S)}); "
          f"fixed cost per mission {fixed:.2f} s (target < {TARGET_FIXED_S}: {_mark(fixed < TARGET_FIXED_S)}); "
          f"peak {peak} (target < {TARGET_MIB} MiB: {_mark(peak.mib < TARGET_MIB)})")
    print(f"no-op re-run: {noop_s:.1f} s, peak {noop_peak}")

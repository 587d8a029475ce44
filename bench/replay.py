"""A_ocean for 300 segments of modena-20160909T1758 (issue 4: < 10 s on 2 cores; issue 14: the
aim solver at least as fast as the fixed point it replaced).

Ingests the real deployment, places a synthetic ROMS hindcast (project generator, coastal field)
over its segments, and times :func:`pipeline.glider.solver.solve_aim` vectorised across all
segments (ours) against the same solver one segment at a time (the per-segment loop, timed on
a subset and scaled) and against the fixed point ``aim_ocean`` of the baseline commit
(``bench._baseline``) on the same segments and file, in a process of its own.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

from pipeline.config import ReplayParams
from pipeline.ingest import ingest
from pipeline.ocean import open_reader
from pipeline.ocean.generator import write_roms
from pipeline.ocean.zoo import from_options
from bench._baseline import BASELINE_COMMIT, checkout, run_python
from pipeline.glider.solver import solve_aim

ROOT = Path(__file__).resolve().parents[1]
SLOCUM = ROOT.parent / "shared" / "data" / "slocum" / "gutils_mod" / "real"
N_SEGMENTS = 300
TARGET_S = 10.0
LOOP_SUBSET = 15


def _segments(work: Path) -> pd.DataFrame:
    ingest([SLOCUM / "binary" / "modena-20160909T1758"], "modena", work, cache_dirs=[SLOCUM / "cac"])
    seg = pd.read_parquet(work / "modena" / "segments.parquet")
    params = ReplayParams()
    seg = seg[np.isfinite(seg["wpt_lat_deg"]) & (seg["range_wpt_m"] <= params.max_dive_s * params.speed_mps)]
    return seg.iloc[np.resize(np.arange(len(seg)), N_SEGMENTS)].reset_index(drop=True)


def _ocean(seg: pd.DataFrame, work: Path):
    lats = np.concatenate([seg["start_lat_deg"], seg["wpt_lat_deg"]])
    lons = np.concatenate([seg["start_lon_deg"], seg["wpt_lon_deg"]])
    lat_range = (lats.min() - 0.1, lats.max() + 0.1)
    lon_range = (lons.min() - 0.1, lons.max() + 0.1)
    t0 = seg["start_time_utc"].min().to_datetime64().astype("datetime64[h]") - np.timedelta64(1, "h")
    t1 = seg["end_time_utc"].max().to_datetime64().astype("datetime64[h]") + np.timedelta64(24, "h")
    times = np.arange(t0, t1, np.timedelta64(1, "h")).astype("datetime64[ns]")
    field = from_options({"field": "coastal", "seed": 1}, lat_range=lat_range, lon_range=lon_range)
    path = write_roms(work / "modena-synthetic.nc", field, lat_range=lat_range, lon_range=lon_range, times=times)
    return open_reader(path), path


_BASELINE = r"""
import json, sys, time
import numpy as np, pandas as pd
from pipeline.config import ReplayParams
from pipeline.ocean import open_reader
from pipeline.replay.aiming import aim_ocean
seg = pd.read_parquet(sys.argv[1]); ocean = open_reader(sys.argv[2]); params = ReplayParams()
args = [seg[c].to_numpy(float) for c in ("start_lat_deg", "start_lon_deg", "wpt_lat_deg", "wpt_lon_deg")]
t0 = seg["start_time_utc"].to_numpy("datetime64[ns]"); depth = seg["max_depth_m"].to_numpy(float)
aim_ocean(*(a[:2] for a in args), t0[:2], ocean, params, depth[:2])
start = time.perf_counter(); aim = aim_ocean(*args, t0, ocean, params, depth)
print(json.dumps({"s": time.perf_counter() - start, "converged": float(aim.converged.mean())}))
"""


def _solve(args, t0, ocean, params, depth):
    n = len(t0)
    return solve_aim(*args, t0, ocean, speed_mps=np.full(n, params.speed_mps), pitch_deg=np.full(n, params.pitch_deg),
                     max_depth_m=np.where(np.isfinite(depth), depth, params.default_max_depth_m),
                     time_step_s=params.time_step_s, tolerance_m=params.tolerance_m,
                     max_flights=params.max_iterations, max_dive_s=params.max_dive_s)


def main() -> None:
    params = ReplayParams()
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        seg = _segments(work)
        ocean, roms_path = _ocean(seg, work)
        args = [seg[c].to_numpy(float) for c in ("start_lat_deg", "start_lon_deg", "wpt_lat_deg", "wpt_lon_deg")]
        t0 = seg["start_time_utc"].to_numpy("datetime64[ns]")
        depth = seg["max_depth_m"].to_numpy(float)
        _solve([a[:2] for a in args], t0[:2], ocean, params, depth[:2])  # warm caches
        start = time.perf_counter()
        aim = _solve(args, t0, ocean, params, depth)
        ours_s = time.perf_counter() - start
        start = time.perf_counter()
        for i in np.linspace(0, N_SEGMENTS - 1, LOOP_SUBSET).astype(int):  # spread over the deployment
            _solve([a[i:i + 1] for a in args], t0[i:i + 1], ocean, params, depth[i:i + 1])
        loop_s = (time.perf_counter() - start) / LOOP_SUBSET * N_SEGMENTS
        seg.to_parquet(work / "segments.parquet")
        with checkout() as base:
            before = run_python(base, _BASELINE, str(work / "segments.parquet"), str(roms_path))
    print(f"A_ocean, {N_SEGMENTS} segments of modena-20160909T1758 (synthetic coastal ROMS, {ocean.name}):")
    print(f"  ours (solver, vectorised): {ours_s:6.2f} s  {N_SEGMENTS / ours_s:7.1f} segments/s  "
          f"(max {aim.flights.max()} flights, {aim.converged.mean():.0%} converged, {aim.inside.mean():.0%} inside)")
    print(f"  per-segment loop (x{N_SEGMENTS} from {LOOP_SUBSET}): {loop_s:6.2f} s  "
          f"{N_SEGMENTS / loop_s:7.1f} segments/s")
    print(f"  baseline {BASELINE_COMMIT} fixed point:  {before['s']:6.2f} s  ({before['converged']:.0%} converged)")
    print(f"  issue targets: < {TARGET_S:.0f} s -> {'met' if ours_s < TARGET_S else 'NOT met'}; at least as fast as "
          f"the baseline -> {'met' if ours_s <= before['s'] else 'NOT met'} (x{before['s'] / ours_s:.2f})")

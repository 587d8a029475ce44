"""Export benchmark: messages per second writing a 300-segment mission's .rrd and .mcap.

Targets (issue 7): MCAP >= 50,000 messages/s, the whole mission's replays (both files) in
under 10 s, memory bounded. Baseline, measured in the same run: the naive Rerun path, one
``rr.log`` per track sample (instead of ``send_columns``), on the mission's first 10,000 samples.
Memory: peak resident set size of a child process exporting the mission, against one exporting
a mission three times as long (bounded = it grows with the one mission's tables, not with what
was written).
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
import uuid
from pathlib import Path

import rerun as rr

from pipeline.export.frames import load_mission, mission_geometry
from pipeline.export.mcap_writer import write_mcap
from pipeline.export.rerun_writer import write_rrd
from pipeline.testing.export_sample import write_synthetic
from pipeline.schema import utc_ns

N_SEGMENTS = 300
MCAP_TARGET_MPS = 50_000
MISSION_TARGET_S = 10.0

_CHILD = """
import resource, sys
from pipeline.export import export
export(sys.argv[1])
print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
"""


def _peak_rss_mib(deployment_dir: Path) -> float:
    out = subprocess.run([sys.executable, "-c", _CHILD, str(deployment_dir)], capture_output=True, text=True, check=True)
    return int(out.stdout.split()[-1]) / 1024.0


def _naive_rerun_mps(inp, path: Path, n_samples: int = 10_000) -> tuple[int, float]:
    """rr.log per track sample (depth scalar + ENU point) on the first ``n_samples``: the baseline
    the columns path replaces."""
    rec = rr.RecordingStream("bench", recording_id=str(uuid.uuid4()))
    rec.set_log_time_enabled(False)
    rec.save(path)
    trk = inp.tracks.iloc[:n_samples]
    ns = utc_ns(trk["time_utc"])
    depth = trk["depth_m"].to_numpy()
    t0 = time.perf_counter()
    for i in range(len(trk)):
        rec.set_time("time", timestamp=ns[i])
        rec.log("track/depth_m", rr.Scalars(depth[i]))
        rec.log("track/glider", rr.Points3D([[0.0, 0.0, -depth[i]]]))
    rec.disconnect()
    return 2 * len(trk), time.perf_counter() - t0


def main() -> None:
    with tempfile.TemporaryDirectory(prefix="bench-export-") as tmp:
        dep = Path(tmp) / "bench"
        mission = write_synthetic(dep, N_SEGMENTS)
        t0 = time.perf_counter()
        inp = load_mission(dep, mission)
        geom = mission_geometry(inp)
        t_geom = time.perf_counter() - t0
        t0 = time.perf_counter()
        rrd = write_rrd(inp, geom, dep / "replays" / f"{mission}.rrd")
        t_rrd = time.perf_counter() - t0
        t0 = time.perf_counter()
        mcap = write_mcap(inp, geom, dep / "replays" / f"{mission}.mcap")
        t_mcap = time.perf_counter() - t0
        n_naive, t_naive = _naive_rerun_mps(inp, Path(tmp) / "naive.rrd")
        total = t_geom + t_rrd + t_mcap
        print(f"mission: {N_SEGMENTS} segments, {len(inp.tracks)} track samples, {len(inp.surfacings)} surfacings")
        print(f"load + geometry (once for both files): {t_geom:.2f} s")
        print(f"rerun .rrd : {rrd.messages:>8d} rows     in {t_rrd:.2f} s = {rrd.messages / t_rrd:>10,.0f} rows/s "
              f"({rrd.path.stat().st_size / 2**20:.1f} MiB)")
        print(f"  baseline rr.log per sample (first 10,000 samples): {n_naive} rows in {t_naive:.2f} s = {n_naive / t_naive:,.0f} rows/s "
              f"(ours x{(rrd.messages / t_rrd) / (n_naive / t_naive):.1f})")
        mps = mcap.messages / t_mcap
        print(f"mcap       : {mcap.messages:>8d} messages in {t_mcap:.2f} s = {mps:>10,.0f} msg/s "
              f"({mcap.path.stat().st_size / 2**20:.1f} MiB)  target >= {MCAP_TARGET_MPS:,}: "
              f"{'PASS' if mps >= MCAP_TARGET_MPS else 'FAIL'}")
        print(f"whole mission's replays: {total:.2f} s  target < {MISSION_TARGET_S:.0f} s: "
              f"{'PASS' if total < MISSION_TARGET_S else 'FAIL'}")
        rss1 = _peak_rss_mib(dep)
        dep3 = Path(tmp) / "bench3"
        write_synthetic(dep3, 3 * N_SEGMENTS)
        rss3 = _peak_rss_mib(dep3)
        print(f"peak RSS of a child exporting it: {rss1:.0f} MiB; a {3 * N_SEGMENTS}-segment mission: {rss3:.0f} MiB "
              f"(x{rss3 / rss1:.2f} for x3 the data)")


if __name__ == "__main__":
    main()

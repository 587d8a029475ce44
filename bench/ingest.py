"""Ingest of the largest shared deployment (modena-20160909T1758, 687 sbd + tbd files) against
dbdreader's own read of the same files and sensors (MultiDBD), in the same run. Target: <= 1.5x."""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DATA = (ROOT / ".." / "shared" / "data" / "slocum" / "gutils_mod" / "real").resolve()
DEPLOYMENT = DATA / "binary" / "modena-20160909T1758"
RUNS = 7


def baseline_read(files: list[Path], cache_dirs: list[Path]) -> float:
    """dbdreader's own read: MultiDBD over every file, the ingest's sensors (those the files have)."""
    import dbdreader

    from pipeline.ingest.files import CacheDir
    from pipeline.ingest.slocum import ENG_SENSORS, SCI_SENSORS

    with CacheDir(cache_dirs) as cache:
        t0 = time.perf_counter()
        m = dbdreader.MultiDBD(filenames=[str(f) for f in files], cacheDir=str(cache.path))
        eng = [s for s in ENG_SENSORS if s in m.parameterNames["eng"]]
        sci = [s for s in SCI_SENSORS if s in m.parameterNames["sci"]]
        m.get(*eng, decimalLatLon=False, discardBadLatLon=False)
        m.get(*sci, decimalLatLon=False, discardBadLatLon=False)
        m.close()
        return time.perf_counter() - t0


def ours(out: Path) -> tuple[float, object]:
    from pipeline.ingest import ingest

    t0 = time.perf_counter()
    res = ingest([DEPLOYMENT], "modena-20160909T1758", out)
    return time.perf_counter() - t0, res


def main() -> None:
    from pipeline.ingest.files import discover, find_cache_dirs

    files = [f for f in discover([DEPLOYMENT]) if f.suffix.lower() in (".sbd", ".tbd")]
    dirs = find_cache_dirs(files)
    baseline_read(files[:4], dirs)  # warm imports and the page cache for both
    with tempfile.TemporaryDirectory() as tmp:
        ours(Path(tmp) / "warm")
        pairs = []  # baseline and ours in turn, so that a change of the machine's load hits both
        for i in range(RUNS):
            base = baseline_read(files, dirs)
            mine, res = ours(Path(tmp) / f"run{i}")
            pairs.append((base, mine))
    base, mine = (float(np.median([p[k] for p in pairs])) for k in (0, 1))
    ratio = float(np.median([m / b for b, m in pairs]))
    print(f"files: {len(files)} ({DEPLOYMENT.name}); {RUNS} runs of each, in turn; medians")
    print(f"dbdreader MultiDBD read of the same files and sensors: {base:.3f} s")
    print(f"ingest (read + surfacings + segments + Parquet):       {mine:.3f} s "
          f"({res.n_surfacings} surfacings, {res.n_segments} segments, {len(res.missions)} missions)")
    print(f"ratio ingest / dbdreader (median of the {RUNS} pairs): {ratio:.2f}x "
          f"(min {min(m / b for b, m in pairs):.2f}x, max {max(m / b for b, m in pairs):.2f}x; target <= 1.5x)")
    long_number_line()


def long_number_line() -> None:
    """A Dockserver log whose GPS line holds a number of 30,000 digits (issue 15: 31 s with the
    old, quadratic number pattern): the parsers are linear in the line's length."""
    from pipeline.ingest.dockserver import parse_log

    with tempfile.TemporaryDirectory() as tmp:
        times = []
        for digits in (3_000, 30_000, 300_000):
            p = Path(tmp) / f"long{digits}.log"
            p.write_text("Vehicle Name: rusalka\nCurr Time: Thu Jul 19 15:41:50 2012 MT:   34130\n"
                         f"GPS Location:  {'1' * digits} N -11834.284 E measured     54.489 secs ago\n"
                         f"   sensor:m_battery(volts)={'9' * digits}x secs ago\n")
            t0 = time.perf_counter()
            parse_log(p, "d")
            times.append(time.perf_counter() - t0)
    print("Dockserver log with a GPS line of 3,000 / 30,000 / 300,000 digits: "
          + " / ".join(f"{t * 1e3:.1f} ms" for t in times) + " (linear in the length; the old number pattern took 31 s at 30,000)")


if __name__ == "__main__":
    main()

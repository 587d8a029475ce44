"""NetCDF from several threads of one process (the ``threads`` scheduler runs mission stages so):
netCDF-C and HDF5 are not thread-safe, so the project's NetCDF work holds one lock
(``pipeline.io.NETCDF_LOCK``). Without it two fetches writing their synthetic ROMS files, or
opening a file through xarray, at once crashed the process (a segmentation fault). The threads run in a
child process, whose crash the test then reports instead of dying with it."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

_CHILD = textwrap.dedent("""
    import sys
    from concurrent.futures import ThreadPoolExecutor
    from pathlib import Path

    import numpy as np

    from pipeline.ocean import open_reader, write_roms
    from pipeline.ocean.open import _read_file_times
    from pipeline.ocean.zoo import from_options

    out = Path(sys.argv[1])
    box = {"lat_range": (29.0, 29.4), "lon_range": (-88.4, -88.0)}
    field = from_options({"field": "coastal", "seed": 1}, **box)
    times = np.arange(np.datetime64("2020-01-01T00"), np.datetime64("2020-01-02T00"), np.timedelta64(1, "h"))
    first = write_roms(out / "first.nc", field, times=times, **box)

    def work(k):
        for n in range(6):
            path = write_roms(out / f"w{k}-{n}.nc", field, times=times, **box)
            reader = open_reader(first)  # xarray's opens and reads beside the other threads' writes
            try:
                assert reader.sample(times[3:4], [29.2], [-88.2], [5.0]).ok.all()
            finally:
                reader.close()
            assert _read_file_times(str(path)).size == times.size
        return k

    with ThreadPoolExecutor(4) as pool:
        assert sorted(pool.map(work, range(4))) == [0, 1, 2, 3]
    print("ok")
""")


def test_netcdf_writes_and_reads_from_several_threads_do_not_crash(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(ROOT), "PYTHONFAULTHANDLER": "1"}
    proc = subprocess.run([sys.executable, "-c", _CHILD, str(tmp_path)], cwd=ROOT, capture_output=True, text=True,
                          timeout=300, env=env)
    assert proc.returncode == 0 and proc.stdout.strip() == "ok", (proc.returncode, proc.stderr[-3000:])

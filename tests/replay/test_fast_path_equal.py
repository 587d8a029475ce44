"""The replay's fast paths give the outputs of the slow ones (issue 19, item 5: nothing gets
faster by doing less).

Fast paths: a fetched subset read once and kept stacked (``pipeline.ocean.gridded.WHOLE_BYTES``)
instead of read and stacked per sample call through the snapshot cache; UKF depth nodes resumed
from their cached filter state (``pipeline.replay.ukf._NODE_STATES``) instead of rerun from the
start. The slow paths are switched on by setting ``WHOLE_BYTES`` to 0 and by a state cache that
keeps nothing; both replays start from an empty node cache. REPLAY, AIMS and TRACKS are compared
on a real deployment (two missions of salacia-20160919T2028, a synthetic ROMS fetched for them)
and on the synthetic fixture of ``conftest.py`` through a generated ROMS file.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import pipeline.ocean.gridded as gridded
import pipeline.replay.ukf as ukf
from pipeline.config import OceanSourceSpec, ReplayParams
from pipeline.ingest import ingest
from pipeline.io import read_table
from pipeline.ocean import open_reader, write_roms
from pipeline.ocean import fetch
from pipeline.ocean.zoo import from_options
from pipeline.replay import replay

#: largest difference allowed between the fast and the slow path (relative; absolute 1e-9 of the
#: unit near zero): in practice they agree bit for bit
RTOL = 1e-12
ATOL = 1e-9
SALACIA = "salacia-20160919T2028"
MISSIONS = ("salacia-2016-263-1", "salacia-2016-273-2")
SPEC = OceanSourceSpec(name="synthetic-coastal", location="synthetic", synthetic={"field": "coastal", "seed": 1})


class _Forgetful(dict):
    """A node-state cache that keeps nothing: every longer node is run again from the start."""

    def __setitem__(self, key, value) -> None:
        pass


def _tables(dep: Path) -> dict[str, pd.DataFrame]:
    return {t: pd.concat([read_table(p) for p in sorted((dep / t).glob("*.parquet"))], ignore_index=True)
            for t in ("replay", "aims", "tracks")}


def _replay_both(monkeypatch, dep: Path, params: ReplayParams, ocean=None) -> tuple[dict, dict]:
    """(fast, slow) output tables of replaying ``dep``; ``ocean`` makes a fresh reader per run."""
    ukf._NODES.clear()
    replay(dep, params, ocean=ocean() if ocean else None)
    fast = _tables(dep)
    with monkeypatch.context() as m:
        m.setattr(gridded, "WHOLE_BYTES", 0)
        m.setattr(ukf, "_NODE_STATES", _Forgetful())
        ukf._NODES.clear()
        replay(dep, params, ocean=ocean() if ocean else None)
        slow = _tables(dep)
    return fast, slow


def _assert_equal(fast: dict, slow: dict) -> None:
    worst = 0.0
    for name in fast:
        a, b = fast[name], slow[name]
        assert list(a.columns) == list(b.columns) and len(a) == len(b), name
        for col in a.columns:
            if pd.api.types.is_float_dtype(a[col]):
                x, y = a[col].to_numpy(float), b[col].to_numpy(float)
                np.testing.assert_allclose(x, y, rtol=RTOL, atol=ATOL, equal_nan=True, err_msg=f"{name}.{col}")
                both = np.isfinite(x) & np.isfinite(y)
                worst = max(worst, float(np.max(np.abs(x[both] - y[both]), initial=0.0)))
            else:
                pd.testing.assert_series_equal(a[col], b[col], obj=f"{name}.{col}")
    print(f"fast vs slow path: largest difference {worst:.3g} (tolerance rtol {RTOL:g}, atol {ATOL:g})")


def test_real_deployment_fast_path_equals_slow_path(shared_data, tmp_path, monkeypatch):
    real = shared_data / "slocum" / "gutils_mod" / "real"
    dep = ingest([real / "binary" / SALACIA], SALACIA, tmp_path, cache_dirs=[real / "cac"]).deployment_dir
    fetch(dep, SPEC, tmp_path / "_cache", missions=list(MISSIONS))
    params = ReplayParams()
    for mission in sorted(p.stem for p in (dep / "segments").glob("*.parquet")):
        if mission not in MISSIONS:  # only the fetched missions are replayed
            (dep / "segments" / f"{mission}.parquet").unlink()
    fast, slow = _replay_both(monkeypatch, dep, params)
    assert len(fast["replay"]) > 5 and np.isfinite(fast["replay"]["aim_ocean_lat_deg"]).any()
    _assert_equal(fast, slow)


def test_synthetic_fixture_fast_path_equals_slow_path(deployment, tmp_path, monkeypatch):
    seg = pd.concat([read_table(p) for p in sorted((deployment / "segments").glob("*.parquet"))])
    lat_range = (seg["start_lat_deg"].min() - 0.1, seg["start_lat_deg"].max() + 0.1)
    lon_range = (seg["start_lon_deg"].min() - 0.1, seg["start_lon_deg"].max() + 0.1)
    times = np.arange(np.datetime64("2016-09-09T12:00"), np.datetime64("2016-09-11T12:00"),
                      np.timedelta64(1, "h")).astype("datetime64[ns]")
    field = from_options({"field": "coastal", "seed": 3}, lat_range=lat_range, lon_range=lon_range)
    path = write_roms(tmp_path / "model.nc", field, lat_range=lat_range, lon_range=lon_range, times=times)
    fast, slow = _replay_both(monkeypatch, deployment, ReplayParams(), ocean=lambda: open_reader(path))
    assert np.isfinite(fast["replay"]["aim_ocean_lat_deg"]).sum() >= 5
    _assert_equal(fast, slow)


@pytest.mark.parametrize("split", [1, 700, 2999])
def test_resumed_node_equals_a_run_from_the_start(split):
    from pipeline.config import UkfNoise
    from pipeline.replay.ukf import fast, model

    su = model.setup(UkfNoise(), max_depth_m=60.0, pitch_deg=26.0, speed_mps=ukf.PAPER_SPEED_MPS)
    args = (su, np.array([20.0, 33.1]), np.radians([26.0, 24.0]), np.array([0.2, 0.25]))
    whole, end = fast.run_series(*args, np.array([3000, 2000]))
    part, state = fast.run_series(*args, np.array([split, min(split, 2000)]))
    rest, end2 = fast.run_series(*args, np.array([3000, 2000]), state)
    for i in range(2):
        np.testing.assert_array_equal(np.concatenate([part[i], rest[i][1:]]), whole[i])
    np.testing.assert_array_equal(end2, end)

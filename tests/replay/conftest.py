"""A synthetic ingested deployment (segments partitions) for the replay tests."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pipeline import geo
from pipeline.io import write_table
from pipeline.schema import SEGMENTS


def make_segments(n: int = 6, lat: float = 34.0, lon: float = -120.0, seed: int = 0,
                  mission: str = "g-2016-253-0") -> pd.DataFrame:
    """Segments of schema SEGMENTS: L near (lat, lon), W within 3 km, end fixes ~200 m from W."""
    rng = np.random.default_rng(seed)
    la, lo = lat + rng.normal(0, 0.01, n), lon + rng.normal(0, 0.01, n)
    wa, wo = geo.offset(la, lo, rng.uniform(-3000, 3000, n), rng.uniform(-3000, 3000, n))
    fa, fo = geo.offset(wa, wo, rng.normal(0, 200, n), rng.normal(0, 200, n))
    t0 = pd.Timestamp("2016-09-09T18:00Z") + pd.to_timedelta(np.arange(n) * 4.0, "h")
    d = {c: np.full(n, np.nan) for c in SEGMENTS.names}
    d.update(
        deployment=["t"] * n, glider=["g"] * n, mission=[mission] * n, segment_id=np.arange(n, dtype=np.int32),
        start_surfacing_id=np.arange(n, dtype=np.int32), end_surfacing_id=np.arange(1, n + 1, dtype=np.int32),
        start_time_utc=t0, end_time_utc=t0 + pd.Timedelta("3h"), start_lat_deg=la, start_lon_deg=lo,
        wpt_lat_deg=wa, wpt_lon_deg=wo, end_lat_deg=fa, end_lon_deg=fo,
        water_vx_mps=rng.normal(0, 0.05, n), water_vy_mps=rng.normal(0, 0.05, n), max_depth_m=np.full(n, 50.0),
        heading_deg=rng.uniform(0, 360, n), duration_s=np.full(n, 10800.0),
        range_wpt_m=geo.inverse(la, lo, wa, wo)[0],
        water_v_source=["postfix"] * n, current_correction=[None] * n, current_correction_source=["none"] * n,
        avg_speed_source=["none"] * n, is_dive=np.ones(n, bool), dive_source=["depth"] * n,
        underwater_s=np.full(n, 10500.0), surface_reason=["waypoint"] * n)
    return pd.DataFrame(d)


def write_deployment(root: Path, segments: dict[str, pd.DataFrame]) -> Path:
    """An ingested deployment folder holding the given per-mission segments."""
    for mission, seg in segments.items():
        write_table(seg, root / "segments" / f"{mission}.parquet", SEGMENTS.schema)
    return root


@pytest.fixture
def factories():
    """(make_segments, write_deployment) for tests that build their own deployment."""
    return make_segments, write_deployment


@pytest.fixture
def deployment(tmp_path) -> Path:
    """Two missions; mission A's segment 2 has no waypoint, segment 0 no current estimate."""
    a = make_segments(6, seed=1, mission="g-2016-253-0")
    a.loc[2, ["wpt_lat_deg", "wpt_lon_deg"]] = np.nan
    a.loc[0, ["water_vx_mps", "water_vy_mps"]] = np.nan
    b = make_segments(4, seed=2, mission="g-2016-260-1")
    return write_deployment(tmp_path / "t", {"g-2016-253-0": a, "g-2016-260-1": b})

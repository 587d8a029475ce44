"""What the firmware did, checked against the glider's own logs: each expectation is recomputed
here straight from dbdreader with plain loops over the records, not with the ingest code."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from pyproj import Geod

from pipeline.ingest import ingest
from pipeline.ingest.dives import through_water_speed_mps
from tests.conftest import SLOCUM

MODENA15 = SLOCUM / "secoora_gutils" / "modena-20150625T0000" / "delayed" / "binary"
MODENA15_CAC = SLOCUM / "secoora_gutils" / "cac"
COMET = SLOCUM / "gliderflight_comet" / "data" / "dbd"


def _records(folder, cache, *sensors):
    """{sensor: [(time_s, value), ...]} over every dbd of a folder, time-sorted (dbdreader)."""
    import dbdreader

    m = dbdreader.MultiDBD(filenames=sorted(str(p) for p in folder.glob("*.dbd")), cacheDir=str(cache))
    out = {}
    for name in sensors:
        t, v = m.get(name, decimalLatLon=False, discardBadLatLon=False)  # raw DDMM positions
        out[name] = sorted(zip(t.tolist(), v.tolist()))
    m.close()
    return out


def _last_before(series, t, strict=False):
    best = None
    for ts, v in series:
        if ts < t or (ts == t and not strict):
            best = (ts, v)
        else:
            break
    return best


@pytest.fixture(scope="module")
def modena15(tmp_path_factory):
    out = tmp_path_factory.mktemp("modena15")
    ingest([MODENA15], "m15", out, cache_dirs=[MODENA15_CAC])
    d = out / "m15"
    return pd.read_parquet(d / "surfacings.parquet"), pd.read_parquet(d / "segments.parquet")


@pytest.fixture(scope="module")
def modena15_logs():
    return _records(MODENA15, MODENA15_CAC, "x_dr_state", "m_water_vx", "m_water_vy", "m_lat", "m_lon",
                    "u_use_current_correction")


def test_modena15_current_in_force_is_the_postfix_update(modena15, modena15_logs):
    """Where a stay logs the x_dr_state 3 -> 4 transition, water_v* is the m_water_vx/vy of
    that record (modena's dbd files log every change)."""
    surf, _ = modena15
    state, vx, vy = modena15_logs["x_dr_state"], modena15_logs["m_water_vx"], modena15_logs["m_water_vy"]
    posts = [t for (t0, a), (t, b) in zip(state, state[1:]) if a == 3 and b == 4]
    first = surf["time_utc"].astype("int64").to_numpy() / 1e9
    checked = 0
    for k, row in surf.iterrows():
        lo = first[k] - 120.0
        hi = first[k + 1] - 120.0 if k + 1 < len(surf) else math.inf
        mine = [t for t in posts if lo <= t < hi]
        if not mine:
            continue
        t = mine[-1]
        ex, ey = dict(vx).get(t), dict(vy).get(t)
        if ex is None:  # the value did not change at the transition: the one held then
            ex, ey = _last_before(vx, t)[1], _last_before(vy, t)[1]
        assert row["water_v_source"] == "postfix"
        assert row["water_vx_mps"] == pytest.approx(ex, abs=1e-9) and row["water_vy_mps"] == pytest.approx(ey, abs=1e-9)
        checked += 1
    assert checked >= 25


def test_modena15_switch_off_and_not_a_dive(modena15, modena15_logs):
    _, seg = modena15
    assert (seg["current_correction"] == False).all()  # noqa: E712 - nullable boolean column
    assert (seg["current_correction_source"] == "binary").all()
    state = modena15_logs["x_dr_state"]
    t0 = seg["start_time_utc"].astype("int64").to_numpy() / 1e9
    t1 = seg["end_time_utc"].astype("int64").to_numpy() / 1e9
    expected = [any(a <= t < b and v == 1 for t, v in state) for a, b in zip(t0, t1)]
    assert seg["is_dive"].tolist() == expected
    assert (seg["dive_source"] == "x_dr_state").all()
    assert sum(not e for e in expected) == 9  # the 9 surface drifts the issue counted


def test_modena15_dr_error_from_m_lat_m_lon(modena15, modena15_logs):
    """DR error = geodesic |first fix - last m_lat/m_lon logged before it| (DDMM -> degrees by hand)."""
    surf, _ = modena15
    geod = Geod(ellps="WGS84")

    def deg(ddmm):
        sign = -1.0 if ddmm < 0 else 1.0
        a = abs(ddmm)
        return sign * (int(a // 100) + (a - 100 * int(a // 100)) / 60.0)

    lat = [r for r in modena15_logs["m_lat"] if abs(r[1]) < 9000]  # 69696969: no value
    lon = [r for r in modena15_logs["m_lon"] if abs(r[1]) < 18000]
    last_fix = surf["last_fix_time_utc"].astype("int64").to_numpy() / 1e9
    n = 0
    for k, row in surf.iterrows():
        t = row["time_utc"].value / 1e9
        a, b = _last_before(lat, t - 1.0), _last_before(lon, t - 1.0)
        if a is None or (k > 0 and a[0] < last_fix[k - 1]) or not np.isfinite(row["dr_error_m"]):
            continue
        la, lo = deg(a[1]), deg(b[1])
        _, _, dist = geod.inv(row["gps_lon_deg"], row["gps_lat_deg"], lo, la)
        assert abs(row["dr_error_m"] - dist) < 5.0, (k, row["dr_error_m"], dist)
        n += 1
    assert n >= 40


@pytest.fixture(scope="module")
def comet(tmp_path_factory):
    out = tmp_path_factory.mktemp("comet")
    ingest([COMET], "comet", out)
    return pd.read_parquet(out / "comet" / "segments.parquet"), pd.read_parquet(out / "comet" / "surfacings.parquet")


def test_comet_avg_speed_is_m_avg_speed_at_dive_start(comet):
    seg, surf = comet
    logs = _records(COMET, COMET, "m_avg_speed", "m_depth")
    depth = logs["m_depth"]
    for _, row in seg.iterrows():
        l_time = row["start_time_utc"].value / 1e9
        nxt = row["end_time_utc"].value / 1e9
        dive = next((t for t, d in depth if l_time < t < nxt and d >= 3.0), l_time)
        expected = _last_before(logs["m_avg_speed"], dive)[1]
        assert row["avg_speed_source"] == "binary"
        # m_avg_speed changes by ~2e-5 m/s a record; dbdreader's per-file read (ingest) and its
        # MultiDBD read (here) can differ by the record at a file start, the dive start itself
        assert row["avg_speed_mps"] == pytest.approx(expected, abs=2e-4)


def test_through_water_fallback_agrees_with_m_avg_speed(comet):
    """The fallback speed (previous dive's DR displacement less the current's drift, over its
    underwater time) against the firmware's own m_avg_speed on comet: within 6 %."""
    seg, _ = comet
    mine = through_water_speed_mps(seg, seg["underwater_s"].to_numpy())
    own = seg["avg_speed_mps"].to_numpy()
    ok = np.isfinite(mine)
    assert ok.sum() >= 12
    rel = np.abs(mine[ok][:-1] - own[ok][1:]) / own[ok][1:]  # m_avg_speed at the next dive's start
    assert np.median(rel) < 0.06 and rel.max() < 0.1

"""A deployment of Dockserver logs in a generated ROMS file of uniform current (grid rotated by
30 deg), run through ingest, fetch and replay: every segment's A_ocean is known in closed form,
A = W - v T with |W - L - v T| = U T (written out here)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from pipeline import geo
from pipeline.config import OceanSourceSpec, ReplayParams
from pipeline.ingest import ingest
from pipeline.io import read_table
from pipeline.ocean import fetch
from pipeline.ocean.generator import write_roms
from pipeline.ocean.zoo import UniformCurrent
from pipeline.replay import replay

CURRENT_MPS, CURRENT_TO_DEG = 0.15, 70.0
START = pd.Timestamp("2020-04-09T00:00Z")
L0 = (33.30, -118.40)
#: segment -> bearing of W from L relative to the current's direction (180: W upstream, opposing)
RELATIVE_DEG = {0: 180.0, 1: 90.0, 2: 0.0}
RANGE_M = 1000.0


def _ddmm(x: float) -> str:
    a = abs(x)
    return f"{'-' if x < 0 else ''}{int(a):d}{(a - int(a)) * 60:06.3f}"


def _dialog(t: pd.Timestamp, lat, lon, wlat, wlon, k: int) -> str:
    return "\r\n".join([
        "Because:Hit a waypoint [behavior surface_4 start_when = 8.0]",
        f"MissionName:UNI.MI MissionNum:tst-2020-100-0-{k} (0001.{k:04d})",
        "Vehicle Name: tst",
        f"Curr Time: {t.strftime('%a %b %d %H:%M:%S %Y')} MT: {1000 + k}",
        f"GPS Location: {_ddmm(lat)} N {_ddmm(lon)} E measured 5.000 secs ago",
        f"Waypoint: ({_ddmm(wlat)},{_ddmm(wlon)}) Range: {RANGE_M:.0f}m, Bearing: 0deg, Age: 0:0h:m", ""])


@pytest.fixture(scope="module")
def deployment(tmp_path_factory):
    root = tmp_path_factory.mktemp("uniform")
    d = math.radians(CURRENT_TO_DEG)
    field = UniformCurrent(u_east_mps=CURRENT_MPS * math.sin(d), v_north_mps=CURRENT_MPS * math.cos(d))
    times = START.to_datetime64() + np.arange(0, 73, 6) * np.timedelta64(1, "h")
    roms = write_roms(root / "uniform.nc", field, lat_range=(33.1, 33.5), lon_range=(-118.65, -118.15),
                      times=times.astype("datetime64[ns]"), resolution_m=1500.0, bathymetry=300.0,
                      velocity_digits=7, angle_deg=30.0)
    lines, lat, lon = [], *L0
    for k in range(4):
        t = START + pd.Timedelta(hours=2 + 9 * k)
        brg = (CURRENT_TO_DEG + RELATIVE_DEG.get(k, 0.0)) % 360.0
        wlat, wlon = geo.forward(lat, lon, brg, RANGE_M)
        lines.append(_dialog(t, lat, lon, float(wlat), float(wlon), k))
        lat, lon = float(wlat), float(wlon)  # the next surfacing is at W (only L, W matter here)
    log = root / "archive" / "tst_modem.log"
    log.parent.mkdir()
    log.write_text("\r\n".join(lines))
    ingest([log.parent], "uni", root / "out")
    dep = root / "out" / "uni"
    spec = OceanSourceSpec(name="uniform", location="file", path=str(roms))
    return dep, spec, root / "cache", field


def _closed_form(seg, vx, vy, u):
    we, wn = geo.enu(seg["start_lat_deg"], seg["start_lon_deg"], seg["wpt_lat_deg"], seg["wpt_lon_deg"])
    out = []
    for e, n in zip(np.atleast_1d(we), np.atleast_1d(wn)):
        a, b, c = u * u - vx * vx - vy * vy, e * vx + n * vy, e * e + n * n
        disc = b * b + a * c
        t = (-b + math.sqrt(disc)) / a if a > 0 else ((-b - math.sqrt(disc)) / a if disc >= 0 and b < 0 else math.nan)
        out.append((e - vx * t, n - vy * t, t))
    return out


@pytest.mark.parametrize("ratio,segment", [(0.5, 0), (0.8, 0), (0.9, 0), (0.95, 1), (0.9, 2)])
def test_aims_match_the_closed_form(deployment, ratio, segment):
    dep, spec, cache, field = deployment
    params = ReplayParams(speed_mps=CURRENT_MPS / ratio)
    fetch(dep, spec, cache, params=params)
    replay(dep, params)
    rows = read_table(dep / "replay" / "tst-2020-100-0.parquet").set_index("segment_id")
    r = rows.loc[segment]
    assert "outside_ocean" not in r["flags"] and "not_converged" not in r["flags"], r["flags"]
    ae, an, t = _closed_form(rows.loc[[segment]], field.u_east_mps, field.v_north_mps, params.speed_mps)[0]
    got = geo.enu(r["start_lat_deg"], r["start_lon_deg"], r["aim_ocean_lat_deg"], r["aim_ocean_lon_deg"])
    assert math.hypot(float(got[0]) - ae, float(got[1]) - an) < 2.0
    assert r["flight_time_ocean_s"] == pytest.approx(t, rel=1e-3) and r["ocean_iterations"] <= 10


def test_a_current_faster_than_the_glider_has_no_aim(deployment):
    dep, spec, cache, _ = deployment
    params = ReplayParams(speed_mps=CURRENT_MPS / 1.1)
    fetch(dep, spec, cache, params=params)
    replay(dep, params)
    r = read_table(dep / "replay" / "tst-2020-100-0.parquet").set_index("segment_id").loc[0]
    assert "no_solution" in r["flags"] and np.isnan(r["aim_ocean_lat_deg"])


def test_a_flight_longer_than_the_longest_dive_is_no_aim(deployment):
    dep, spec, cache, _ = deployment
    params = ReplayParams(speed_mps=CURRENT_MPS / 0.9, max_dive_s=4 * 3600.0)  # 0.9 U opposing needs 16.7 h
    fetch(dep, spec, cache, params=params)
    replay(dep, params)
    rows = read_table(dep / "replay" / "tst-2020-100-0.parquet").set_index("segment_id")
    assert "aim_beyond_max_dive" in rows.loc[0, "flags"] and np.isnan(rows.loc[0, "aim_ocean_lat_deg"])
    assert not rows["flags"].str.contains("outside_ocean").any()

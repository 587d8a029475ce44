"""The replayed heading controller against what the gliders commanded (c_heading), on the
full-sensor delayed-mode dbd files of comet-2016 (correction on) and modena-2015 (off), run
end to end from their catalog descriptors; three dives recomputed straight from dbdreader."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from pipeline.glider.steering import segment_residuals
from pipeline.run import run
from pipeline.run.catalog import ROOT
from tests.conftest import SLOCUM

PAPER_SPEED_MPS = 0.75 / 3.6


@pytest.fixture(scope="module")
def runs(tmp_path_factory, shared_data):
    out = tmp_path_factory.mktemp("firmware")
    names = ("comet-2016", "modena-20150625T0000")
    summary = run([ROOT / "catalog" / "shared" / f"{n}.toml" for n in names], out=out, scheduler="sync")
    assert summary.ok, summary.render()
    return {n: out / n for n in names}


def _rows(dep):
    return pd.concat([pd.read_parquet(p) for p in sorted((dep / "replay").glob("*.parquet"))], ignore_index=True)


def _steering(dep):
    return {p.stem: pd.read_parquet(p) for p in sorted((dep / "steering").glob("*.parquet"))}


@pytest.mark.slow
@pytest.mark.parametrize("name", ["comet-2016", "modena-20150625T0000"])
def test_heading_controller_reproduces_c_heading(runs, name):
    rows = _rows(runs[name])
    dives = rows[rows["is_dive"]]
    rms = dives["heading_residual_rms_deg"]
    assert np.isfinite(rms).mean() >= 0.8
    assert rms.median() <= 0.1
    csv = pd.read_csv(runs[name] / "reports" / "tables.csv")
    got = csv[(csv.scope == "deployment") & (csv.table == "dr_error")].set_index("statistic")["range_m"]
    assert got["n"] > 0 and np.isfinite(got["median_dr_error_m"])
    assert (runs[name] / "reports" / "figures" / "dr_error.png").is_file()
    assert "Firmware reproduction" in (runs[name] / "reports" / "tables.md").read_text()


@pytest.mark.slow
def test_a_wrong_model_shows_in_the_residuals(runs):
    """The paper's constant 0.75 km/h instead of m_avg_speed on comet (correction on), and
    geodesic bearings instead of the LMC frame on modena (correction off)."""
    def median(dep, **kw):
        out = []
        for mission, st in _steering(dep).items():
            seg = pd.read_parquet(dep / "segments" / f"{mission}.parquet")
            r = segment_residuals(st, seg["segment_id"].to_numpy(), **kw)["heading_residual_rms_deg"]
            out += list(r[seg["is_dive"].to_numpy(bool)])
        return float(np.nanmedian(out))

    assert median(runs["comet-2016"], speed_mps=PAPER_SPEED_MPS) > 1.0
    assert median(runs["modena-20150625T0000"], frame="geodesic") == pytest.approx(1.2, abs=0.1)


@pytest.mark.slow
def test_three_dives_recomputed_with_dbdreader(runs):
    """c_heading against A = W - v_c |W - P| / m_avg_speed in LMC, each input the last value
    logged at or before the c_heading record, from a MultiDBD read and plain loops."""
    import dbdreader

    folder = SLOCUM / "gliderflight_comet" / "data" / "dbd"
    m = dbdreader.MultiDBD(filenames=sorted(str(p) for p in folder.glob("*.dbd")), cacheDir=str(folder))
    names = ("x_dr_state", "m_x_lmc", "m_y_lmc", "c_wpt_x_lmc", "c_wpt_y_lmc", "m_water_vx", "m_water_vy", "m_avg_speed",
             "u_use_current_correction")
    tc, ch = m.get("c_heading")
    series = {n: m.get(n) for n in names}
    m.close()

    def held(name, t):
        ts, vs = series[name]
        j = int(np.searchsorted(ts, t, side="right")) - 1
        return float(vs[j]) if j >= 0 else math.nan

    rows = _rows(runs["comet-2016"]).set_index("segment_id")
    for sid in (2, 7, 12):
        r = rows.loc[sid]
        t0, t1 = r["start_time_utc"].value / 1e9, r["end_time_utc"].value / 1e9
        res = []
        for t, c in zip(tc.tolist(), ch.tolist()):
            if not (t0 <= t < t1) or held("x_dr_state", t) != 1:
                continue
            x, y, wx, wy = (held(k, t) for k in ("m_x_lmc", "m_y_lmc", "c_wpt_x_lmc", "c_wpt_y_lmc"))
            vx, vy, u = held("m_water_vx", t), held("m_water_vy", t), held("m_avg_speed", t)
            k = math.hypot(wx - x, wy - y) / u if held("u_use_current_correction", t) else 0.0
            model = math.degrees(math.atan2(wx - vx * k - x, wy - vy * k - y))
            res.append((math.degrees(c) - model + 180.0) % 360.0 - 180.0)
        assert len(res) >= 100
        assert r["heading_residual_n"] == pytest.approx(len(res), abs=2)
        assert r["heading_residual_rms_deg"] == pytest.approx(math.sqrt(sum(x * x for x in res) / len(res)), abs=0.005)

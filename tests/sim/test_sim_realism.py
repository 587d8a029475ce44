"""The virtual glider against the real ones: DR error per km flown and the heading residual
m_heading - c_heading of the demo's truth glider beside comet-2016 (correction on) and
modena-2015 (correction off), within stated factors. The real figures come from ingest's
segments (DR error: the firmware's own DR position against its first fix) and straight from
dbdreader (headings), not from the simulator."""

from __future__ import annotations

import dataclasses

import numpy as np
import pandas as pd
import pytest

from pipeline.ingest import ingest
from pipeline.sim import fields, load_scenario, realism
from pipeline.sim.glider import fly_missions, runs_of
from tests.conftest import SLOCUM

REAL = {
    "comet-2016": (SLOCUM / "gliderflight_comet" / "data" / "dbd", SLOCUM / "gliderflight_comet" / "data" / "dbd"),
    "modena-2015": (SLOCUM / "secoora_gutils" / "modena-20150625T0000" / "delayed" / "binary",
                    SLOCUM / "secoora_gutils" / "cac"),
}
#: the simulator's figure must lie within this factor of each real deployment's
DR_FACTOR = 3.0
HEADING_FACTOR = 1.5


def _heading_residual_rms_deg(folder, cache) -> float:
    """RMS of wrapped m_heading - c_heading over the underwater records (x_dr_state 1, below 2 m)."""
    import dbdreader

    m = dbdreader.MultiDBD(filenames=sorted(str(p) for p in folder.glob("*.dbd")), cacheDir=str(cache))
    _, mh, ch, state, depth = m.get_sync("m_heading", "c_heading", "x_dr_state", "m_depth")
    m.close()
    r = np.angle(np.exp(1j * (mh - ch)))[(state == 1) & (depth > 2.0)]
    return float(np.degrees(np.sqrt(np.mean(r**2))))


@pytest.fixture(scope="module")
def real(tmp_path_factory, shared_data):
    out = tmp_path_factory.mktemp("realism")
    stats = {}
    for name, (folder, cache) in REAL.items():
        ingest([folder], name, out, cache_dirs=[cache])
        seg = pd.read_parquet(out / name / "segments.parquet")
        stats[name] = realism.segment_statistics(seg, name) | {"heading_rms_deg": _heading_residual_rms_deg(folder, cache)}
    return stats


@pytest.fixture(scope="module")
def demo():
    sc = load_scenario("demo")
    model = fields.model_field(sc)
    truth = fields.truth_field(sc, model)
    slocum = fly_missions(runs_of(sc), truth, model, 20090420)
    runs = [dataclasses.replace(r, settings=dataclasses.replace(r.settings, flight_model="kinematic")) for r in runs_of(sc)]
    kinematic = fly_missions(runs, truth, model, 20090420)
    return slocum, kinematic


@pytest.mark.slow
def test_demo_glider_behaves_like_the_real_ones(real, demo):
    slocum, kinematic = demo
    sim = realism.truth_statistics(slocum, "demo, slocum truth") | {
        "heading_rms_deg": float(np.sqrt(np.nanmean(slocum["heading_residual_rms_deg"] ** 2)))}
    kin = realism.truth_statistics(kinematic, "demo, kinematic truth (the replay's model)") | {
        "heading_rms_deg": float("nan")}
    rows = [real["comet-2016"], real["modena-2015"], sim, kin]
    print("\n" + realism.markdown(rows))
    print("| source | m_heading - c_heading RMS (deg) |\n|---|---|\n" +
          "".join(f"| {r['source']} | {r['heading_rms_deg']:.1f} |\n" for r in rows))
    for name in REAL:
        r = real[name]
        ratio = sim["dr_error_m_per_km_median"] / r["dr_error_m_per_km_median"]
        assert 1 / DR_FACTOR < ratio < DR_FACTOR, (name, ratio)
        h = sim["heading_rms_deg"] / r["heading_rms_deg"]
        assert 1 / HEADING_FACTOR < h < HEADING_FACTOR, (name, h)
    # the replay's kinematic truth has no heading residual at all: it flies its bearing exactly
    assert kinematic["heading_residual_rms_deg"].isna().all()

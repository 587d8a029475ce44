"""The twin experiment and the simulate / twin command lines."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from pipeline.cli import main
from pipeline.errors import ConfigError
from pipeline.io import read_table
from pipeline.sim import twin


@pytest.fixture
def sheared(make_scenario):
    return make_scenario(glider={"gps_noise_m": 3.0, "dr_noise_scale": 0.3},
                         model_error={"rms_mps": 0.0, "length_scale_km": 10.0, "time_scale_h": 12.0})


def test_twin_summary_files_and_figures(sheared, tmp_path):
    res = twin(sheared, [0.0, 0.1], tmp_path, seed=2)
    s = res.summary
    assert list(zip(s.model_error_mps, s.aim_method)) == [(0.0, "glider"), (0.0, "ocean"), (0.1, "glider"),
                                                          (0.1, "ocean")]
    assert (s.n_segments == 5).all()
    # the summary is the statistics of the scored surfacings
    seg = res.surfacings[(res.surfacings.surfacing_id > 0) & (res.surfacings.model_error_mps == 0.1)
                         & (res.surfacings.aim_method == "ocean")]
    row = s[(s.model_error_mps == 0.1) & (s.aim_method == "ocean")].iloc[0]
    assert row.median_m == pytest.approx(np.median(seg.surfacing_error_m))
    assert row.p90_m == pytest.approx(np.percentile(seg.surfacing_error_m, 90))
    assert row.mean_m_per_km == pytest.approx(np.mean(seg.surfacing_error_m / seg.segment_length_m * 1000))
    # with a perfect model the ocean-aiming twin beats the on-board one
    perfect = s[s.model_error_mps == 0.0].set_index("aim_method")
    assert perfect.loc["ocean", "median_m"] < 0.5 * perfect.loc["glider", "median_m"]
    # the error field makes the ocean twin worse, and leaves the on-board twin's model-free aim alone
    assert row.median_m > perfect.loc["ocean", "median_m"]
    d = tmp_path / sheared.name / "twin"
    assert pd.read_csv(d / "summary.csv").shape == (4, 15)
    # the measured error of the injected 0.1 m/s field, over the region: near, not equal to, 0.1
    assert 0.05 < row.measured_error_mps < 0.15 and perfect.loc["ocean", "measured_error_mps"] == 0.0
    assert f"| 0.100 | {row.measured_error_mps:.3f} | ocean |" in (d / "summary.md").read_text()
    assert (d / "twin.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert len(read_table(d / "surfacings.parquet")) == 4 * 6


def test_twin_refuses_negative_levels(sheared, tmp_path):
    with pytest.raises(ConfigError, match="model errors"):
        twin(sheared, [0.1, -0.1], tmp_path, seed=0)


def test_cli_simulate_and_errors(tmp_path, capsys):
    scen = tmp_path / "bad.toml"
    scen.write_text('name = "bad"\n')
    assert main(["simulate", "--scenario", str(scen), "--out", str(tmp_path)]) == 2
    assert "missing key 'region'" in capsys.readouterr().err
    assert main(["twin", "--scenario", "nope", "--out", str(tmp_path)]) == 2
    assert "known scenarios" in capsys.readouterr().err


TINY_TOML = """
name = "cli_tiny"
seed = 1
[region]
lat_deg = [33.40, 33.60]
lon_deg = [-118.70, -118.40]
[ocean]
field = "uniform"
[ocean.options]
u_east_mps = 0.05
[model_error]
rms_mps = 0.02
[[gliders]]
name = "cli"
[[gliders.missions]]
start_utc = "2009-04-22T00:00:00Z"
start_lat_deg = 33.5
start_lon_deg = -118.55
segments = 2
waypoints = [[33.518, -118.55], [33.5, -118.55]]
"""


def test_cli_simulate_and_twin_write_their_files(tmp_path, capsys):
    scen = tmp_path / "cli_tiny.toml"
    scen.write_text(TINY_TOML)
    assert main(["simulate", "--scenario", str(scen), "--seed", "3", "--out", str(tmp_path), "--no-ocean"]) == 0
    assert "3 surfacings, 2 segments, 3 logs" in capsys.readouterr().out
    assert len(list((tmp_path / "cli_tiny" / "archive" / "cli").glob("cli_modem_*.log"))) == 3
    assert main(["twin", "--scenario", str(scen), "--model-error", "0,0.02", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "twin.png" in out and out.count("ocean") >= 2
    assert (tmp_path / "cli_tiny" / "twin" / "summary.csv").is_file()


def test_twin_over_seeds_gives_confidence_intervals_and_realism(make_scenario, tmp_path):
    sc = make_scenario(glider={"flight_model": "slocum", "gps_noise_m": 3.0},
                       model_error={"rms_mps": 0.0, "length_scale_km": 10.0, "time_scale_h": 12.0})
    res = twin(sc, [0.0, 0.05], tmp_path, seed=1, n_seeds=3)
    s = res.summary
    assert (s.n_seeds == 3).all() and (s.n_segments == 15).all()
    assert sorted(res.surfacings.seed.unique()) == [1, 2, 3]
    for r in s.itertuples():
        g = res.surfacings[(res.surfacings.surfacing_id > 0) & (res.surfacings.model_error_mps == r.model_error_mps)
                           & (res.surfacings.aim_method == r.aim_method)]
        m = g.groupby("seed").surfacing_error_m.median()
        assert r.median_ci_low_m < m.mean() < r.median_ci_high_m
    d = tmp_path / sc.name / "twin"
    nav = pd.read_csv(d / "realism.csv")
    assert len(nav) == 4 and (nav.n_dives == 15).all()
    assert "Navigation statistics beside real deployments" in (d / "summary.md").read_text()


def test_every_simulator_method_in_one_twin(make_scenario, tmp_path):
    # a uniform current, perfect sensors, no yo variation: the oracle aims with the true current
    sc = make_scenario(ocean={"field": "uniform", "options": {"u_east_mps": 0.1, "v_north_mps": -0.05}},
                       glider={"flight_model": "slocum", "pitch_sd_deg": 0.0, "aoa_sd_deg": 0.0})
    res = twin(sc, [0.0], tmp_path, seed=1, methods=("glider", "ocean", "persistence", "oracle"))
    med = res.summary.set_index("aim_method")["median_m"]
    assert list(med.index) == ["glider", "ocean", "oracle", "persistence"]
    # one fixed aim point per dive, even with the true current (oracle; persistence from the
    # second dive on), misses: the glider surfaces when its DR reaches A, but inflections and the
    # speed it believes stretch its time under water beyond the planned T, and the current acts
    # over it. The firmware, correcting continuously with the current in its DR, hits.
    assert med["glider"] < 20.0 < med["oracle"] and med["oracle"] <= med["persistence"] + 1.0
    with pytest.raises(ConfigError, match="needs flight_model"):
        twin(make_scenario(), [0.0], tmp_path, seed=1, methods=("oracle",))

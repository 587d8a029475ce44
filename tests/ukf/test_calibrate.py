"""--calibrate: the fit recovers a known process noise from the ellipses it produces."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pipeline.cli import main
from pipeline.config import UkfNoise
from pipeline.errors import ConfigError
from pipeline.replay.ukf import dead_reckoning_ellipses
from pipeline.replay.ukf.calibrate import PAPER_TARGETS, load_targets


def test_calibrate_recovers_a_known_q_v_through_the_cli(tmp_path, capsys):
    truth = UkfNoise(q_v_mps2_per_s=(0.4e-7, 2.0e-7, 0.8e-7))
    targets = []
    for pressure in (True, False):
        for e in dead_reckoning_ellipses([300.0, 600.0], max_depth_m=20.0, noise=truth, pressure=pressure):
            targets.append({"distance_m": e.distance_m, "pressure": pressure,
                            "semi_major_m": e.semi_major_m, "semi_minor_m": e.semi_minor_m})
    path = tmp_path / "targets.json"
    path.write_text(json.dumps(targets))
    assert main(["ukf", "--calibrate", "--targets", str(path), "--max-depth-m", "20", "--json"]) == 0
    fit = json.loads(capsys.readouterr().out)
    np.testing.assert_allclose(fit["q_v_mps2_per_s"], truth.q_v_mps2_per_s, rtol=0.02)
    assert fit["max_abs_relative_error"] < 1e-3
    assert len(fit["targets"]) == 4


def test_targets_from_csv_and_bad_files(tmp_path):
    csv_path = tmp_path / "t.csv"
    csv_path.write_text("distance_m,pressure,semi_major_m,semi_minor_m\n2000,true,582.6,41.1\n2000,false,582.9,393.6\n")
    got = load_targets(csv_path)
    assert got == (PAPER_TARGETS[3], PAPER_TARGETS[4])
    bad = tmp_path / "bad.csv"
    bad.write_text("distance_m,pressure\n2000,true\n")
    with pytest.raises(ConfigError, match="semi_major_m"):
        load_targets(bad)
    neg = tmp_path / "neg.json"
    neg.write_text(json.dumps([{"distance_m": -1, "pressure": True, "semi_major_m": 1, "semi_minor_m": 1}]))
    with pytest.raises(ConfigError, match="> 0"):
        load_targets(neg)
    with pytest.raises(ConfigError, match="cannot read"):
        load_targets(tmp_path / "missing.json")

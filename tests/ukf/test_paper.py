"""The paper's published ellipses, reproduced through the CLI, and the growth laws behind them."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from pipeline.cli import main
from pipeline.config import UkfNoise
from pipeline.replay.ukf import dead_reckoning_ellipses

#: (distance_m, semi_major_m, semi_minor_m) of the paper, attitude + pressure
PAPER_PRESSURE = [(500, 72.8, 21.1), (1000, 206.0, 29.1), (1500, 378.5, 35.5), (2000, 582.6, 41.1)]
#: attitude only at 2000 m
PAPER_ATTITUDE_ONLY = (2000, 582.9, 393.6)
BASE = ["ukf", "--distance-m", "2000", "--max-depth-m", "60", "--pitch-deg", "26", "--speed-mps", "0.2083",
        "--report-at", "500,1000,1500,2000", "--json"]


def _cli(capsys, *extra: str) -> dict:
    assert main([*BASE, *extra]) == 0
    return json.loads(capsys.readouterr().out)


def test_cli_reproduces_all_ten_published_semi_axes_within_5_percent(capsys):
    with_p = _cli(capsys)
    without = _cli(capsys, "--no-pressure")
    assert with_p["pressure"] is True and without["pressure"] is False
    got = {(e["distance_m"], True): e for e in with_p["ellipses"]} | {(e["distance_m"], False): e for e in without["ellipses"]}
    pairs = [((d, True), a, b) for d, a, b in PAPER_PRESSURE] + [((2000, False), *PAPER_ATTITUDE_ONLY[1:])]
    checked = 0
    for key, a, b in pairs:
        e = got[(float(key[0]), key[1])]
        for model, paper in ((e["semi_major_m"], a), (e["semi_minor_m"], b)):
            assert model == pytest.approx(paper, rel=0.05), (key, model, paper)
            checked += 1
    assert checked == 10
    # areas: "about 75,000 m^2" and "just larger than 720,000 m^2"
    assert got[(2000.0, True)]["area_m2"] == pytest.approx(75_000, rel=0.05)
    assert got[(2000.0, False)]["area_m2"] == pytest.approx(720_000, rel=0.05)
    # the major axis lies across the track (body-y velocity is unobservable)
    assert all(e["orientation_deg"] == pytest.approx(90.0, abs=0.5) for e in with_p["ellipses"] + without["ellipses"])


def test_semi_major_is_the_integrated_random_walk_of_body_y_velocity():
    # cross-track position = integral of a random walk of density q_y: var = q_y T^3 / 3
    noise = UkfNoise()
    speed = 0.75 / 3.6
    dist = np.array([500.0, 1000.0, 2000.0])
    ell = dead_reckoning_ellipses(dist, noise=noise, pressure=True)
    t = dist / speed
    analytic = 3.0 * np.sqrt(noise.q_v_mps2_per_s[1] * t**3 / 3.0)
    np.testing.assert_allclose([e.semi_major_m for e in ell], analytic, rtol=2e-3)
    # without pressure the along-track axis is body-x's random walk seen through cos(pitch)
    # (body-z's contribution cancels over the alternating pitch)
    e = dead_reckoning_ellipses([2000.0], noise=noise, pressure=False)[0]
    along = 3.0 * np.cos(np.radians(26.0)) * np.sqrt(noise.q_v_mps2_per_s[0] * (2000.0 / speed) ** 3 / 3.0)
    assert e.semi_minor_m == pytest.approx(along, rel=0.01)


def test_growth_laws_with_pressure():
    ell = dead_reckoning_ellipses([500.0, 2000.0])
    assert ell[1].semi_major_m / ell[0].semi_major_m == pytest.approx(4.0**1.5, rel=0.01)
    # the depth sensor pins along-track speed through the alternating pitch: ~ distance^0.5
    assert ell[1].semi_minor_m / ell[0].semi_minor_m == pytest.approx(4.0**0.5, rel=0.05)
    assert ell[1].area_m2 == pytest.approx(np.pi * ell[1].semi_major_m * ell[1].semi_minor_m)


def test_cli_text_output_and_default_quarters(capsys):
    assert main(["ukf", "--distance-m", "1000"]) == 0
    out = capsys.readouterr().out.splitlines()
    rows = [line.split() for line in out[2:]]
    assert [float(r[0]) for r in rows] == [250.0, 500.0, 750.0, 1000.0]
    assert float(rows[1][1]) == pytest.approx(72.9, abs=0.2)


def test_angular_rate_noise_hardly_matters():
    # the attitude is measured at 5 Hz: Q_q from 1e-8 to 1e-4 rad^2/s leaves the ellipse alone
    base = dead_reckoning_ellipses([1000.0])[0]
    for qq in (1e-8, 1e-4):
        e = dead_reckoning_ellipses([1000.0], noise=replace(UkfNoise(), q_q_rad2_per_s=qq))[0]
        assert e.semi_major_m == pytest.approx(base.semi_major_m, rel=1e-3)
        assert e.semi_minor_m == pytest.approx(base.semi_minor_m, rel=1e-3)

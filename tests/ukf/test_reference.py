"""The fast (numba) filter against the filterpy reference, and the model pieces against
independent implementations (scipy's rotations, the replay's sawtooth)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pipeline.config import UkfNoise
from pipeline.glider.flight import sawtooth_depth_m
from pipeline.replay.ukf import fast, model
from pipeline.testing import ukf_reference as reference


def _normalised_diff(a: np.ndarray, b: np.ndarray) -> float:
    """Largest |a - b| relative to sqrt(b_ii b_jj) (correlation scale: entry-wise relative for
    the diagonal, and safe for cross terms that are exactly zero by symmetry)."""
    scale = np.sqrt(np.outer(np.diag(b), np.diag(b)))
    return float(np.max(np.abs(a - b) / scale))


@pytest.mark.parametrize("pressure", [True, False])
def test_fast_filter_equals_filterpy_reference(pressure):
    # 15 m yos: 2400 steps (8 min) cross three pitch reversals
    su = model.setup(UkfNoise(), max_depth_m=15.0, pitch_deg=26.0, speed_mps=0.75 / 3.6, pressure=pressure)
    n = 2400 if pressure else 800
    p_ref = reference.run(su, n)
    p_fast = fast.run(su, np.array([n]))[0]
    assert _normalised_diff(p_fast, p_ref) < 1e-6
    np.testing.assert_allclose(np.diag(p_fast), np.diag(p_ref), rtol=1e-6)
    assert p_ref[1, 1] > 10 * model.P0_POSITION_VAR_M2  # the comparison is not of untouched priors


def test_report_steps_in_any_order_match_separate_runs():
    su = model.setup(UkfNoise(), max_depth_m=30.0, pitch_deg=26.0, speed_mps=0.2)
    both = fast.run(su, np.array([900, 0, 300]))
    np.testing.assert_array_equal(both[1], np.diag(su.p0_diag))
    np.testing.assert_allclose(both[2], fast.run(su, np.array([300]))[0], rtol=1e-12)
    np.testing.assert_allclose(both[0], fast.run(su, np.array([900]))[0], rtol=1e-12)


def test_quaternion_helpers_match_scipy():
    rng = np.random.default_rng(3)
    for r in [rng.normal(size=3) * s for s in (1e-6, 3e-3, 0.5, 2.0)]:
        q = model.quat_from_rotvec(*r)
        ref = Rotation.from_rotvec(r).as_quat()  # x, y, z, w
        np.testing.assert_allclose(np.array(q)[[1, 2, 3, 0]] * np.sign(q[0] * ref[3]), ref, atol=1e-15)
    a, b = (Rotation.from_rotvec(rng.normal(size=3)) for _ in range(2))
    qa, qb = (np.roll(x.as_quat(), 1) for x in (a, b))
    np.testing.assert_allclose(np.roll((a * b).as_quat(), 1) * np.sign(model.quat_mul(qa, qb)[0] * (a * b).as_quat()[3]),
                               model.quat_mul(qa, qb), atol=1e-14)
    v = rng.normal(size=3)
    np.testing.assert_allclose(model.rotate(qa, *v), a.apply(v), atol=1e-14)
    heading, pitch, roll = model.euler_zyx(qa)
    np.testing.assert_allclose([heading, pitch, roll], a.as_euler("ZYX"), atol=1e-12)
    # a dive is nose down: negative pitch, velocity with a downward (+z) component
    q_dive = model.quat_pitch(-math.radians(26.0))
    assert model.euler_zyx(q_dive)[1] == pytest.approx(-math.radians(26.0))
    assert model.rotate(q_dive, 1.0, 0.0, 0.0)[2] == pytest.approx(math.sin(math.radians(26.0)))


def test_nominal_pitch_schedule_follows_the_replay_sawtooth():
    su = model.setup(UkfNoise(), max_depth_m=60.0, pitch_deg=26.0, speed_mps=0.75 / 3.6)
    k = np.arange(20000)
    dive = np.array([model.dives(int(i), su.dt_s, su.vertical_speed_mps, su.max_depth_m) for i in k])
    before, after = (sawtooth_depth_m(t, 60.0, 26.0, 0.75 / 3.6) for t in (k * su.dt_s, (k + 1) * su.dt_s))
    turn = np.abs(after - before) < 0.999 * su.dt_s * su.vertical_speed_mps  # the step holds an inflection
    np.testing.assert_array_equal(dive[~turn], (after > before)[~turn])
    assert (np.diff(dive.astype(int)) != 0).sum() == turn.sum() == int(20000 * su.dt_s * su.vertical_speed_mps // 60.0)
    # the filter's own nominal depth (steps of +-w dt) stays within centimetres of the sawtooth
    depth = np.cumsum(np.where(dive, 1.0, -1.0)) * su.dt_s * su.vertical_speed_mps
    assert np.max(np.abs(depth - after)) < 0.1


def test_sigma_weights_match_filterpy():
    from filterpy.kalman import MerweScaledSigmaPoints

    pts = MerweScaledSigmaPoints(model.N_X, model.ALPHA, model.BETA, model.KAPPA)
    wm, wc = model.weights()
    np.testing.assert_allclose(wm, pts.Wm)
    np.testing.assert_allclose(wc, pts.Wc)
    assert (wm >= 0).all() and (wc >= 0).all()

"""segment_ellipses (the replay's per-segment bound) and the configuration errors."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from pipeline.cli import main
from pipeline.config import UkfNoise
from pipeline.errors import ConfigError
from pipeline.replay.ukf import DEPTH_NODE_RATIO, dead_reckoning_ellipses, fast, model, segment_ellipses

SPEED = 0.75 / 3.6


def test_segment_ellipses_match_one_exact_run_per_segment_within_one_percent():
    # random depths 5-200 m and lengths 100-5000 m (log-uniform), interpolated between depth nodes,
    # against one filter run per segment at its own depth (the paper's computation)
    rng = np.random.default_rng(7)
    depths = np.exp(rng.uniform(np.log(5.0), np.log(200.0), 8))
    lengths = np.exp(rng.uniform(np.log(100.0), np.log(5000.0), 8))
    got = {p: segment_ellipses(lengths, depths, pitch_deg=26.0, speed_mps=SPEED, pressure=p) for p in (True, False)}
    for pressure, g in got.items():
        for i in range(depths.size):
            e = dead_reckoning_ellipses([lengths[i]], max_depth_m=depths[i], speed_mps=SPEED, pressure=pressure)[0]
            assert g["semi_major_m"][i] == pytest.approx(e.semi_major_m, rel=0.01)
            assert g["semi_minor_m"][i] == pytest.approx(e.semi_minor_m, rel=0.01)
            assert g["area_m2"][i] == pytest.approx(e.area_m2, rel=0.02)
            assert g["orientation_deg"][i] == pytest.approx(e.orientation_deg, abs=0.5)
    # with the depth sensor the vertical 3-sigma stays below the sensor's 3 x 2.03 m
    assert np.all((got[True]["vertical_m"] > 0) & (got[True]["vertical_m"] < 3 * 2.03))
    assert np.all(got[False]["vertical_m"] > got[True]["vertical_m"])
    assert np.all(got[False]["semi_minor_m"] > got[True]["semi_minor_m"])


def test_vertical_interpolation_keeps_the_depth_update_phase():
    # the 3-sigma depth (a 1 Hz sawtooth) within 1 % of the exact run between depth updates
    depths = np.array([60.0, 23.7, 141.0])
    steps = np.array([24004, 8004, 60003])  # 0.2 s steps: 4, 4 and 3 after the last depth update
    got = segment_ellipses(steps * SPEED * 0.2, depths, pitch_deg=26.0, speed_mps=SPEED)
    for i in range(depths.size):
        su = model.setup(UkfNoise(), max_depth_m=depths[i], pitch_deg=26.0, speed_mps=SPEED)
        exact = fast.run(su, steps[i:i + 1])[0]
        assert got["vertical_m"][i] == pytest.approx(3.0 * np.sqrt(exact[2, 2]), rel=0.01)


def test_depth_on_a_node_is_the_exact_filter():
    node = DEPTH_NODE_RATIO**40  # 45.26 m
    got = segment_ellipses([500.0, 1500.0], node, pitch_deg=26.0, speed_mps=0.2)
    for i, length in enumerate((500.0, 1500.0)):
        e = dead_reckoning_ellipses([length], max_depth_m=node, speed_mps=0.2)[0]
        assert got["semi_major_m"][i] == pytest.approx(e.semi_major_m, rel=1e-9)
        assert got["semi_minor_m"][i] == pytest.approx(e.semi_minor_m, rel=1e-9)


def test_missing_inputs_give_nan_rows_and_zero_length_the_start():
    got = segment_ellipses([np.nan, 800.0, 0.0, 400.0, 9e6], [60.0, np.nan, 60.0, 60.0, 60.0],
                           pitch_deg=[26.0, 26.0, 26.0, 24.0, 26.0], speed_mps=SPEED)
    assert np.isnan(got["semi_major_m"][[0, 1, 4]]).all()  # no length, no depth, 9000 km
    assert got["semi_major_m"][2] < 0.01  # the GPS start (1 mm prior)
    assert got["semi_major_m"][3] > 10.0
    empty = segment_ellipses([], [], pitch_deg=26.0, speed_mps=SPEED)
    assert all(v.shape == (0,) for v in empty.values())


@pytest.mark.parametrize("kwargs, match", [
    ({"pitch_deg": 0.0}, "pitch_deg"),
    ({"pitch_deg": 90.0}, "pitch_deg"),
    ({"max_depth_m": 0.0}, "max_depth_m"),
    ({"speed_mps": -0.1}, "speed_mps"),
])
def test_bad_geometry_is_a_config_error(kwargs, match):
    with pytest.raises(ConfigError, match=match):
        dead_reckoning_ellipses([1000.0], **kwargs)
    with pytest.raises(ConfigError, match=match):
        segment_ellipses([1000.0], kwargs.get("max_depth_m", 60.0), pitch_deg=kwargs.get("pitch_deg", 26.0),
                         speed_mps=kwargs.get("speed_mps", SPEED))


def test_bad_distances_and_noise_are_config_errors():
    with pytest.raises(ConfigError, match="distances"):
        dead_reckoning_ellipses([0.0])
    with pytest.raises(ConfigError, match=">= 0"):
        segment_ellipses([-5.0], [60.0], pitch_deg=26.0, speed_mps=SPEED)
    with pytest.raises(ConfigError, match="q_v_mps2_per_s"):
        UkfNoise(q_v_mps2_per_s=(-1e-7, 1e-7, 1e-7))
    with pytest.raises(ConfigError, match="heading_rms_deg"):
        UkfNoise(heading_rms_deg=-1.0)
    with pytest.raises(ConfigError, match="whole number"):
        dead_reckoning_ellipses([100.0], noise=replace(UkfNoise(), pressure_rate_hz=2.0))


@pytest.mark.parametrize("argv, match", [
    (["--distance-m", "0"], "--distance-m"),
    (["--pitch-deg", "90"], "pitch_deg"),
    (["--pitch-deg", "0"], "pitch_deg"),
    (["--q-v=-1e-7,1e-7,1e-7"], "q_v_mps2_per_s"),
    (["--distance-m", "1000", "--report-at", "500,1500"], "--report-at"),
    (["--targets", "t.json"], "--calibrate"),
])
def test_cli_bad_configuration_exits_2_with_a_message(capsys, argv, match):
    assert main(["ukf", *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and match in err and "Traceback" not in err


def test_concurrent_calls_from_threads_agree_with_serial_ones():
    # the driver's "threads" scheduler replays missions in threads
    from concurrent.futures import ThreadPoolExecutor

    def job(i: int) -> np.ndarray:
        return segment_ellipses([300.0 + 10 * i, 600.0], [20.0 + i, 30.0], pitch_deg=26.0, speed_mps=0.2)["semi_minor_m"]

    with ThreadPoolExecutor(4) as pool:
        parallel = list(pool.map(job, range(6)))
    for i, got in enumerate(parallel):
        np.testing.assert_array_equal(got, job(i))


def test_nodes_kept_across_calls_give_the_same_ellipses():
    # the replay calls once per mission; a later, longer segment reruns the shared nodes further
    import pipeline.replay.ukf as ukf

    ukf._NODES.clear()
    first = segment_ellipses([800.0], 33.3, pitch_deg=26.0, speed_mps=SPEED)
    later = segment_ellipses([2500.0, 800.0], 33.3, pitch_deg=26.0, speed_mps=SPEED)
    assert len(ukf._NODES) == 2 and all(v.shape[0] > 2500.0 / 1.1 / SPEED / 0.2 for v in ukf._NODES.values())
    ukf._NODES.clear()
    fresh = segment_ellipses([2500.0, 800.0], 33.3, pitch_deg=26.0, speed_mps=SPEED)
    for k, v in fresh.items():
        np.testing.assert_array_equal(later[k], v)
        assert later[k][1] == first[k][0]

"""Error models: the dead-reckoning error matches the paper's baseline; fixes and DDMM."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline import geo
from pipeline.config import UkfNoise
from pipeline.sim.noise import dr_error_enu_m, dr_error_sigma_m, gps_fix, quantize_deg

U = 0.75 / 3.6


def test_lateral_dr_error_is_the_papers_582_m_over_2_km():
    # integrated body-velocity random walk: var = q T^3 / 3; the paper's 3-sigma semi-major is 582.9 m
    t = 2000.0 / U
    fwd, lat = dr_error_sigma_m(t, U, UkfNoise(), pressure=True)
    assert 3 * lat == pytest.approx(582.9, abs=1.0)
    assert fwd == 0.0
    fwd_np, _ = dr_error_sigma_m(t, U, UkfNoise(), pressure=False)
    assert fwd_np == pytest.approx(np.sqrt(0.56 * 1.28e-7 * t**3 / 3), rel=1e-12)


def test_dr_error_grows_as_t_to_the_1p5():
    _, a = dr_error_sigma_m(4800.0, U, UkfNoise(heading_rms_deg=1e-9), pressure=True)
    _, b = dr_error_sigma_m(9600.0, U, UkfNoise(heading_rms_deg=1e-9), pressure=True)
    assert b / a == pytest.approx(2**1.5, rel=1e-9)


def test_body_axes_to_east_north():
    e, n = dr_error_enu_m([0.0, 90.0], [1.0, 1.0], [0.0, 0.0])  # forward on north / east headings
    np.testing.assert_allclose([e, n], [[0.0, 1.0], [1.0, 0.0]], atol=1e-12)
    e, n = dr_error_enu_m(0.0, 0.0, 1.0)  # starboard of a north-going glider is east
    assert (e, n) == pytest.approx((1.0, 0.0))


def test_gps_fix_noise_statistics_and_resolution():
    rng = np.random.default_rng(1)
    z = rng.standard_normal((2, 20000))
    lat, lon = gps_fix(np.full(20000, 33.5), np.full(20000, -118.5), z[0], z[1], 10.0)
    e, n = geo.enu(33.5, -118.5, lat, lon)
    assert np.std(e) == pytest.approx(10.0, rel=0.03) and np.std(n) == pytest.approx(10.0, rel=0.03)
    minutes = np.abs(geo.decimal_to_nmea(lat, 6)) % 100
    np.testing.assert_allclose(minutes * 1000, np.round(minutes * 1000), atol=1e-6)  # DDMM.MMM


def test_ddmm_round_trip_and_carry():
    x = np.array([33.5, -118.52, 33.999999999, -0.25])
    np.testing.assert_allclose(geo.nmea_to_decimal(geo.decimal_to_nmea(x, 4)), [33.5, -118.52, 34.0, -0.25])
    assert geo.decimal_to_nmea(33.9999999, 3) == 3400.0  # 59.99999' rounds up into the degrees
    assert quantize_deg(33.123456789, 4) == pytest.approx(33.123456789, abs=1e-4 / 60)

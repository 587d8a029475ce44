"""Geodesy helpers against independent values."""

import numpy as np
import pytest

from pipeline import geo


def test_meridian_degree_matches_wgs84_arc_length():
    # Meridian arc from the equator to 1 deg N on WGS84: 110574.389 m (standard tables).
    rng, brg = geo.inverse(0.0, 0.0, 1.0, 0.0)
    assert rng == pytest.approx(110574.389, abs=0.01)
    assert brg == pytest.approx(0.0)


def test_equator_degree_and_bearings():
    # One degree of longitude on the equator: a * pi / 180 with a = 6378137 m.
    rng, brg = geo.inverse(0.0, 0.0, 0.0, 1.0)
    assert rng == pytest.approx(6378137.0 * np.pi / 180.0, rel=1e-12)
    assert brg == pytest.approx(90.0)
    _, west = geo.inverse(0.0, 0.0, 0.0, -1.0)
    assert west == pytest.approx(270.0)  # [0, 360), not -90


def test_enu_offset_round_trip_vectorised():
    lat0 = np.array([33.5, -45.0, 60.0])
    lon0 = np.array([-118.6, 170.0, 5.0])
    east = np.array([1500.0, -2200.0, 10.0])
    north = np.array([-300.0, 800.0, -4000.0])
    lat, lon = geo.offset(lat0, lon0, east, north)
    e2, n2 = geo.enu(lat0, lon0, lat, lon)
    np.testing.assert_allclose(e2, east, atol=1e-6)
    np.testing.assert_allclose(n2, north, atol=1e-6)


def test_forward_inverse_consistent():
    lat, lon = geo.forward(33.5, -118.6, 311.0, 2673.0)
    rng, brg = geo.inverse(33.5, -118.6, lat, lon)
    assert rng == pytest.approx(2673.0, abs=1e-6)
    assert brg == pytest.approx(311.0, abs=1e-9)


def test_wrap180():
    np.testing.assert_allclose(geo.wrap180([179.0, 180.0, 181.0, -180.0, -181.0, 359.0, 720.0]),
                               [179.0, -180.0, -179.0, -180.0, 179.0, -1.0, 0.0])


def test_nmea_to_decimal():
    # rusalka's fix: 3330.319 N 11834.284 W -> 33.505317 N, 118.571400 W
    out = geo.nmea_to_decimal([3330.319, -11834.284, 69696969.0, np.nan, 1260.5])
    np.testing.assert_allclose(out[:2], [33.5053167, -118.5714], atol=1e-6)
    assert np.isnan(out[2]) and np.isnan(out[3])
    assert np.isnan(out[4])  # 60.5 minutes is not a valid DDMM value


def test_nmea_scalar_input():
    assert geo.nmea_to_decimal(3330.319) == pytest.approx(33.5053167, abs=1e-6)
    assert np.isnan(geo.nmea_to_decimal(69696969))

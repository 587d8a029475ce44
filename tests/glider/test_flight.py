"""Flight model: analytic sawtooth and drifts, cross-checked against an independent ODE solver."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pipeline import geo
from pipeline.errors import ReplayError
from pipeline.ocean.base import OUTSIDE_SPACE, Sample
from pipeline.ocean.zoo import RotatingEddy, ShearedCurrent, TidalEllipse, UniformCurrent
from pipeline.glider.flight import fly, sawtooth_depth_m, whole_yo_duration_s, yo_period_s

U = 0.75 / 3.6
T0 = np.datetime64("2016-09-09T18:00:00", "ns")


def test_sawtooth_depth_analytic():
    w = U * np.tan(np.deg2rad(26.0))
    t_bottom = 60.0 / w
    t = np.array([0.0, t_bottom / 2, t_bottom, 1.5 * t_bottom, 2 * t_bottom, 2.25 * t_bottom])
    d = sawtooth_depth_m(t, 60.0, 26.0, U)
    np.testing.assert_allclose(d, [0, 30, 60, 30, 0, 15], atol=1e-9)
    assert yo_period_s(60.0, 26.0, U) == pytest.approx(2 * t_bottom)
    # whole yos: 2.4 yos -> 2, 2.6 -> 3, a short segment -> 1
    p = 2 * t_bottom
    np.testing.assert_allclose(whole_yo_duration_s([2.4 * p, 2.6 * p, 0.2 * p], 60.0, 26.0, U), [2 * p, 3 * p, p])


def test_zero_current_ends_on_the_geodesic():
    lat0, lon0 = np.array([34.0, -60.0, 70.0]), np.array([-120.0, 0.0, 179.99])
    heading, dur = np.array([10.0, 200.0, 90.0]), np.array([3600.0, 12345.6, 0.0])
    f = fly(lat0, lon0, heading, dur, T0, UniformCurrent(), speed_mps=U, pitch_deg=26, max_depth_m=60)
    lat, lon = geo.forward(lat0, lon0, heading, U * dur)
    np.testing.assert_allclose(geo.inverse(f.end_lat_deg, f.end_lon_deg, lat, lon)[0], 0.0, atol=1e-6)
    assert f.inside.all() and f.converged.all()


@pytest.mark.parametrize("u, v", [(0.1, 0.0), (-0.05, 0.12), (0.0, -0.3)])
def test_uniform_current_drift_is_exact(u, v):
    dur = np.array([1000.5, 7200.0])
    f = fly([40.0, 40.0], [-70.0, -70.0], [45.0, 300.0], dur, T0, UniformCurrent(u_east_mps=u, v_north_mps=v),
            speed_mps=U, pitch_deg=26, max_depth_m=60)
    h = np.deg2rad([45.0, 300.0])
    np.testing.assert_allclose(f.end_east_m, U * np.sin(h) * dur + u * dur, atol=1e-6)
    np.testing.assert_allclose(f.end_north_m, U * np.cos(h) * dur + v * dur, atol=1e-6)


def test_sheared_current_averages_over_the_yo():
    # whole yos: the depth-mean current is u_surface + shear * max_depth / 2
    field = ShearedCurrent(u_surface_mps=0.2, v_surface_mps=0.0, u_shear_per_s=-0.002, v_shear_per_s=0.001)
    dur = 4 * yo_period_s(60.0, 26.0, U)
    f = fly(34.0, -120.0, 0.0, dur, T0, field, speed_mps=U, pitch_deg=26, max_depth_m=60)
    assert f.end_east_m[0] == pytest.approx((0.2 - 0.002 * 30) * dur, abs=0.1)  # O(dt^2) at the turns
    assert f.end_north_m[0] == pytest.approx(U * dur + 0.001 * 30 * dur, abs=0.1)


def test_tidal_current_integral():
    field = TidalEllipse(mean_u_mps=0.02, semi_major_mps=0.1, semi_minor_mps=0.0, inclination_deg=0.0, epoch=T0)
    dur = 5 * 3600.0
    f = fly(34.0, -120.0, 90.0, dur, T0, field, speed_mps=U, pitch_deg=26, max_depth_m=60)
    w = 2 * np.pi / field.period_s
    expected = U * dur + 0.02 * dur + 0.1 * np.sin(w * dur) / w
    assert f.end_east_m[0] == pytest.approx(expected, abs=0.1)


def test_eddy_matches_an_independent_ode_solver():
    eddy = RotatingEddy(center_lat_deg=34.0, center_lon_deg=-120.0, radius_m=4000.0, max_speed_mps=0.3)
    lat0, lon0, heading, dur = 34.01, -120.03, 60.0, 6 * 3600.0
    h = np.deg2rad(heading)

    def rhs(t, y):
        lat, lon = geo.offset(lat0, lon0, y[0], y[1])
        u, v = eddy.velocity(t, lat, lon, 0.0)
        return [U * np.sin(h) + float(u), U * np.cos(h) + float(v)]

    ref = solve_ivp(rhs, (0, dur), [0.0, 0.0], rtol=1e-10, atol=1e-6).y[:, -1]
    f = fly(lat0, lon0, heading, dur, T0, eddy, speed_mps=U, pitch_deg=26, max_depth_m=60, time_step_s=10.0)
    assert np.hypot(f.end_east_m[0] - ref[0], f.end_north_m[0] - ref[1]) < 1.0
    assert f.converged[0]


def test_track_arrays_are_padded():
    f = fly([34.0, 34.0], [-120.0, -120.0], [0.0, 90.0], [100.0, 30.0], T0, UniformCurrent(u_east_mps=0.1),
            speed_mps=U, pitch_deg=26, max_depth_m=60, time_step_s=20.0, track=True)
    assert f.lat_deg.shape == (2, 6)
    assert np.isfinite(f.lat_deg[0]).all() and np.isfinite(f.lat_deg[1]).sum() == 3
    assert np.isnat(f.time_utc[1, 3:]).all()
    assert f.time_utc[1, 2] == T0 + np.timedelta64(30, "s")
    np.testing.assert_allclose(f.u_east_mps[0], 0.1)
    assert f.depth_m[0, 0] == 0.0 and f.depth_m[0, 1] == pytest.approx(20 * U * np.tan(np.deg2rad(26)))


class _HalfOcean(UniformCurrent):
    """A uniform current that is outside the model east of ``lon_edge``."""

    lon_edge: float = -119.99

    def sample(self, times, lats, lons, depths):
        s = super().sample(times, lats, lons, depths)
        out = np.asarray(lons) > self.lon_edge
        reason = np.where(out, OUTSIDE_SPACE, 0).astype(np.int8)
        return Sample(np.where(out, np.nan, s.u_east_mps), np.where(out, np.nan, s.v_north_mps), reason)


def test_leaving_the_ocean_is_flagged():
    f = fly([34.0, 34.0], [-120.0, -120.0], [90.0, 270.0], [7200.0, 7200.0], T0, _HalfOcean(u_east_mps=0.05),
            speed_mps=U, pitch_deg=26, max_depth_m=60)
    assert f.inside.tolist() == [False, True]


def test_bad_duration_raises():
    with pytest.raises(ReplayError, match="duration"):
        fly(34.0, -120.0, 0.0, -5.0, T0, UniformCurrent(), speed_mps=U, pitch_deg=26, max_depth_m=60)

"""Aiming: analytic on-board forms; the aim solver's A = W - v T for uniform currents, landing on
W through eddies and generated ROMS files; flags."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline import geo
from pipeline.config import ReplayParams
from pipeline.errors import ReplayError
from pipeline.ocean.zoo import RotatingEddy, UniformCurrent
from pipeline.glider.flight import fly
from pipeline.glider.onboard import aim_glider
from pipeline.glider.solver import solve_aim

U = 0.75 / 3.6
T0 = np.datetime64("2016-09-09T18:00:00", "ns")
LATS = np.array([-45.0, 0.0, 34.0, 39.5, 62.0])
LONS = np.array([170.0, -30.0, -120.0, -74.0, 5.0])
OFFSETS = (np.array([2500.0, -1800.0, 300.0, -2900.0, 1200.0]), np.array([400.0, 2200.0, -3100.0, -600.0, 2600.0]))


def _wpts():
    return geo.offset(LATS, LONS, *OFFSETS)


def aim_ocean(lat0, lon0, wlat, wlon, t0, field, params: ReplayParams):
    """The solver with the replay's settings (the paper's speed, pitch and default depth)."""
    n = np.size(lat0)
    return solve_aim(lat0, lon0, wlat, wlon, np.broadcast_to(t0, (n,)), field, speed_mps=np.full(n, params.speed_mps),
                     pitch_deg=np.full(n, params.pitch_deg), max_depth_m=np.full(n, params.default_max_depth_m),
                     time_step_s=params.time_step_s, tolerance_m=params.tolerance_m, max_flights=params.max_iterations,
                     max_dive_s=params.max_dive_s)


def test_zero_current_aims_at_the_waypoint():
    wlat, wlon = _wpts()
    for form in ("firmware", "exact"):
        lat, lon = aim_glider(LATS, LONS, wlat, wlon, 0.0, 0.0, speed_mps=U, form=form)
        assert geo.inverse(lat, lon, wlat, wlon)[0].max() < 1e-6
    aim = aim_ocean(LATS, LONS, wlat, wlon, T0, UniformCurrent(), ReplayParams())
    assert geo.inverse(aim.lat_deg, aim.lon_deg, wlat, wlon)[0].max() < 1e-6
    assert aim.converged.all() and (aim.flights == 1).all()


def test_firmware_form_is_exact():
    wlat, wlon = _wpts()
    vx, vy = np.array([0.1, -0.05, 0.0, 0.2, -0.15]), np.array([0.0, 0.08, -0.12, 0.05, -0.1])
    lat, lon = aim_glider(LATS, LONS, wlat, wlon, vx, vy, speed_mps=U)
    e, n = geo.enu(LATS, LONS, lat, lon)
    t = np.hypot(*OFFSETS) / U
    np.testing.assert_allclose(e, OFFSETS[0] - vx * t, atol=1e-6)
    np.testing.assert_allclose(n, OFFSETS[1] - vy * t, atol=1e-6)


def test_exact_form_solves_the_triangle():
    wlat, wlon = _wpts()
    vx, vy = np.array([0.1, -0.05, 0.0, 0.2, -0.15]), np.array([0.0, 0.08, -0.12, 0.05, -0.1])
    lat, lon = aim_glider(LATS, LONS, wlat, wlon, vx, vy, speed_mps=U, form="exact")
    e, n = geo.enu(LATS, LONS, lat, lon)
    t = np.hypot(e, n) / U  # |A - L| = U T and A = W - v T
    np.testing.assert_allclose(e, OFFSETS[0] - vx * t, atol=1e-6)
    np.testing.assert_allclose(n, OFFSETS[1] - vy * t, atol=1e-6)
    # faster than the glider: no solution
    lat, _ = aim_glider(LATS[:1], LONS[:1], wlat[:1], wlon[:1], -0.5, 0.0, speed_mps=U, form="exact")
    assert np.isnan(lat[0])


def test_no_correction_or_no_estimate_aims_at_the_waypoint():
    wlat, wlon = _wpts()
    lat, lon = aim_glider(LATS, LONS, wlat, wlon, 0.1, 0.1, speed_mps=U, correction=False)
    assert geo.inverse(lat, lon, wlat, wlon)[0].max() < 1e-6
    lat, lon = aim_glider(LATS, LONS, wlat, wlon, np.nan, np.nan, speed_mps=U)
    assert geo.inverse(lat, lon, wlat, wlon)[0].max() < 1e-6
    with pytest.raises(ReplayError, match="form"):
        aim_glider(LATS, LONS, wlat, wlon, 0.0, 0.0, speed_mps=U, form="other")


@pytest.mark.parametrize("direction_deg", [0.0, 90.0, 135.0, 225.0, 300.0])
def test_uniform_current_gives_w_minus_vt(direction_deg):
    speed = 0.12
    u, v = speed * np.sin(np.deg2rad(direction_deg)), speed * np.cos(np.deg2rad(direction_deg))
    wlat, wlon = _wpts()
    aim = aim_ocean(LATS, LONS, wlat, wlon, T0, UniformCurrent(u_east_mps=u, v_north_mps=v), ReplayParams())
    assert aim.converged.all() and aim.inside.all()
    e, n = geo.enu(LATS, LONS, aim.lat_deg, aim.lon_deg)
    t = np.hypot(e, n) / U
    np.testing.assert_allclose(aim.flight_time_s, t, rtol=1e-9)
    assert np.hypot(e - (OFFSETS[0] - u * t), n - (OFFSETS[1] - v * t)).max() < 1.0
    # the exact on-board form solves the same triangle
    glat, glon = aim_glider(LATS, LONS, wlat, wlon, u, v, speed_mps=U, form="exact")
    assert geo.inverse(aim.lat_deg, aim.lon_deg, glat, glon)[0].max() < 1.0


def test_aim_lands_on_the_waypoint_through_an_eddy():
    eddy = RotatingEddy(center_lat_deg=34.0, center_lon_deg=-120.0, radius_m=4000.0, max_speed_mps=0.1)
    rng = np.random.default_rng(3)
    lat0, lon0 = 34.0 + rng.normal(0, 0.02, 20), -120.0 + rng.normal(0, 0.02, 20)
    wlat, wlon = geo.offset(lat0, lon0, rng.uniform(-3000, 3000, 20), rng.uniform(-3000, 3000, 20))
    aim = aim_ocean(lat0, lon0, wlat, wlon, T0, eddy, ReplayParams())
    assert aim.converged.all() and (aim.miss_m < 1.0).all()
    # an independent flight (fresh track relaxation) towards A lands on W
    _, bearing = geo.inverse(lat0, lon0, aim.lat_deg, aim.lon_deg)
    f = fly(lat0, lon0, bearing, aim.flight_time_s, T0, eddy, speed_mps=U, pitch_deg=26, max_depth_m=60)
    assert geo.inverse(f.end_lat_deg, f.end_lon_deg, wlat, wlon)[0].max() < 1.05
    np.testing.assert_allclose(geo.inverse(aim.pred_lat_deg, aim.pred_lon_deg, wlat, wlon)[0], aim.miss_m, atol=1e-3)


def test_batches_of_flights_give_the_same_results_as_one(monkeypatch):
    """Flights go in batches of similar length; every segment's aim and track are its own, so the
    batch size changes nothing (here 3 against all 20 at once, lengths 0.3-12 km)."""
    import pipeline.glider.flight as flight

    eddy = RotatingEddy(center_lat_deg=34.0, center_lon_deg=-120.0, radius_m=4000.0, max_speed_mps=0.1)
    rng = np.random.default_rng(4)
    lat0, lon0 = 34.0 + rng.normal(0, 0.02, 20), -120.0 + rng.normal(0, 0.02, 20)
    r, b = rng.uniform(300, 12000, 20), rng.uniform(0, 360, 20)
    wlat, wlon = geo.offset(lat0, lon0, r * np.sin(np.deg2rad(b)), r * np.cos(np.deg2rad(b)))
    runs = []
    for size in (3, 64):
        monkeypatch.setattr(flight, "BATCH_SEGMENTS", size)
        aim = aim_ocean(lat0, lon0, wlat, wlon, T0, eddy, ReplayParams())
        f = fly(lat0, lon0, b, aim.flight_time_s, T0, eddy, speed_mps=U, pitch_deg=26, max_depth_m=60, track=True)
        runs.append((aim, f))
    (a1, f1), (a2, f2) = runs
    for name in ("lat_deg", "lon_deg", "flights", "miss_m", "flight_time_s", "pred_lat_deg"):
        np.testing.assert_array_equal(getattr(a1, name), getattr(a2, name), err_msg=name)
    for name in ("end_lat_deg", "lat_deg", "depth_m", "u_east_mps", "time_utc"):
        np.testing.assert_array_equal(getattr(f1, name), getattr(f2, name), err_msg=name)
    assert a1.converged.all() and np.isfinite(f1.lat_deg).sum() > 2000


def test_unreachable_and_missing_waypoints_are_flagged():
    wlat, wlon = _wpts()
    wlat = wlat.copy()
    wlat[1] = np.nan
    aim = aim_ocean(LATS, LONS, wlat, wlon, T0, UniformCurrent(u_east_mps=0.5), ReplayParams(max_iterations=15))
    assert np.isnan(aim.lat_deg[1]) and aim.flights[1] == 0 and aim.status[1] == "invalid"
    # a current faster than the glider (0.5 m/s east): W is reachable only downstream, where
    # U^2 T^2 = |W - v T|^2 has a positive root; elsewhere no aim, and no iterate is written as one
    for k in (0, 2, 3, 4):
        we, wn = OFFSETS[0][k], OFFSETS[1][k]
        a, b, c = U * U - 0.25, we * 0.5, we * we + wn * wn
        reachable = b > 0 and b * b + a * c >= 0
        assert aim.status[k] == ("converged" if reachable else "no_solution"), k
        assert np.isfinite(aim.lat_deg[k]) == reachable and aim.flights[k] <= 15


@pytest.mark.parametrize("lat_deg, lon_deg, direction_deg", [
    (-40.0, 150.0, 20.0), (0.5, -30.0, 110.0), (34.0, -120.0, 200.0), (60.0, 5.0, 290.0)])
def test_uniform_current_in_a_generated_roms_file(tmp_path, lat_deg, lon_deg, direction_deg):
    from pipeline.ocean import open_reader
    from pipeline.ocean.generator import write_roms

    speed = 0.1
    u, v = speed * np.sin(np.deg2rad(direction_deg)), speed * np.cos(np.deg2rad(direction_deg))
    box = 0.06 / np.cos(np.deg2rad(lat_deg))
    path = write_roms(tmp_path / "uniform.nc", UniformCurrent(u_east_mps=u, v_north_mps=v),
                      lat_range=(lat_deg - 0.06, lat_deg + 0.06), lon_range=(lon_deg - box, lon_deg + box),
                      times=np.array(["2016-09-09T12", "2016-09-10T12"], dtype="datetime64[ns]"),
                      resolution_m=1000.0, bathymetry=200.0, velocity_digits=7)
    ocean = open_reader(path)
    assert ocean.synthetic
    lat0, lon0 = np.full(4, lat_deg), np.full(4, lon_deg)
    de, dn = np.array([2000.0, -1500.0, 0.0, 2500.0]), np.array([1000.0, 2000.0, -2500.0, 0.0])
    wlat, wlon = geo.offset(lat0, lon0, de, dn)
    aim = aim_ocean(lat0, lon0, wlat, wlon, T0, ocean, ReplayParams(tolerance_m=0.5))
    assert aim.converged.all() and aim.inside.all()
    e, n = geo.enu(lat0, lon0, aim.lat_deg, aim.lon_deg)
    t = np.hypot(e, n) / U
    assert np.hypot(e - (de - u * t), n - (dn - v * t)).max() < 1.0

"""The aim solver against the closed form: in a uniform current v the aim point is A = W - v T
with T solving |W - L - v T| = U T (written out here, not with the solver's helper)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipeline import geo
from pipeline.glider.solver import solve_aim
from pipeline.ocean.zoo import ShearedCurrent, UniformCurrent

U = 0.75 / 3.6
L = (33.3, -118.4)
BEARING_DEG = 40.0
RANGE_M = 1000.0  # 0.9 U opposing: T = 13.3 h, under the 24 h max_dive_s
T0 = np.datetime64("2009-04-20T12:00", "ns")


def _closed_form(we, wn, vx, vy):
    a = U * U - vx * vx - vy * vy
    b = we * vx + wn * vy
    c = we * we + wn * wn
    t = (-b + math.sqrt(b * b + a * c)) / a
    return we - vx * t, wn - vy * t, t


def _current(ratio, relative_deg):
    """A current of ratio x U flowing at ``relative_deg`` from the L -> W bearing (180: opposing)."""
    d = math.radians(BEARING_DEG + relative_deg)
    return ratio * U * math.sin(d), ratio * U * math.cos(d)


@pytest.mark.parametrize("ratio,relative", [(0.5, 180.0), (0.8, 180.0), (0.9, 180.0), (0.95, 90.0), (0.9, 0.0),
                                            (0.95, 135.0), (0.3, -60.0)])
def test_uniform_currents_converge_to_the_closed_form(ratio, relative):
    vx, vy = _current(ratio, relative)
    wlat, wlon = geo.forward(L[0], L[1], BEARING_DEG, RANGE_M)
    sol = solve_aim([L[0]], [L[1]], [wlat], [wlon], [T0], UniformCurrent(u_east_mps=vx, v_north_mps=vy),
                    speed_mps=U, pitch_deg=26.0, max_depth_m=60.0, time_step_s=20.0)
    we, wn = geo.enu(L[0], L[1], wlat, wlon)
    ae, an, t = _closed_form(float(we), float(wn), vx, vy)
    got_e, got_n = geo.enu(L[0], L[1], sol.lat_deg[0], sol.lon_deg[0])
    assert sol.status[0] == "converged"
    assert math.hypot(float(got_e) - ae, float(got_n) - an) < 2.0
    assert sol.flight_time_s[0] == pytest.approx(t, rel=1e-3)
    assert sol.flights[0] <= 10


def test_a_current_faster_than_the_glider_has_no_aim():
    vx, vy = _current(1.1, 180.0)
    wlat, wlon = geo.forward(L[0], L[1], BEARING_DEG, RANGE_M)
    sol = solve_aim([L[0]], [L[1]], [wlat], [wlon], [T0], UniformCurrent(u_east_mps=vx, v_north_mps=vy),
                    speed_mps=U, pitch_deg=26.0, max_depth_m=60.0, time_step_s=20.0)
    assert sol.status[0] == "no_solution" and np.isnan(sol.lat_deg[0]) and np.isnan(sol.flight_time_s[0])


def test_a_flight_longer_than_the_longest_dive_is_no_aim():
    vx, vy = _current(0.9, 180.0)  # T = 1 km / (0.1 U) = 13.3 h
    wlat, wlon = geo.forward(L[0], L[1], BEARING_DEG, RANGE_M)
    sol = solve_aim([L[0]], [L[1]], [wlat], [wlon], [T0], UniformCurrent(u_east_mps=vx, v_north_mps=vy),
                    speed_mps=U, pitch_deg=26.0, max_depth_m=60.0, time_step_s=20.0, max_dive_s=6 * 3600.0)
    assert sol.status[0] == "beyond_max_dive" and np.isnan(sol.lat_deg[0])


def test_a_sheared_current_lands_on_w():
    """Depth-varying current: no closed form, but the surfacing of the aim must be W (1 m)."""
    wlat, wlon = geo.forward(L[0], L[1], BEARING_DEG, RANGE_M)
    field = ShearedCurrent(u_surface_mps=-0.12, v_surface_mps=-0.1, u_shear_per_s=0.002, v_shear_per_s=0.001)
    sol = solve_aim([L[0]], [L[1]], [wlat], [wlon], [T0], field, speed_mps=U, pitch_deg=26.0, max_depth_m=60.0,
                    time_step_s=20.0)
    assert sol.status[0] == "converged" and sol.miss_m[0] < 1.0 and sol.flights[0] <= 10
    assert geo.inverse(sol.pred_lat_deg[0], sol.pred_lon_deg[0], wlat, wlon)[0] < 1.0

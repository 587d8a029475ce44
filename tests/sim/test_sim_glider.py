"""The virtual glider: aiming, the Slocum current estimate, dead-reckoning error, twins."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline import geo
from pipeline.ocean.zoo import UniformCurrent
from pipeline.sim import fields
from pipeline.sim.glider import fly_missions, runs_of


def _fly(sc, aim=None, truth=None, seed=0):
    model = fields.model_field(sc)
    return fly_missions(runs_of(sc, aim), fields.truth_field(sc, model) if truth is None else truth, model, seed)


def test_perfect_model_and_dr_hit_every_waypoint_onboard_does_not(make_scenario):
    # zero model error, zero DR and GPS noise, a current sheared with depth (0.15 -> -0.03 m/s east)
    sc = make_scenario()
    ocean = _fly(sc, "ocean")
    onboard = _fly(sc, "glider")
    seg_o = ocean[ocean.surfacing_id > 0]
    seg_g = onboard[onboard.surfacing_id > 0]
    assert len(seg_o) == len(seg_g) == 5
    assert seg_o.surfacing_error_m.max() < 3.0          # within a few metres of every waypoint
    assert seg_g.surfacing_error_m.min() > 50.0         # the firmware aim misses every one
    assert seg_g.surfacing_error_m.iloc[0] > 500.0      # first dive: no current estimate yet


def test_slocum_current_estimate_is_the_true_current_without_dr_error(make_scenario):
    sc = make_scenario(ocean={"field": "uniform", "options": {"u_east_mps": 0.1, "v_north_mps": -0.05}})
    df = _fly(sc, "glider")
    later = df[df.surfacing_id > 0]
    # (fix - DR) / time underwater; the fix is rounded to 0.001' (< 1.9 m) over > 2 h underwater
    np.testing.assert_allclose(later.water_vx_mps, 0.1, atol=3e-4)
    np.testing.assert_allclose(later.water_vy_mps, -0.05, atol=3e-4)
    assert (df.surfacing_id == 0).sum() == 1 and df.water_vx_mps.iloc[0] == 0.0
    # the DR position on arrival is the aim point of the dive before
    np.testing.assert_allclose(later.dr_lat_deg.to_numpy(), df.aim_lat_deg.to_numpy()[:-1])


def test_exact_onboard_form_hits_in_a_uniform_current(make_scenario):
    sc = make_scenario(ocean={"field": "uniform", "options": {"u_east_mps": 0.1, "v_north_mps": -0.05}},
                       glider={"onboard_form": "exact"})
    df = _fly(sc, "glider")
    # after the first dive (no estimate yet), every dive that was not cut short by max_dive_s hits
    hit = df[(df.surfacing_id > 1) & (df.because == "waypoint")]
    assert len(hit) >= 3 and hit.surfacing_error_m.max() < 5.0
    assert (df.because == "max_dive_time").sum() == 1  # the long dive back against the current


def test_dr_error_lumps_into_the_current_estimate(make_scenario):
    # still water: everything the glider calls current is its own dead-reckoning error
    sc = make_scenario(ocean={"field": "uniform", "options": {}}, glider={"dr_noise_scale": 1.0})
    df = _fly(sc, "glider", seed=3)
    later = df.iloc[1:]
    prev = df.iloc[:-1]
    est_e = later.water_vx_mps.to_numpy() * prev.dive_duration_s.to_numpy()
    est_n = later.water_vy_mps.to_numpy() * prev.dive_duration_s.to_numpy()
    np.testing.assert_allclose(est_e, prev.dr_error_east_m, atol=2.0)
    np.testing.assert_allclose(est_n, prev.dr_error_north_m, atol=2.0)
    assert np.hypot(est_e, est_n).max() > 10.0


def test_dr_error_statistics_match_the_noise_model(make_scenario):
    # many missions in still water: lateral error / sigma is standard normal
    g = make_scenario().gliders[0]
    missions = [{"start_utc": "2009-04-22T00:00:00Z", "start_lat_deg": 33.5, "start_lon_deg": -118.55,
                 "segments": 1, "waypoints": [[33.518, -118.55]]}] * 400
    sc = make_scenario(ocean={"field": "uniform", "options": {}}, glider={"dr_noise_scale": 1.0},
                       gliders=[{"name": g.name, "missions": missions}])
    df = _fly(sc, "glider", seed=11)
    arr = df[df.surfacing_id == 1]
    e, n = geo.enu(33.5, -118.55, arr.true_lat_deg, arr.true_lon_deg)
    cross = e  # the dive heads north: cross-track is east
    sigma = 582.9 / 3 * (2000.0 / 2000.0) ** 1.5
    assert np.std(cross) == pytest.approx(sigma, rel=0.1)
    assert np.std(n - 2000.0) < 5.0  # the depth sensor observes the forward speed


def test_twins_share_their_noise_draws(make_scenario):
    sc = make_scenario(glider={"dr_noise_scale": 1.0, "gps_noise_m": 5.0})
    model = fields.model_field(sc)
    both = fly_missions(runs_of(sc, "glider") + runs_of(sc, "ocean"), model, model, seed=4)
    first = both[both.surfacing_id == 0].set_index("aim_method")
    assert first.loc["glider", "fix_lat_deg"] == first.loc["ocean", "fix_lat_deg"]
    a = both[both.aim_method == "glider"].reset_index(drop=True)
    b = both[both.aim_method == "ocean"].reset_index(drop=True)
    assert not np.allclose(a.aim_lat_deg, b.aim_lat_deg)  # same draws, different aims


def test_leaving_the_ocean_is_an_error_naming_the_mission(make_scenario):
    from pipeline.errors import ConfigError

    class Island(UniformCurrent):
        def sample(self, times, lats, lons, depths):
            s = super().sample(times, lats, lons, depths)
            land = np.asarray(lats) > 33.51
            return type(s)(np.where(land, np.nan, s.u_east_mps), np.where(land, np.nan, s.v_north_mps),
                           np.where(land, 1, s.reason).astype(np.int8))

    sc = make_scenario()
    with pytest.raises(ConfigError, match="tester-2009-111-0.*left the truth ocean"):
        fly_missions(runs_of(sc), Island(), Island(), seed=0)

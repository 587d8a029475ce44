"""The truth glider flying the registry's causal forecast methods (tidal, fleet, hybrid) with the
replay's own forecast functions, and their causality."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.errors import ConfigError
from pipeline.sim import fields, twin
from pipeline.sim.forecast import forecast_currents, segments
from pipeline.sim.glider import fly_missions, runs_of

SQUARE = [[33.50, -118.5285], [33.518, -118.5285], [33.518, -118.55], [33.50, -118.55]]


def _mission(start, segments_n=5):
    return {"start_utc": start, "start_lat_deg": 33.50, "start_lon_deg": -118.55, "segments": segments_n,
            "waypoints": SQUARE}


@pytest.fixture
def fleet_scenario(make_scenario):
    # a tidal ellipse: the current changes within a mission, so the forecasts matter; two gliders
    # at once (the fleet), and a second mission of the first glider days later (the tidal fit's
    # history from the earlier mission)
    def make(gliders):
        return make_scenario(ocean={"field": "tidal", "options": {"mean_u_mps": 0.05, "semi_major_mps": 0.12, "semi_minor_mps": 0.04}},
                             glider={"flight_model": "slocum", "gps_noise_m": 3.0, "surface_time_s": 300.0,
                                     "gps_acquire_s": 30.0},
                             model_error={"rms_mps": 0.0}, gliders=gliders)
    return make


GLIDERS = [{"name": "one", "missions": [_mission("2009-04-22T00:00:00Z", 12), _mission("2009-04-25T00:00:00Z")]},
           {"name": "two", "missions": [_mission("2009-04-22T01:00:00Z", 12)]}]


def test_tidal_fleet_hybrid_fly_with_finite_errors(fleet_scenario, tmp_path):
    sc = fleet_scenario(GLIDERS)
    res = twin(sc, [0.0, 0.05], tmp_path, seed=4, methods=("glider", "tidal", "fleet", "hybrid"))
    s = res.summary
    assert sorted(s.aim_method.unique()) == ["fleet", "glider", "hybrid", "tidal"]
    assert (s.n_segments == 12 + 5 + 12).all()
    assert np.isfinite(s[["median_m", "p90_m", "median_ci_low_m"]].to_numpy()[:, :2]).all()
    seg = res.surfacings[res.surfacings.surfacing_id > 0]
    assert np.isfinite(seg.surfacing_error_m).all()
    dives = res.surfacings[res.surfacings.surfacing_id < res.surfacings.groupby("mission").surfacing_id.transform("max")]
    aimed = dives.groupby("aim_method").aim_ocean_lat_deg.apply(lambda a: np.isfinite(a).mean())
    # fleet and hybrid aim from the first dive after a surfacing with a realised current; the
    # tidal fit needs a day of the glider's own history: one's second mission has it from its
    # first dive (the earlier mission, flown first), the 12-dive missions late
    assert aimed["fleet"] > 0.85 and aimed["hybrid"] > 0.85 and 0.2 < aimed["tidal"] < 0.9
    second = dives[(dives.aim_method == "tidal") & (dives.mission == runs_of(sc)[1].mission_id)]
    assert np.isfinite(second.aim_ocean_lat_deg).all()
    assert not np.isfinite(dives[dives.aim_method == "glider"].aim_ocean_lat_deg).any()


def test_a_dives_forecast_uses_only_earlier_surfacings(fleet_scenario):
    sc = fleet_scenario(GLIDERS)
    model = fields.model_field(sc)
    rows = fly_missions(runs_of(sc, "fleet") + runs_of(sc, "hybrid") + runs_of(sc, "tidal"), model, model, 4)
    seg = segments(rows)
    mission = runs_of(sc)[0].mission_id
    for aim, sid in (("fleet", 4), ("hybrid", 4), ("tidal", 11)):
        pool = seg[seg.aim_method == aim].reset_index(drop=True)
        dive = pool[(pool.mission == mission) & (pool.segment_id == sid)].reset_index(drop=True)
        t0 = dive.start_time_utc.iloc[0]

        def forecast(p):
            at = p[(p.mission == mission) & (p.segment_id == sid)].reset_index(drop=True)
            return np.array(forecast_currents(aim, p, at, model, np.array([60.0])))

        base = forecast(pool)
        assert np.isfinite(base).all()
        later = pool.end_time_utc > t0  # known after the dive starts (NaT: never known, no realised current)
        assert later.any() and (pool.end_time_utc <= t0).any()
        # every segment that ends after the dive starts (this glider's and the other's) perturbed:
        # the forecast does not move
        moved = pool.copy()
        moved.loc[later, ["realised_water_vx_mps", "realised_water_vy_mps"]] = 5.0
        moved.loc[later, "end_lat_deg"] += 0.01
        assert np.array_equal(forecast(moved), base)
        # an earlier one perturbed: it does (the test can fail)
        earlier = pool.copy()
        k = np.flatnonzero((pool.end_time_utc <= t0) & (pool.mission == mission))[-1]
        earlier.loc[k, ["realised_water_vx_mps", "realised_water_vy_mps"]] += 0.3
        assert not np.allclose(forecast(earlier), base)


def test_a_later_glider_leaves_an_earlier_missions_aims_alone(fleet_scenario):
    # the waves fly missions in time order: a mission that starts after one ended cannot change it
    early = [{"name": "one", "missions": [_mission("2009-04-22T00:00:00Z", 6)]}]
    late = early + [{"name": "two", "missions": [_mission("2009-04-24T00:00:00Z", 6)]}]
    alone = fleet_scenario(early)
    both = fleet_scenario(late)
    model = fields.model_field(alone)
    a = fly_missions(runs_of(alone, "fleet"), model, model, 9)
    b = fly_missions(runs_of(both, "fleet"), model, model, 9)
    first = b[b.glider == "one"].reset_index(drop=True)
    cols = ["aim_lat_deg", "aim_lon_deg", "true_lat_deg", "surfacing_error_m"]
    assert np.array_equal(first[cols].to_numpy(), a[cols].to_numpy(), equal_nan=True)
    # and the later glider's first dive is aimed with the earlier one's currents (the fleet's)
    two = b[(b.glider == "two") & (b.surfacing_id == 0)]
    assert np.isfinite(two.aim_ocean_lat_deg).all()


def test_a_method_the_simulator_cannot_fly_is_refused(fleet_scenario, tmp_path):
    with pytest.raises(ConfigError, match="cannot fly aiming method.*'kalman'"):
        twin(fleet_scenario(GLIDERS), [0.0], tmp_path, seed=1, methods=("glider", "kalman"))

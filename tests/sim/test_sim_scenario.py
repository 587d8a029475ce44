"""Scenario loading and validation (pipeline/sim/scenarios/*.toml)."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline import geo
from pipeline.errors import ConfigError
from pipeline.sim.scenario import load_scenario


def test_demo_is_the_papers_data_set():
    sc = load_scenario("demo")
    assert [g.name for g in sc.gliders] == ["rusalka", "heha"]
    missions = [m for g in sc.gliders for m in g.missions]
    assert sum(m.n_segments + 1 for m in missions) == 144  # about 140 surfacings
    starts = np.array([m.start_utc for m in missions])
    assert str(starts.min())[:7] == "2009-04" and str(starts.max())[:7] == "2009-05"
    for g in sc.gliders:
        s = g.settings
        assert (s.max_depth_m, s.pitch_deg, s.current_correction, s.aim) == (60.0, 26.0, True, "glider")
        assert s.speed_mps == pytest.approx(0.75 / 3.6, abs=1e-15)
        for m in g.missions:
            w = np.array(m.waypoints_deg)
            loop = np.vstack([w, w[:1]])
            legs, _ = geo.inverse(loop[:-1, 0], loop[:-1, 1], loop[1:, 0], loop[1:, 1])
            assert np.all(np.abs(legs - 2000.0) < 50.0)  # waypoints about 2 km apart


def test_bare_name_and_path_load_the_same(tmp_path):
    by_name = load_scenario("demo")
    by_path = load_scenario(by_name.source)
    assert by_name == by_path


@pytest.mark.parametrize("change, message", [
    ({"colour": "red"}, "unknown key"),
    ({"name": "Bad-Name"}, "name must match"),
    ({"glider": {"pitch_deg": 95.0}}, "pitch_deg"),
    ({"glider": {"aim": "compass"}}, "aim must be"),
    ({"region": {"lat_deg": [34.0, 33.0]}}, "min < max"),
    ({"model_error": {"rms_mps": -1.0}}, "rms_mps"),
])
def test_bad_values_name_the_key(change, message, make_scenario):
    with pytest.raises(ConfigError, match=message):
        make_scenario(**change)


def test_waypoint_outside_region_is_named(make_scenario, base_data):
    g0 = base_data["gliders"][0]
    g = [dict(g0, missions=[dict(g0["missions"][0], waypoints=[[40.0, -118.5]])])]
    with pytest.raises(ConfigError, match=r"waypoints\[0\].*outside the scenario region"):
        make_scenario(gliders=g)


def test_glider_name_with_hyphen_is_refused(make_scenario, base_data):
    g = [dict(base_data["gliders"][0], name="he-ha-pe")]
    with pytest.raises(ConfigError, match="no '-'"):
        make_scenario(gliders=g)


def test_missing_scenario_lists_the_known_ones():
    with pytest.raises(ConfigError, match="known scenarios: .*demo"):
        load_scenario("no_such_scenario")


def test_bad_toml_is_a_config_error(tmp_path):
    p = tmp_path / "broken.toml"
    p.write_text("name = \n")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_scenario(p)

"""Small scenarios for the simulator tests (built as data, as the catalog's TOML would be)."""

from __future__ import annotations

import copy

import pytest

from pipeline.sim.scenario import Scenario, parse_scenario

BASE = {
    "name": "tiny",
    "seed": 5,
    "region": {"lat_deg": [33.40, 33.60], "lon_deg": [-118.70, -118.40]},
    "ocean": {"field": "sheared", "grid_step_km": 4.0, "n_levels": 4, "angle_deg": 0.0,
              "options": {"u_surface_mps": 0.15, "v_surface_mps": 0.05, "u_shear_per_s": -0.003,
                          "v_shear_per_s": 0.001}},
    "model_error": {"rms_mps": 0.0},
    "glider": {"flight_model": "kinematic", "speed_mps": 0.75 / 3.6, "gps_noise_m": 0.0, "dr_noise_scale": 0.0, "gps_acquire_s": 0.0,
               "surface_time_s": 0.0},
    "gliders": [{"name": "tester", "missions": [{
        "start_utc": "2009-04-22T00:00:00Z", "start_lat_deg": 33.50, "start_lon_deg": -118.55, "segments": 5,
        "waypoints": [[33.50, -118.5285], [33.518, -118.5285], [33.518, -118.55], [33.50, -118.55]]}]}],
}


def make(**changes) -> Scenario:
    """The BASE scenario with top-level tables updated by ``changes`` (dicts merge one level)."""
    data = copy.deepcopy(BASE)
    for k, v in changes.items():
        if isinstance(v, dict) and isinstance(data.get(k), dict):
            data[k].update(v)
        else:
            data[k] = v
    return parse_scenario(data, "tests/sim/conftest.py")


@pytest.fixture
def make_scenario():
    """:func:`make`: the BASE scenario with changes."""
    return make


@pytest.fixture
def base_data() -> dict:
    """A copy of the BASE scenario's data."""
    return copy.deepcopy(BASE)

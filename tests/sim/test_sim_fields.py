"""The simulator's oceans: model from the scenario, truth = model + error, hindcast file times."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.errors import ConfigError
from pipeline.ocean.zoo import CoastalField, SumField
from pipeline.sim import fields, load_scenario


def test_demo_model_truth_and_error_rms():
    sc = load_scenario("demo")
    model = fields.model_field(sc)
    assert isinstance(model, CoastalField) and model.seed == sc.seed
    assert model.coast.distance_m(33.5, -118.5) > 0  # the gliders fly offshore of the scenario's coast
    truth = fields.truth_field(sc, model)
    assert isinstance(truth, SumField)
    t = np.datetime64("2009-04-22", "ns") + np.arange(0, 26 * 24, 3) * np.timedelta64(1, "h")
    lat, lon = np.meshgrid(np.linspace(33.3, 33.6, 8), np.linspace(-118.7, -118.4, 8))
    tt = np.broadcast_to(t[:, None], (t.size, lat.size))
    a = model.sample(tt, lat.ravel(), lon.ravel(), 30.0)
    b = truth.sample(tt, lat.ravel(), lon.ravel(), 30.0)
    rms = np.sqrt(np.mean([(b.u_east_mps - a.u_east_mps) ** 2, (b.v_north_mps - a.v_north_mps) ** 2]))
    assert rms == pytest.approx(sc.model_error.rms_mps, rel=0.35)
    assert fields.truth_field(sc.with_model_error(0.0), model) is model


def test_unknown_field_and_option_are_named(make_scenario):
    with pytest.raises(ConfigError, match="unknown field 'vortex'"):
        fields.model_field(make_scenario(ocean={"field": "vortex"}))
    with pytest.raises(ConfigError, match=r"options \['spin'\] are not parameters of ShearedCurrent"):
        fields.model_field(make_scenario(ocean={"options": {"spin": 1.0}}))
    with pytest.raises(ConfigError, match="options.coast must be"):
        fields.model_field(make_scenario(ocean={"field": "coastal", "options": {"coast": [1, 2]}}))


def test_hindcast_files_are_whole_days_that_join():
    t0, t1 = np.datetime64("2009-04-22T05:00", "ns"), np.datetime64("2009-04-24T01:00", "ns")
    files = fields.hindcast_times(t0, t1, 1.0, 24)
    assert [str(f[0])[:13] for f in files] == ["2009-04-22T00", "2009-04-23T00", "2009-04-24T00"]
    assert all(f.size == 25 for f in files)
    assert all(a[-1] == b[0] for a, b in zip(files[:-1], files[1:]))


def test_lagged_truth_is_a_different_field_with_a_measured_error(make_scenario):
    import dataclasses

    from pipeline.sim import fields as f

    sc = make_scenario(ocean={"field": "tidal", "options": {"semi_major_mps": 0.1, "semi_minor_mps": 0.02}},
                       model_error={"rms_mps": 0.03, "kind": "lagged"})
    model = f.model_field(sc)
    truth = f.truth_field(sc, model)
    assert isinstance(truth, f.LaggedField) and 0 < truth.lag_s < 6 * 3600
    # the error is measured, not injected: at least the requested RMS, at the shortest 10-min lag
    e = f.measured_error_mps(sc, truth, model)
    assert 0.03 <= e < 0.04
    shorter = dataclasses.replace(truth, lag_s=truth.lag_s - 600.0)
    assert f.measured_error_mps(sc, shorter, model) < 0.03
    # a tide alone never differs by more than its range: the scenario says how far it gets
    with pytest.raises(ConfigError, match="lagged truth reaches at most"):
        f.truth_field(sc.with_model_error(0.5), model)

"""A real ROMS file as the truth and its smoothed, biased copy as the model (``kind = "smoothed"``,
the ``txla`` scenario): the error is measured between two different fields, not injected."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pipeline.errors import ConfigError
from pipeline.ocean.open import open_reader
from pipeline.sim import fields, load_scenario, twin
from pipeline.sim.realfield import M2_H, resolve

POINTS = (np.array([27.90, 27.95, 28.00, 27.97]), np.array([-92.75, -92.69, -92.60, -92.55]), np.array([0.0, 20.0, 50.0, 5.0]))


@pytest.fixture(scope="module")
def txla(shared_data):
    return load_scenario("txla")


def test_truth_is_the_real_file_extended_on_an_m2_cycle(txla):
    sc = txla.with_model_error(0.05)
    truth = fields.truth_field(sc, fields.model_field(sc))
    # read independently through the plain ROMS reader, whole grid: phase 0 is the first
    # snapshot, half a cycle the last, a quarter their mean
    real = open_reader(str(resolve("roms/txla_full_grid.nc")))
    t_first, t_last = real.times[0], real.times[-1]
    for frac, want in ((0.0, real.sample(t_first, *POINTS)), (0.5, real.sample(t_last, *POINTS))):
        got = truth.sample(truth.epoch + np.timedelta64(int(frac * M2_H * 3600), "s"), *POINTS)
        np.testing.assert_allclose(got.u_east_mps, want.u_east_mps, atol=2e-3)
        np.testing.assert_allclose(got.v_north_mps, want.v_north_mps, atol=2e-3)
    assert np.isfinite(want.u_east_mps).all() and np.abs(want.u_east_mps).max() > 0.02


def test_model_is_a_smoothed_biased_copy_with_a_measured_error(txla):
    errors = {}
    for level in (0.0, 0.05, 0.1):
        sc = txla.with_model_error(level)
        model = fields.model_field(sc)
        truth = fields.truth_field(sc, model)
        errors[level] = fields.measured_error_mps(sc, truth, model)
        if level == 0:
            assert truth is model
            continue
        a, b = truth.sample(truth.epoch, *POINTS), model.sample(truth.epoch, *POINTS)
        assert not np.allclose(a.u_east_mps, b.u_east_mps, atol=1e-3)  # different fields
        assert model.smooth_km == 3.0 and model.bias_mps > 0
        # without its bias the model is the low-pass: closer to the truth than the biased copy
        lowpass = fields.measured_error_mps(sc, truth, dataclasses.replace(model, bias_mps=0.0))
        assert 0.005 < lowpass < errors[level]
    assert errors[0.0] == 0.0 and errors[0.05] == pytest.approx(0.05, rel=1e-6) and errors[0.1] == pytest.approx(0.1, rel=1e-6)
    with pytest.raises(ConfigError, match="cannot be reached"):
        fields.model_field(txla.with_model_error(0.01))


def test_smoothed_needs_a_roms_field(make_scenario):
    with pytest.raises(ConfigError, match="smoothed"):
        make_scenario(model_error={"rms_mps": 0.05, "kind": "smoothed"})


def test_twin_on_the_real_field_reports_the_measured_error(txla, tmp_path):
    res = twin(txla, [0.0, 0.05], tmp_path, seed=3, methods=("glider", "ocean"))
    s = res.summary.set_index(["model_error_mps", "aim_method"])
    assert s.loc[(0.0, "ocean"), "measured_error_mps"] == 0.0
    assert s.loc[(0.05, "ocean"), "measured_error_mps"] == pytest.approx(0.05, rel=1e-6)
    assert (s.n_segments == 12).all() and np.isfinite(s.median_m).all()
    # the biased model costs the ocean-aiming glider, not the on-board one's own estimate
    assert s.loc[(0.05, "ocean"), "median_m"] > s.loc[(0.0, "ocean"), "median_m"]
    assert "| 0.050 | 0.050 | ocean |" in (tmp_path / "txla" / "twin" / "summary.md").read_text()


def test_the_model_hindcast_has_the_files_own_bottom(txla):
    import xarray as xr

    model = fields.model_field(txla)
    with xr.open_dataset(resolve("roms/txla_full_grid.nc")) as ds:
        lat, lon, h = ds.lat_rho.values, ds.lon_rho.values, ds.h.values
    inside = np.flatnonzero(((lat > 27.9) & (lat < 28.0) & (lon > -92.7) & (lon < -92.6)).ravel())[::7][:5]
    got = model.bathymetry_m(lat.ravel()[inside], lon.ravel()[inside])
    np.testing.assert_allclose(got, h.ravel()[inside], rtol=1e-6)
    assert np.isnan(model.bathymetry_m(np.array([30.0]), np.array([-92.6]))).all()  # outside the cut box

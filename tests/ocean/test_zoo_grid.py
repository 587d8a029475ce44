"""A field fixed on a model grid (``AnalyticField.on_grid``, the generator's fast path) gives its
``velocity`` (the slow path) to rounding, and a ROMS file written through it holds the values the
slow path writes (issue 19, item 5: nothing gets faster by doing less).

The fast path sums a sum of eddies' terms at the surface and multiplies their depth decay once;
its numbers differ from ``velocity``'s in the last bits only. The file's currents are quantised
(``velocity_digits``), so one quantum is the tolerance there; in practice they are equal bit for
bit (also all 54 subsets of the shared catalog, checked when this was written).
"""

from __future__ import annotations

import netCDF4
import numpy as np
import pytest

from pipeline.ocean import write_roms, zoo
from pipeline.ocean.base import AnalyticField

EPOCH = np.datetime64("2016-09-01T00:00", "ns")
RTOL, ATOL = 1e-12, 1e-15  # m/s
COAST = zoo.StraightCoast(33.0, -118.9, 33.9, -118.1)
FIELDS = {
    "uniform": zoo.UniformCurrent(u_east_mps=0.3, v_north_mps=-0.2, epoch=EPOCH),
    "sheared": zoo.ShearedCurrent(u_surface_mps=0.3, u_shear_per_s=-0.002, v_shear_per_s=0.001, epoch=EPOCH),
    "eddy": zoo.RotatingEddy(center_lat_deg=33.5, center_lon_deg=-118.5, radius_m=20_000, max_speed_mps=0.3,
                             decay_depth_m=150.0, drift_east_mps=0.02, epoch=EPOCH),
    "tidal": zoo.TidalEllipse(mean_u_mps=0.1, semi_major_mps=0.1, elevation_amplitude_m=1.0, epoch=EPOCH),
    "coastal": zoo.CoastalField(lat_range=(33.2, 33.8), lon_range=(-118.8, -118.2), coast=COAST, seed=3,
                                epoch=EPOCH),
    "coastal-no-coast": zoo.CoastalField(lat_range=(33.2, 33.8), lon_range=(-118.8, -118.2), coast=None, seed=1,
                                         mean_u_mps=0.05, epoch=EPOCH),
    "error": zoo.CorrelatedError(rms_mps=0.05, depth_scale_m=300.0, origin_lat_deg=33.5, origin_lon_deg=-118.5,
                                 epoch=EPOCH),
    # eddies of two decay depths, another epoch, and a nested sum
    "sum": zoo.SumField(epoch=EPOCH, fields=(
        zoo.RotatingEddy(center_lat_deg=33.4, center_lon_deg=-118.6, max_speed_mps=-0.2, decay_depth_m=80.0,
                         epoch=EPOCH - np.timedelta64(3, "D")),
        zoo.RotatingEddy(center_lat_deg=33.6, center_lon_deg=-118.4, drift_north_mps=0.05, epoch=EPOCH),
        zoo.SumField(epoch=EPOCH + np.timedelta64(1, "D"), fields=(
            zoo.CoastalField(coast=COAST, seed=5, epoch=EPOCH), zoo.UniformCurrent(v_north_mps=0.1, epoch=EPOCH))),
    )),
    "empty-sum": zoo.SumField(epoch=EPOCH),
}


def _grid():
    lat, lon = np.meshgrid(np.linspace(33.2, 33.8, 23), np.linspace(-118.8, -118.2, 19), indexing="ij")
    t_s = (np.arange(5) * 3600.0 + 7 * 86400.0)[:, None, None, None]
    rng = np.random.default_rng(2)
    depth = rng.uniform(0.0, 500.0, (5, 6, *lat.shape))
    return lat, lon, t_s, depth


@pytest.mark.parametrize("name", sorted(FIELDS))
def test_on_grid_equals_velocity(name):
    fld = FIELDS[name]
    lat, lon, t_s, depth = _grid()
    fast = fld.on_grid(lat, lon)(t_s, depth)
    slow = fld.velocity(t_s, lat, lon, depth)
    for f, s in zip(fast, slow):
        f, s = np.broadcast_to(f, depth.shape), np.broadcast_to(s, depth.shape)
        np.testing.assert_allclose(f, s, rtol=RTOL, atol=ATOL)


def _currents(path):
    with netCDF4.Dataset(path) as nc:
        return {k: np.asarray(nc[k][:]) for k in ("u", "v", "zeta")}


@pytest.mark.parametrize("name", ["coastal", "sum"])
def test_generated_file_equals_slow_path(name, tmp_path, monkeypatch):
    kw = dict(lat_range=(33.3, 33.7), lon_range=(-118.7, -118.3), resolution_m=3000.0, n_levels=8, coast=COAST,
              times=EPOCH + np.arange(30) * np.timedelta64(1, "h"))
    fast = _currents(write_roms(tmp_path / "fast.nc", FIELDS[name], **kw))
    with monkeypatch.context() as m:
        for cls in (zoo.RotatingEddy, zoo.SumField):
            m.setattr(cls, "on_grid", AnalyticField.on_grid)
        slow = _currents(write_roms(tmp_path / "slow.nc", FIELDS[name], **kw))
    quantum = 2.0 ** -np.ceil(np.log2(10.0**4))  # netCDF4's least_significant_digit=4
    for k in fast:
        assert np.isfinite(fast[k]).all() and np.abs(fast[k]).max() > 0, k
        np.testing.assert_allclose(fast[k], slow[k], rtol=0, atol=quantum, err_msg=k)

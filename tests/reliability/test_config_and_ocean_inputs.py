"""Hostile descriptors, parameters and ocean files: each is refused at load with an error naming
the file and the problem (no traceback), or read correctly (units converted, closed form)."""

from __future__ import annotations

import shutil
from pathlib import Path

import netCDF4
import numpy as np
import pytest

from pipeline.config import OceanSourceSpec
from pipeline.errors import ConfigError
from pipeline.ocean import open_reader
from pipeline.ocean.open import check_expanded as _check_expanded
from pipeline.run.catalog import load_descriptor
from tests.conftest import ROMS

WCOFS = ROMS / "wcofs_subset.nc"


def _desc(folder: Path, text: str, name: str = "d.toml") -> Path:
    (folder / "archive").mkdir(exist_ok=True)
    p = folder / name
    p.write_text(text)
    return p


def test_two_seeds_of_one_scenario_never_share_a_generated_archive(tmp_path):
    a = load_descriptor(_desc(tmp_path, 'name = "a"\noutput = "out"\n[simulate]\nscenario = "demo"\nseed = 1\n', "a.toml"))
    b = load_descriptor(_desc(tmp_path, 'name = "b"\noutput = "out"\n[simulate]\nscenario = "demo"\nseed = 2\n', "b.toml"))
    assert a.archive != b.archive and a.ocean.path != b.ocean.path
    assert "seed-1" in str(a.archive[0]) and "seed-2" in str(b.archive[0])
    moved = a.with_output(tmp_path / "elsewhere")
    assert moved.archive[0] == tmp_path / "elsewhere" / "_generated" / "seed-1" / "demo" / "archive"


@pytest.mark.parametrize("text, words", [
    ('name = "x"\narchive = "archive"\noutput = "archive"\n[ocean]\nlocation = "synthetic"\n', "overlaps the input"),
    ('name = "x"\narchive = "archive"\n[ocean]\nlocation = "synthetic"\n[replay]\ntime_step_s = 1e-300\n',
     "replay.time_step_s must be in"),
    ('name = "x"\narchive = "archive"\n[ocean]\nlocation = "synthetic"\n[replay]\nspeed_mps = 1e300\n',
     "replay.speed_mps must be"),
    ('name = "x"\narchive = "archive"\n[ocean]\nlocation = "synthetic"\n[ukf]\nattitude_rate_hz = 1e9\n',
     "ukf.attitude_rate_hz must be in"),
    ('name = "x"\narchive = "archive"\n[ocean]\nlocation = "synthetic"\n[replay]\nmax_iterations = 10000000\n',
     "replay.max_iterations must be in"),
    ('name = "x"\narchive = "archive"\n[ocean]\nlocation = "synthetic"\n[ocean.synthetic]\nfeild = "uniform"\n',
     "key 'ocean.synthetic.feild': unknown key"),
    ('name = "x"\narchive = "archive"\n[ocean]\nlocation = "synthetic"\nmargin_deg = 1e9\n', "ocean.margin_deg must be"),
])
def test_bad_descriptor_is_refused_naming_file_and_key(tmp_path, text, words):
    p = _desc(tmp_path, text)
    with pytest.raises(ConfigError) as err:
        load_descriptor(p)
    assert str(p) in str(err.value) and words in str(err.value), str(err.value)


def test_template_escaping_its_folder_after_expansion_is_refused(tmp_path):
    spec = OceanSourceSpec(name="t", location="template", path=str(tmp_path / "m" / "{time:%Y}/../../../etc/x.nc"))
    with pytest.raises(ConfigError, match="outside its folder"):
        _check_expanded(spec, [spec.path.format(time=np.datetime64("2009-01-01").astype(object))])
    _check_expanded(spec.__class__(name="t", location="template", path=str(tmp_path / "m" / "{time:%Y}.nc")),
                    [str(tmp_path / "m" / "2009.nc")])


def _wcofs(tmp_path: Path, attrs: dict | None = None) -> Path:
    p = tmp_path / "w.nc"
    shutil.copyfile(WCOFS, p)
    with netCDF4.Dataset(p, "a") as nc:
        for (var, key), value in (attrs or {}).items():
            if value is None:
                nc[var].delncattr(key)
            else:
                nc[var].setncattr(key, value)
    return p


def _surface_current(path: Path) -> tuple[np.ndarray, np.ndarray]:
    r = open_reader(path)
    with netCDF4.Dataset(WCOFS) as nc:
        lat, lon = nc["lat_rho"][:].filled(np.nan), nc["lon_rho"][:].filled(np.nan)
    j, i = np.array(lat.shape) // 2
    s = r.sample(r.times[0], lat[j, i], lon[j, i], 0.0)
    assert s.ok.all()
    return s.u_east_mps, s.v_north_mps


@pytest.mark.parametrize("units, factor", [("cm s-1", 0.01), ("centimeter second-1", 0.01), ("knots", 1852 / 3600),
                                           ("m/s", 1.0)])
def test_current_units_are_converted_to_mps(tmp_path, units, factor):
    """The same numbers labelled in other units: the reader's currents scale by the unit's
    factor to m/s (closed form), for u and v."""
    ref_u, ref_v = _surface_current(WCOFS)
    u, v = _surface_current(_wcofs(tmp_path, {("u_sur", "units"): units, ("v_sur", "units"): units}))
    np.testing.assert_allclose(u, ref_u * factor, rtol=1e-6)
    np.testing.assert_allclose(v, ref_v * factor, rtol=1e-6)


@pytest.mark.parametrize("attrs, words", [
    ({("u_sur", "units"): "furlongs per fortnight"}, "not a speed this reader knows"),
    ({("ocean_time", "units"): "furlongs since 2016-01-01"}, "counts in 'furlongs'"),
    ({("ocean_time", "units"): "seconds since 2016-13-45"}, "does not decode"),
    ({("ocean_time", "units"): "days since 2016-01-01"}, "does not decode"),  # 277520400 days
])
def test_unknown_units_are_refused_naming_the_file(tmp_path, attrs, words):
    p = _wcofs(tmp_path, attrs)
    with pytest.raises(ConfigError) as err:
        open_reader(p)
    assert words in str(err.value) and "w.nc" in str(err.value), str(err.value)


def test_times_of_1e12_s_are_refused(tmp_path):
    p = _wcofs(tmp_path)
    with netCDF4.Dataset(p, "a") as nc:
        nc["ocean_time"][:] = 1e12 + np.arange(nc["ocean_time"].size) * 3600.0
    with pytest.raises(ConfigError, match=r"w\.nc.*ocean_time.*(does not decode|outside 1900\.\.2200)"):
        open_reader(p)
    with netCDF4.Dataset(p, "a") as nc:  # representable, but not a model time: year 2300
        nc["ocean_time"][:] = 1e10 + np.arange(nc["ocean_time"].size) * 3600.0
    with pytest.raises(ConfigError, match=r"outside 1900\.\.2200"):
        open_reader(p)


def test_missing_current_units_are_an_assumption_said_in_the_reader(tmp_path):
    r = open_reader(_wcofs(tmp_path, {("u_sur", "units"): None}))
    assert "u_sur_units" in r.attrs["assumed"]


def test_a_corrupt_table_is_named_with_what_to_delete(tmp_path):
    from pipeline.errors import CorruptFileError
    from pipeline.io import read_table

    p = tmp_path / "segments.parquet"
    p.write_bytes(b"PAR1" + bytes(range(256)) * 4)
    with pytest.raises(CorruptFileError, match=r"segments\.parquet: not a readable Parquet table.*delete it"):
        read_table(p)

"""OG1 1.0 / IOOS DAC NetCDF export: the community checker (cc-plugin-og ``og:1.0``, ``cf:1.8``,
offline) accepts the files of the demo and of real deployments, and their contents agree with
independent sources (the raw binaries through dbdreader's own conversion, the IOOS Glider DAC
files GUTILS wrote for ramses-20170905T1728)."""

from __future__ import annotations

from pathlib import Path

import netCDF4
import numpy as np
import pandas as pd
import pytest

from pipeline.export.compliance import check
from pipeline.run import run
from pipeline.run.catalog import ROOT


def _run(descriptor: Path, out: Path) -> Path:
    summary = run([descriptor], out=out, scheduler="sync")
    assert summary.ok, summary.render()
    (dep,) = summary.deployments
    return out / dep.name


@pytest.fixture(scope="module")
def demo(tmp_path_factory) -> Path:
    return _run(ROOT / "catalog" / "deployments" / "demo.toml", tmp_path_factory.mktemp("og1"))


@pytest.fixture(scope="module")
def modena(tmp_path_factory, shared_data) -> Path:
    return _run(ROOT / "catalog" / "shared" / "modena-20150625T0000.toml", tmp_path_factory.mktemp("og1"))


def _assert_checker_passes(dep_dir: Path) -> list[Path]:
    og1 = sorted((dep_dir / "netcdf").glob("*_R.nc"))
    dac = sorted((dep_dir / "netcdf").glob("*_depth_averaged_current.nc"))
    assert og1 and len(og1) == len(dac)
    for f in og1:
        assert check(f) == {"og:1.0": [], "cf:1.8": []}, f.name
        assert (f.parent / f"{f.stem}.og-1.0.json").is_file() and (f.parent / f"{f.stem}.cf-1.8.txt").is_file()
    for f in dac:
        assert check(f, suites=("cf:1.8",)) == {"cf:1.8": []}, f.name
    return og1


@pytest.mark.slow
def test_demo_og1_passes_the_checker_and_holds_every_segment(demo):
    files = _assert_checker_passes(demo)
    assert sorted(f.name.split("_")[0] for f in files) == ["heha", "rusalka"]  # one per glider
    segments = len(pd.read_parquet(demo / "replay"))
    n_seg = n_gps = 0
    surf = pd.read_parquet(demo / "surfacings.parquet")
    for f in files:
        with netCDF4.Dataset(f) as ds:
            n_seg += len(ds.dimensions["N_SEGMENTS"])
            n_gps += int(np.ma.count(ds["LATITUDE_GPS"][:]))
            assert ds.getncattr("ocean_synthetic") == "true" and "SYNTHETIC" in ds.getncattr("comment")
            assert ds["TRAJECTORY"][0] == ds.getncattr("id").removesuffix("_R")
    assert n_seg == segments == 138
    # every good fix (first and last of each surfacing; one record when they are the same fix)
    same = (surf["time_utc"] == surf["last_fix_time_utc"]) & (surf["gps_lat_deg"] == surf["last_fix_lat_deg"])
    assert n_gps == 2 * len(surf) - int(same.sum())


@pytest.mark.slow
def test_modena_og1_passes_the_checker_and_matches_dbdreader(modena, shared_data):
    import dbdreader

    (f,) = _assert_checker_passes(modena)
    with netCDF4.Dataset(f) as ds:
        t = ds["TIME"][:].filled(np.nan)
        heading = ds["HEADING"][:].filled(np.nan)
        depth = ds["DEPTH"][:].filled(np.nan)
        lat = ds["LATITUDE"][:].filled(np.nan)
        assert len(ds.dimensions["N_SEGMENTS"]) == 49
    # an independent read of one binary: dbdreader's own decimal conversion, its own time base
    path = sorted((shared_data / "slocum/secoora_gutils/modena-20150625T0000/delayed/binary").glob("*.dbd"))[10]
    dbd = dbdreader.DBD(str(path), cacheDir=str(shared_data / "slocum/secoora_gutils/cac"))
    th, hd = dbd.get("m_heading")
    tl, la = dbd.get("m_lat")  # decimalLatLon=True (default): dbdreader converts DDMM itself
    td, dp = dbd.get("m_depth")
    dbd.close()
    for tt, vv, ours, tol in ((th, np.degrees(hd) % 360, heading, 1e-6), (tl, la, lat, 1e-9), (td, dp, depth, 1e-9)):
        j = np.searchsorted(t, tt - 1e-5)  # float64 seconds near 1.4e9 resolve 2.4e-7 s
        assert (j < len(t)).all() and np.allclose(t[j], tt, atol=1e-6, rtol=0)
        assert np.allclose(ours[j], vv, atol=tol, rtol=0, equal_nan=False)


@pytest.mark.slow
def test_dac_current_agrees_with_the_gutils_glider_dac_files(shared_data, tmp_path):
    """GUTILS' IOOS DAC profiles of ramses-20170905T1728 hold u, v at the time the glider
    published them (time_uv, since 1990): where that is one of our surfacings, ours are equal."""
    dep = _run(ROOT / "catalog" / "shared" / "ramses-20170905T1728.toml", tmp_path)
    (f,) = (dep / "netcdf").glob("*_depth_averaged_current.nc")
    assert check(f, suites=("cf:1.8",)) == {"cf:1.8": []}
    surf = pd.read_parquet(dep / "surfacings.parquet")
    t_surf = (surf["time_utc"] - pd.Timestamp("1970-01-01", tz="UTC")).dt.total_seconds().to_numpy()
    with netCDF4.Dataset(f) as ds:
        ours = np.c_[ds["u"][:], ds["v"][:]]
    matched = 0
    for p in sorted((shared_data / "slocum/secoora_gutils/merge/large").glob("*.nc")):
        with netCDF4.Dataset(p) as ds:
            if not np.ma.count(ds["u"][:]):
                continue
            t = float(netCDF4.date2num(netCDF4.num2date(ds["time_uv"][:], ds["time_uv"].units),
                                       "seconds since 1970-01-01T00:00:00Z"))
            uv = np.array([float(ds["u"][:]), float(ds["v"][:])])
        k = np.flatnonzero(np.abs(t_surf - t) < 1.0)
        if len(k):
            assert np.isclose(np.abs(ours - uv).sum(axis=1), 0, atol=1e-6).any(), p.name
            matched += 1
    assert matched >= 1

"""fetch(): per-mission subsets from a file, over HTTP byte ranges from a real local server, and
synthetic; the cache (a re-run reads nothing); per-segment coverage; a server that goes away."""

from __future__ import annotations

import functools
import shutil

import numpy as np
import pandas as pd
import pytest
import xarray as xr

from pipeline import io
from pipeline.config import OceanSourceSpec, ReplayParams
from pipeline.errors import FetchError, NotCoveredError, OutsideTemporalCoverageError
from pipeline.ocean import fetch, open_fetched, open_reader
from pipeline.ocean import remote as ocean_remote
from pipeline.ocean.plan import MAX_PAD_M
from pipeline.ocean.base import OK
from pipeline.schema import SEGMENTS
from tests.conftest import ROMS
from tests.ocean.range_server import RangeServer

TXLA = ROMS / "txla_subset_61x61.nc"
T0 = pd.Timestamp("2009-11-19T12:30", tz="UTC")


def _segments(mission: str, rows: list[tuple]) -> pd.DataFrame:
    """rows: (start_time, hours, (lat0, lon0), (lat1, lon1))."""
    recs = []
    for k, (t, hours, (la0, lo0), (la1, lo1)) in enumerate(rows):
        recs.append({
            "deployment": "dep", "glider": "g", "mission": mission, "segment_id": k, "start_surfacing_id": k,
            "end_surfacing_id": k + 1, "start_time_utc": t, "end_time_utc": t + pd.Timedelta(hours=hours),
            "start_lat_deg": la0, "start_lon_deg": lo0, "wpt_lat_deg": la1, "wpt_lon_deg": lo1,
            "end_lat_deg": la1, "end_lon_deg": lo1, "water_vx_mps": np.nan, "water_vy_mps": np.nan,
            "max_depth_m": 60.0, "pitch_dive_deg": np.nan, "pitch_climb_deg": np.nan, "heading_deg": np.nan,
            "speed_mps": np.nan, "duration_s": hours * 3600.0, "range_wpt_m": np.nan})
    df = pd.DataFrame(recs, columns=SEGMENTS.names)
    for c in ("start_time_utc", "end_time_utc"):
        df[c] = df[c].astype("datetime64[ns, UTC]")
    return df


@pytest.fixture(scope="module")
def water():
    """Two water points well inside the TXLA subset, ~3 km apart."""
    r = open_reader(TXLA)
    j, i = 20, 30
    assert r.water[j - 3:j + 4, i - 3:i + 4].all()
    return (r.grid.lat[j, i], r.grid.lon[j, i]), (r.grid.lat[j + 1, i + 2], r.grid.lon[j + 1, i + 2])


@pytest.fixture()
def deployment(tmp_path, water):
    a, b = water
    dep = tmp_path / "dep"
    rows = [(T0, 1.5, a, b), (T0 + pd.Timedelta(hours=1.5), 1.0, b, a),
            (T0 + pd.Timedelta(days=2), 1.0, a, b),            # after the file's last snapshot
            (T0, 1.0, (10.0, -60.0), (10.01, -60.0))]          # far outside the grid
    io.write_table(_segments("g-2009-323-0-0", rows), dep / "segments" / "g-2009-323-0-0.parquet",
                   SEGMENTS.schema)
    return dep


def _track(water, n=500):
    (la0, lo0), (la1, lo1) = water
    f = np.linspace(0, 1, n)
    times = np.datetime64("2009-11-19T12:30", "ns") + (f * 2.5 * 3600e9).astype("timedelta64[ns]")
    return times, la0 + f * (la1 - la0), lo0 + f * (lo1 - lo0), 5 + 50 * f


def test_fetch_from_file_caches_subset_and_records_coverage(deployment, tmp_path, water):
    spec = OceanSourceSpec(name="txla", location="file", path=str(TXLA))
    params = ReplayParams(max_dive_s=3 * 3600.0)  # flights of up to 3 h: a box padded by ~7.6 km
    res = fetch(deployment, spec, tmp_path / "cache", params=params)
    mission = "g-2009-323-0-0"
    assert len(res.fetched) == 1 and not res.reused
    rec = io.read_json(res.records[mission])
    assert rec["sha256"] and rec["time_coverage"] == ["2009-11-19T12:00:00.000000000", "2009-11-19T16:00:00.000000000"]
    errors = [s["error"] for s in rec["segments"]]
    assert errors == ["", "", "OutsideTemporalCoverageError", "OutsideSpatialCoverageError"]
    assert [s["segment_id"] for s in res.not_covered[mission]] == [2, 3]
    with xr.open_dataset(res.fetched[0]) as sub:
        assert sub.sizes["eta_rho"] < 61 and sub.sizes["xi_u"] == sub.sizes["xi_rho"] - 1
        assert "temp" not in sub
    # the subset samples exactly like the full file along the segments
    pts = _track(water)
    got, want = open_fetched(deployment, mission).sample(*pts), open_reader(TXLA).sample(*pts)
    assert np.all(got.reason == OK)
    np.testing.assert_allclose(got.u_east_mps, want.u_east_mps, atol=1e-6)
    np.testing.assert_allclose(got.v_north_mps, want.v_north_mps, atol=1e-6)
    assert rec["window"]["pad_deg"] > 0 and "max_dive_s = 10800 s" in rec["window"]["why"]
    again = fetch(deployment, spec, tmp_path / "cache", params=params)
    assert not again.fetched and again.reused == res.fetched


def test_fetch_over_http_byte_ranges_matches_file_and_survives_a_server_stop(deployment, tmp_path, monkeypatch):
    monkeypatch.setattr(ocean_remote, "RETRY_DELAY_S", 0.01)
    # xarray retries each failed remote read itself (6 times, 0.5 s doubling: ~30 s); keep them quick here
    import xarray.backends.netCDF4_ as xr_nc4

    quick = functools.partial(xr_nc4.robust_getitem, max_retries=1, initial_delay=1)
    monkeypatch.setattr(xr_nc4, "robust_getitem", quick)
    served = tmp_path / "served"
    served.mkdir()
    shutil.copy(TXLA, served / TXLA.name)
    local = fetch(deployment, OceanSourceSpec(name="txla", location="file", path=str(TXLA)), tmp_path / "c1")
    with RangeServer(served) as srv:  # a complete fetch over HTTP: how many requests it takes
        port = srv.port
        spec = OceanSourceSpec(name="txla", location="opendap", path=srv.url(TXLA.name))
        fetch(deployment, spec, tmp_path / "c0")
        sizes = [int(b) - int(a) for a, b in (r[6:].split("-") for r in srv.httpd.log if r.startswith("bytes="))]
        biggest = 1 + int(np.argmax(sizes))  # the read of the currents' data (the largest range)
    shutil.rmtree(deployment / "ocean")  # forget that fetch
    # one failed request (a transient 503) while reading the currents: retried, the data equal the file's
    with RangeServer(served, port=port, fail_requests=[biggest]):
        glitch = fetch(deployment, spec, tmp_path / "c1b")
    with xr.open_dataset(glitch.fetched[0]) as a, xr.open_dataset(local.fetched[0]) as b:
        np.testing.assert_array_equal(a.u.values, b.u.values)
    shutil.rmtree(deployment / "ocean")
    with RangeServer(served, port=port, stop_after=biggest - 1):  # goes away while reading the currents
        with pytest.raises(FetchError, match="failed after 4 attempts"):
            fetch(deployment, spec, tmp_path / "c2")
    assert not list((tmp_path / "c2").glob("*.nc")) and not (deployment / "ocean").exists()  # nothing half-written
    with RangeServer(served, port=port):  # back: the next run completes
        res = fetch(deployment, spec, tmp_path / "c2")
    assert len(res.fetched) == 1
    with xr.open_dataset(res.fetched[0]) as a, xr.open_dataset(local.fetched[0]) as b:
        for name in ("u", "v", "zeta", "lat_rho", "mask_u"):
            np.testing.assert_array_equal(a[name].values, b[name].values)
    rec = io.read_json(res.records["g-2009-323-0-0"])
    assert rec["paths"] == [spec.path]


def test_synthetic_source_generates_a_labelled_roms_file(deployment, tmp_path, water):
    spec = OceanSourceSpec(name="synth", location="synthetic",
                           synthetic={"field": "uniform", "params": {"u_east_mps": 0.2, "v_north_mps": -0.1},
                                      "resolution_m": 1500, "n_levels": 5})
    dep = tmp_path / "dep2"
    a, b = water
    io.write_table(_segments("m1", [(T0, 2.0, a, b), (T0 + pd.Timedelta(days=3), 3.0, b, a)]),
                   dep / "segments" / "m1.parquet", SEGMENTS.schema)
    res = fetch(dep, spec, tmp_path / "cache")
    rec = io.read_json(res.records["m1"])
    assert rec["synthetic"] is True and not res.not_covered
    r = open_fetched(dep, "m1")
    assert r.synthetic and r.name == "synth"
    t = np.datetime64("2009-11-22T13:00", "ns")
    s = r.sample(t, a[0], a[1], 20.0)
    assert s.reason == OK and s.u_east_mps == pytest.approx(0.2, abs=1e-4)
    assert not fetch(dep, spec, tmp_path / "cache").fetched


def test_a_bogus_far_waypoint_stays_out_of_the_synthetic_box(tmp_path, water):
    # Real data has goal waypoints at (0, 0), thousands of km from the glider (modena-2016-252-5).
    spec = OceanSourceSpec(name="synth", location="synthetic", synthetic={"field": "uniform", "resolution_m": 1500})
    dep = tmp_path / "dep4"
    a, b = water
    seg = _segments("m4", [(T0, 2.0, a, b), (T0 + pd.Timedelta(hours=2), 2.0, b, a)])
    seg.loc[1, ["wpt_lat_deg", "wpt_lon_deg"]] = 0.0
    io.write_table(seg, dep / "segments" / "m4.parquet", SEGMENTS.schema)
    res = fetch(dep, spec, tmp_path / "cache")
    assert not res.not_covered
    cov = open_fetched(dep, "m4").coverage()
    room = 1.0 + 2 * MAX_PAD_M / 111_000.0  # the segments, the margin, and room for the replayed flights
    assert cov.lat_max_deg - cov.lat_min_deg < room and cov.lon_max_deg - cov.lon_min_deg < room / np.cos(np.radians(29))


def test_mission_without_any_covered_segment(tmp_path):
    dep = tmp_path / "dep3"
    io.write_table(_segments("m2", [(pd.Timestamp("2020-01-01", tz="UTC"), 1.0, (28.9, -89.2), (28.91, -89.2))]),
                   dep / "segments" / "m2.parquet", SEGMENTS.schema)
    io.write_table(_segments("m3", []), dep / "segments" / "m3.parquet", SEGMENTS.schema)  # no dives
    res = fetch(dep, OceanSourceSpec(name="txla", location="file", path=str(TXLA)), tmp_path / "cache")
    assert res.not_covered["m2"][0]["error"] == "OutsideTemporalCoverageError"
    assert not res.fetched and set(res.records) == {"m2", "m3"}
    with pytest.raises(OutsideTemporalCoverageError, match="covers none"):
        open_fetched(dep, "m2")
    with pytest.raises(NotCoveredError, match="no segments"):
        open_fetched(dep, "m3")


def test_template_and_glob_sources_of_hourly_files(tmp_path):
    from pipeline.ocean import write_roms, zoo

    field = zoo.TidalEllipse(mean_u_mps=0.1, semi_major_mps=0.05, semi_minor_mps=0.0,
                             epoch=np.datetime64("2009-11-19", "ns"))
    hours = np.datetime64("2009-11-19T10", "ns") + np.arange(8) * np.timedelta64(1, "h")
    files = tmp_path / "model"
    for t in hours:
        stamp = pd.Timestamp(t).strftime("%Y%m%d%H")
        write_roms(files / f"scb_fcst_{stamp}.nc", field, lat_range=(28.8, 29.0), lon_range=(-89.3, -89.1),
                   times=[t, t + np.timedelta64(1, "h")], n_levels=4, resolution_m=2000, bathymetry=100.0)
        # each file repeats the next file's first snapshot (files join without a gap)
    dep = tmp_path / "dep"
    io.write_table(_segments("m", [(T0, 1.0, (28.9, -89.2), (28.92, -89.18))]), dep / "segments" / "m.parquet",
                   SEGMENTS.schema)
    tmpl = OceanSourceSpec(name="tmpl", location="template", path=str(files / "scb_fcst_{time:%Y%m%d%H}.nc"))
    one_hour = ReplayParams(max_dive_s=3600.0)  # flights no longer than the 1 h dive: the dive's own window
    res = fetch(dep, tmpl, tmp_path / "cache", params=one_hour)
    rec = io.read_json(res.records["m"])
    # 12:30-13:30: one snapshot before the start through one after the end (template step 1 h)
    assert rec["time_coverage"] == ["2009-11-19T12:00:00.000000000", "2009-11-19T14:00:00.000000000"]
    assert all("scb_fcst_2009111" in p for p in rec["paths"])
    reader = open_fetched(dep, "m")
    t = np.datetime64("2009-11-19T13:00", "ns")
    want = field.sample(t, 28.91, -89.19, 10.0)
    assert reader.sample(t, 28.91, -89.19, 10.0).u_east_mps == pytest.approx(want.u_east_mps, abs=1e-3)
    glob_spec = OceanSourceSpec(name="g", location="glob", path=str(files / "*.nc"))
    globbed = open_reader(glob_spec)
    assert globbed.times.size == 9 and globbed.synthetic  # repeated snapshots dropped
    assert np.all(np.diff(globbed.times) == np.timedelta64(1, "h"))
    # a glob's fetch opens only the files that hold 12:00 through 14:00
    rec = io.read_json(fetch(dep, glob_spec, tmp_path / "cache", params=one_hour).records["m"])
    assert [p[-13:-3] for p in rec["paths"]] == ["2009111911", "2009111912", "2009111913", "2009111914"]
    assert rec["time_coverage"] == ["2009-11-19T12:00:00.000000000", "2009-11-19T14:00:00.000000000"]
    assert open_fetched(dep, "m").sample(t, 28.91, -89.19, 10.0).u_east_mps == pytest.approx(want.u_east_mps, abs=1e-3)


def test_files_read_whole_give_the_subset_of_lazy_files(tmp_path, monkeypatch):
    """A multi-file source's subset is the same whether its files are read into memory whole
    (``LOAD_WHOLE_BYTES``), lazily in their on-disk chunks, or some of each (issue 19, item 5)."""
    import xarray as xr

    import pipeline.ocean.open as ocean_open
    from pipeline.ocean import write_roms, zoo

    field = zoo.SumField(fields=(zoo.TidalEllipse(mean_u_mps=0.1, semi_major_mps=0.05, semi_minor_mps=0.02),
                                 zoo.RotatingEddy(center_lat_deg=28.9, center_lon_deg=-89.2, radius_m=5000.0)))
    days = np.datetime64("2009-11-19", "ns") + np.arange(4) * np.timedelta64(1, "D")
    for t in days:
        write_roms(tmp_path / "model" / f"his_{pd.Timestamp(t):%Y%m%d}.nc", field, lat_range=(28.8, 29.0),
                   lon_range=(-89.3, -89.1), times=t + np.arange(25) * np.timedelta64(1, "h"), n_levels=4,
                   resolution_m=2000, bathymetry=100.0)
    dep = tmp_path / "dep"
    io.write_table(_segments("m", [(pd.Timestamp("2009-11-20T06:00", tz="UTC"), 30.0, (28.9, -89.2), (28.92, -89.18))]),
                   dep / "segments" / "m.parquet", SEGMENTS.schema)
    spec = OceanSourceSpec(name="g", location="glob", path=str(tmp_path / "model" / "*.nc"))
    one_file = xr.open_dataset(next((tmp_path / "model").glob("*.nc"))).nbytes
    subsets = {}
    for name, budget in (("whole", ocean_open.LOAD_WHOLE_BYTES), ("lazy", 0), ("mixed", 1.5 * one_file)):
        monkeypatch.setattr(ocean_open, "LOAD_WHOLE_BYTES", budget)
        rec = io.read_json(fetch(dep, spec, tmp_path / f"cache-{name}").records["m"])
        assert len(rec["paths"]) >= 2
        subsets[name] = xr.load_dataset(rec["cache_file"])
    assert subsets["whole"].identical(subsets["lazy"]) and subsets["mixed"].identical(subsets["lazy"])


def test_source_descriptor_from_the_catalog():
    from pathlib import Path

    from pipeline.ocean.spec import spec_from_argument

    root = Path(__file__).resolve().parents[2]
    spec = spec_from_argument(str(root / "catalog" / "ocean" / "txla.toml"))
    assert spec.name == "txla" and spec.location == "file" and Path(spec.path).resolve() == (ROMS / "txla_full_grid.nc")
    assert spec_from_argument("http://h/x_{time:%Y%m%d%H}.nc").location == "template"
    assert spec_from_argument("http://h/x.nc#mode=bytes").location == "opendap"
    assert spec_from_argument(str(root / "catalog" / "ocean" / "synthetic-coastal.toml")).synthetic["field"] == "coastal"


#: replayed flights no longer than these tests' 2 h dives: the subsets cover the dives alone
DIVE_ONLY = ReplayParams(max_dive_s=7200.0)


def test_depth_level_product_subset_box_and_depths(tmp_path):
    lat, lon = np.linspace(33.0, 34.0, 21), np.linspace(240.0, 242.0, 41)  # 0-360 longitudes
    depths = np.array([0.0, 10.0, 25.0, 50.0, 100.0, 200.0])
    shape = (3, depths.size, lat.size, lon.size)
    u = np.broadcast_to(0.1 + 0.001 * depths[None, :, None, None], shape).copy()
    ds = xr.Dataset({"u": (("time", "depth", "lat", "lon"), u), "v": (("time", "depth", "lat", "lon"), -u)},
                    coords={"time": ("time", [0.0, 3.0, 6.0], {"units": "hours since 2009-11-19 12:00"}),
                            "depth": depths, "lat": lat, "lon": lon})
    path = tmp_path / "dl.nc"
    ds.to_netcdf(path)
    dep = tmp_path / "dep"
    seg = _segments("m", [(T0, 2.0, (33.5, -119.0), (33.52, -118.98))])
    seg["max_depth_m"] = 30.0
    io.write_table(seg, dep / "segments" / "m.parquet", SEGMENTS.schema)
    res = fetch(dep, OceanSourceSpec(name="dl", location="file", path=str(path), kind="depth_level",
                                     margin_deg=0.05), tmp_path / "cache", params=DIVE_ONLY)
    with xr.open_dataset(res.fetched[0]) as sub:
        assert list(sub.depth.values) == [0.0, 10.0, 25.0, 50.0]  # to the first level below the dive
        assert sub.sizes["time"] == 2 and 4 <= sub.sizes["lon"] <= 12 and 4 <= sub.sizes["lat"] <= 12
        assert sub.lon.min() < 241.0 < sub.lon.max()
    reader = open_fetched(dep, "m")
    s = reader.sample(np.datetime64("2009-11-19T13:00", "ns"), 33.51, -118.99, 20.0)
    assert s.reason == OK and s.u_east_mps == pytest.approx(0.12)
    # the source has levels below 50 m: the subset says outside_depth, not below_bottom
    assert reader.sample(np.datetime64("2009-11-19T13:00", "ns"), 33.51, -118.99, 150.0).reason_names() == "outside_depth"
    assert open_reader(path).sample(np.datetime64("2009-11-19T13:00", "ns"), 33.51, -118.99, 150.0).ok


def _deep_roms(tmp_path, bathymetry, vtransform):
    from pipeline.ocean import write_roms, zoo

    field = zoo.ShearedCurrent(u_surface_mps=0.2, v_surface_mps=-0.1, u_shear_per_s=-5e-4, v_shear_per_s=2e-4)
    hours = np.datetime64("2009-11-19T10", "ns") + np.arange(6) * np.timedelta64(1, "h")
    path = tmp_path / f"deep-{vtransform}.nc"
    write_roms(path, field, lat_range=(28.8, 29.0), lon_range=(-89.3, -89.1), times=hours, n_levels=20,
               resolution_m=2000, bathymetry=bathymetry, vtransform=vtransform)
    return path


@pytest.mark.parametrize("vtransform", [1, 2])
def test_roms_subset_keeps_levels_to_below_the_deepest_dive(tmp_path, vtransform):
    """Over 1000 m of water a 100 m dive needs the upper levels only: the subset keeps the levels
    down to one below the first level at or below 100 m in every column; it samples as the source
    above that and says ``outside_depth`` (never a clamped value) below it."""
    from pipeline.ocean.base import OUTSIDE_DEPTH
    from pipeline.ocean.vertical import z_levels

    path = _deep_roms(tmp_path, 1000.0, vtransform)
    dep = tmp_path / "dep"
    seg = _segments("m", [(T0, 1.0, (28.9, -89.2), (28.92, -89.18))])
    seg["max_depth_m"] = 100.0
    io.write_table(seg, dep / "segments" / "m.parquet", SEGMENTS.schema)
    res = fetch(dep, OceanSourceSpec(name="deep", location="file", path=str(path)), tmp_path / "cache")
    rec = io.read_json(res.records["m"])
    with xr.open_dataset(res.fetched[0]) as sub, xr.open_dataset(path) as full:
        cut = int(sub.attrs["glider_replay_levels_cut"])
        assert rec["levels_cut"] == cut and 0 < cut < 20 and sub.sizes["s_rho"] == 20 - cut
        assert sub.sizes["s_w"] == 21 - cut
        np.testing.assert_array_equal(sub.s_rho.values, full.s_rho.values[cut:])
        np.testing.assert_array_equal(sub.Cs_r.values, full.Cs_r.values[cut:])
        # independent check: the level just above the extra one is at or below 100 m everywhere,
        # and the level above it is not (so nothing more was kept than needed)
        h = sub.h.values
        zeta = sub.zeta.min("ocean_time").values
        z = z_levels(full.s_rho.values, full.Cs_r.values, h, zeta, float(full.hc), vtransform)
        depth_under_surface = zeta[..., None] - z
        assert np.all(depth_under_surface[..., cut + 1] >= 100.0)
        assert not np.all(depth_under_surface[..., cut + 2] >= 100.0)
    source, subset = open_reader(path), open_fetched(dep, "m")
    t = np.datetime64("2009-11-19T12:00", "ns")
    depths = np.linspace(0.0, 100.0, 21)
    a, b = source.sample(t, 28.91, -89.19, depths), subset.sample(t, 28.91, -89.19, depths)
    assert np.all(b.ok)
    np.testing.assert_allclose(b.u_east_mps, a.u_east_mps, atol=1e-6)
    np.testing.assert_allclose(b.v_north_mps, a.v_north_mps, atol=1e-6)
    deep = subset.sample(t, 28.91, -89.19, 600.0)
    assert deep.reason == OUTSIDE_DEPTH and np.isnan(deep.u_east_mps)
    assert source.sample(t, 28.91, -89.19, 600.0).ok


def test_roms_subset_keeps_every_level_where_needed(tmp_path):
    """A column shallower than the dive, or a segment whose dive depth is unknown: all levels."""
    shallow = _deep_roms(tmp_path, 60.0, 2)
    dep = tmp_path / "dep"
    seg = _segments("m", [(T0, 1.0, (28.9, -89.2), (28.92, -89.18))])
    seg["max_depth_m"] = 100.0
    io.write_table(seg, dep / "segments" / "m.parquet", SEGMENTS.schema)
    res = fetch(dep, OceanSourceSpec(name="shallow", location="file", path=str(shallow)), tmp_path / "cache")
    with xr.open_dataset(res.fetched[0]) as sub:
        assert sub.sizes["s_rho"] == 20 and "glider_replay_levels_cut" not in sub.attrs
    seg = _segments("m", [(T0, 1.0, (28.9, -89.2), (28.92, -89.18)), (T0, 1.0, (28.9, -89.2), (28.91, -89.19))])
    seg["max_depth_m"] = [100.0, np.nan]
    io.write_table(seg, dep / "segments" / "m.parquet", SEGMENTS.schema)
    res = fetch(dep, OceanSourceSpec(name="deep", location="file", path=str(_deep_roms(tmp_path, 1000.0, 1))),
                tmp_path / "cache")
    with xr.open_dataset(res.fetched[0]) as sub:
        assert sub.sizes["s_rho"] == 20


def test_txla_subset_over_the_slope_samples_as_the_source(tmp_path):
    """Real TXLA output: a 100 m dive over deep water leaves out the deep s-levels, and every
    sample of the dive's depths equals the full file's."""
    full = ROMS / "txla_full_grid.nc"
    source = open_reader(full)
    deep = source.water & (source.vertical.h_m > 900.0)
    deep[:5], deep[-5:], deep[:, :5], deep[:, -5:] = False, False, False, False
    j, i = np.argwhere(deep)[len(np.argwhere(deep)) // 2]
    lat, lon = source.grid.lat[j, i], source.grid.lon[j, i]
    t = pd.Timestamp(source.times[0], tz="UTC")
    dep = tmp_path / "dep"
    seg = _segments("m", [(t, 2.0, (lat, lon), (lat + 0.01, lon + 0.01))])
    seg["max_depth_m"] = 100.0
    io.write_table(seg, dep / "segments" / "m.parquet", SEGMENTS.schema)
    res = fetch(dep, OceanSourceSpec(name="txla", location="file", path=str(full), margin_deg=0.02), tmp_path / "cache",
                params=DIVE_ONLY)
    rec = io.read_json(res.records["m"])
    assert 10 <= rec["levels_cut"] <= 25
    subset = open_fetched(dep, "m")
    tt = source.times[0] + (source.times[1] - source.times[0]) // 3
    depths = np.linspace(0.0, 100.0, 11)
    la, lo = lat + 0.005 * np.linspace(-1, 1, 5)[:, None], lon + 0.005 * np.linspace(1, -1, 5)[:, None]
    a, b = source.sample(tt, la, lo, depths), subset.sample(tt, la, lo, depths)
    assert np.all(a.ok) and np.all(b.ok)
    np.testing.assert_allclose(b.u_east_mps, a.u_east_mps, atol=1e-6)
    np.testing.assert_allclose(b.v_north_mps, a.v_north_mps, atol=1e-6)
    assert subset.sample(tt, lat, lon, 400.0).reason_names() == "outside_depth"


def test_fetch_over_opendap_matches_file_and_survives_a_server_stop(deployment, tmp_path, monkeypatch):
    """A real OPeNDAP server (pydap, tests/ocean/dap_server.py) on 127.0.0.1: the subset fetched
    through DAP equals the one from the file; a server that goes away mid-fetch, or hangs, gives
    a FetchError after the retries and leaves nothing; the next run completes."""
    from tests.ocean.dap_server import DapServer

    monkeypatch.setattr(ocean_remote, "RETRY_DELAY_S", 0.01)
    import xarray.backends.netCDF4_ as xr_nc4

    monkeypatch.setattr(xr_nc4, "robust_getitem", functools.partial(xr_nc4.robust_getitem, max_retries=1,
                                                                    initial_delay=1))
    served = tmp_path / "served"
    served.mkdir()
    shutil.copy(TXLA, served / TXLA.name)
    local = fetch(deployment, OceanSourceSpec(name="txla", location="file", path=str(TXLA)), tmp_path / "c1")
    shutil.rmtree(deployment / "ocean")
    with DapServer(served) as srv:
        spec = OceanSourceSpec(name="txla", location="opendap", path=srv.url(TXLA.name))
        remote = fetch(deployment, spec, tmp_path / "c0")
        asked = srv.requests()
    # the subset travels as DAP hyperslabs (constraint expressions), not whole variables
    u_reads = [k for k, r in enumerate(asked) if r.startswith(f"/{TXLA.name}.dods?u[")]
    assert u_reads and all("][" in asked[k] and ":" in asked[k] for k in u_reads)
    with xr.open_dataset(remote.fetched[0]) as a, xr.open_dataset(local.fetched[0]) as b:
        assert set(a.variables) == set(b.variables)
        for name in a.variables:
            np.testing.assert_array_equal(a[name].values, b[name].values, err_msg=name)
            assert a[name].attrs.get("units") == b[name].attrs.get("units"), name
    shutil.rmtree(deployment / "ocean")
    with DapServer(served, stop_after=u_reads[0]) as srv:  # goes away when asked for the currents
        spec = OceanSourceSpec(name="txla", location="opendap", path=srv.url(TXLA.name))
        with pytest.raises(FetchError, match="failed after 4 attempts"):
            fetch(deployment, spec, tmp_path / "c2")
    assert not list((tmp_path / "c2").glob("*.nc")) and not (deployment / "ocean").exists()
    monkeypatch.setattr(ocean_remote, "REMOTE_TIMEOUT_S", 1)
    with DapServer(served) as srv:
        spec = OceanSourceSpec(name="txla", location="opendap", path=srv.url(TXLA.name))
        srv.pause()  # accepts connections, never answers
        with pytest.raises(FetchError, match="failed after 4 attempts"):
            fetch(deployment, spec, tmp_path / "c2")
        srv.resume()  # answers again (first the requests it held): the next run completes
        monkeypatch.setattr(ocean_remote, "REMOTE_TIMEOUT_S", 60)
        res = fetch(deployment, spec, tmp_path / "c2")
    with xr.open_dataset(res.fetched[0]) as a, xr.open_dataset(local.fetched[0]) as b:
        np.testing.assert_array_equal(a.u.values, b.u.values)
    assert io.read_json(res.records["g-2009-323-0-0"])["paths"] == [spec.path]


@pytest.mark.parametrize("name", ["txla_subset_61x61.nc", "wcofs_subset.nc"])
def test_opendap_reads_equal_the_file(tmp_path, name):
    """Every variable, its attributes and decoded times read through DAP equal the file's, and so
    do the currents sampled through a reader on the URL."""
    from tests.ocean.dap_server import DapServer

    served = tmp_path / "served"
    served.mkdir()
    shutil.copy(ROMS / name, served / name)
    with DapServer(served) as srv, xr.open_dataset(srv.url(name), engine="netcdf4") as remote, \
            xr.open_dataset(ROMS / name, engine="netcdf4") as local:
        assert set(remote.variables) == set(local.variables)
        for v in local.variables:
            np.testing.assert_array_equal(remote[v].values, local[v].values, err_msg=v)
            assert remote[v].attrs.keys() == local[v].attrs.keys(), v
            for key, value in local[v].attrs.items():
                assert np.array_equal(remote[v].attrs[key], value), (v, key)
        r, f = open_reader(srv.url(name)), open_reader(ROMS / name)
        lat, lon = f.grid.lat[5:-5:7, 5:-5:7].ravel(), f.grid.lon[5:-5:7, 5:-5:7].ravel()
        t = f.times[0] + (f.times[-1] - f.times[0]) // 2
        a, b = r.sample(t, lat, lon, 5.0), f.sample(t, lat, lon, 5.0)
        np.testing.assert_array_equal(a.reason, b.reason)
        np.testing.assert_array_equal(a.u_east_mps, b.u_east_mps)
        assert (b.reason == OK).sum() > 10


def test_assumed_parameters_reach_the_subset_and_the_record(deployment, tmp_path, caplog):
    """A source without Vtransform: the assumption (1) is logged, in the subset's attributes and
    in the fetch record."""
    import json

    src = tmp_path / "no_vtransform.nc"
    with xr.open_dataset(TXLA, decode_times=False) as ds:
        ds.drop_vars("Vtransform").to_netcdf(src)
    with caplog.at_level("WARNING"):
        res = fetch(deployment, OceanSourceSpec(name="txla", location="file", path=str(src)), tmp_path / "cache")
    assert "Vtransform missing, assumed 1" in caplog.text
    with xr.open_dataset(res.fetched[0]) as sub:
        assert json.loads(sub.attrs["glider_replay_assumed"]) == {"Vtransform": 1}
    assert io.read_json(res.records["g-2009-323-0-0"])["assumed"] == {"Vtransform": 1}

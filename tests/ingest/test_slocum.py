"""Slocum binaries on the real shared deployments: surfacing counts against an independent
reading of the data, the depth-averaged current against the IOOS Glider DAC profiles, caches."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pipeline.errors import MissingCacheError
from pipeline.ingest import SurfacingRules, ingest
from pipeline.ingest.build import label_surfacings
from pipeline.ingest.files import CacheDir, find_cache_dirs, mission_from_name
from tests.conftest import SLOCUM

GUTILS = SLOCUM / "gutils_mod" / "real"
MODENA = GUTILS / "binary" / "modena-20160909T1758"
RAMSES = GUTILS / "binary" / "ramses-20170905T1728"
DAC = SLOCUM / "secoora_gutils" / "merge" / "large"


@pytest.fixture(scope="module")
def modena(tmp_path_factory):
    out = tmp_path_factory.mktemp("modena")
    res = ingest([MODENA], "modena", out)
    return res, out / "modena"


def reference_count(files: list[Path], cache_dir: str) -> tuple[int, int]:
    """Surfacings and surfacings with a waypoint, counted straight from dbdreader's MultiDBD read
    with a plain loop over the GPS fixes (the rule of docs/ingest.md: a dive between two fixes
    is >= 3 m deep and >= 300 s long, or > 1800 s without depth data)."""
    import dbdreader

    m = dbdreader.MultiDBD(filenames=[str(f) for f in files], cacheDir=cache_dir)
    (tl, lat), (tn, lon), (td, d), (tw, w) = m.get("m_gps_lat", "m_gps_lon", "m_depth", "c_wpt_lat",
                                                    decimalLatLon=False, discardBadLatLon=False)
    lon_at = dict(zip(tn.tolist(), lon.tolist()))
    fixes = sorted({t for t, y in zip(tl.tolist(), lat.tolist())
                    if abs(y) < 9000 and t in lon_at and abs(lon_at[t]) < 18000})
    depth = sorted(zip(td.tolist(), d.tolist()))
    count, with_wpt, k = 0, 0, 0
    starts = []
    for i, t in enumerate(fixes):
        if i == 0:
            starts.append(t)
            continue
        deepest, n = -1.0, 0
        while k < len(depth) and depth[k][0] < t:
            if depth[k][0] >= fixes[i - 1]:
                deepest, n = max(deepest, depth[k][1]), n + 1
            k += 1
        gap = t - fixes[i - 1]
        if (n and deepest >= 3.0 and gap >= 300.0) or (n == 0 and gap > 1800.0):
            starts.append(t)
    count = len(starts)
    valid_w = sorted(t for t, y in zip(tw.tolist(), w.tolist()) if abs(y) < 9000)
    with_wpt = sum(1 for s in starts if valid_w and valid_w[0] <= s + 3600.0)
    m.close()
    return count, with_wpt


def test_modena_surfacing_count_matches_independent_read(modena):
    res, dep = modena
    surf = pd.read_parquet(dep / "surfacings.parquet")
    dirs = find_cache_dirs(sorted(MODENA.iterdir()))
    by_mission: dict[str, list[Path]] = {}
    for f in sorted(MODENA.glob("*.sbd")):
        by_mission.setdefault(mission_from_name(f), []).append(f)
    total = 0
    with CacheDir(dirs) as cache:
        for mission, files in by_mission.items():
            n, _ = reference_count(files, str(cache.path))
            assert (surf["mission"] == mission).sum() == n, mission
            total += n
    assert len(surf) == total
    assert 250 <= len(surf) <= 350  # "about 300 surfacings" (issue)
    assert surf["wpt_lat_deg"].notna().sum() >= 0.9 * len(surf)  # "a waypoint known at about 300"
    assert surf["time_utc"].is_monotonic_increasing
    assert res.n_rejected_files == 0 and not res.missing_caches


def test_unset_waypoint_zero_zero_is_no_waypoint(modena):
    # modena-2016-252-5 dives with c_wpt_lat = c_wpt_lon = 0 (no waypoint set), 9000 km away
    _, dep = modena
    surf = pd.read_parquet(dep / "surfacings.parquet")
    assert not ((surf["wpt_lat_deg"] == 0.0) & (surf["wpt_lon_deg"] == 0.0)).any()
    assert surf.loc[surf["mission"] == "modena-2016-252-5", "wpt_lat_deg"].isna().all()


def test_modena_segments_follow_surfacings(modena):
    _, dep = modena
    surf = pd.read_parquet(dep / "surfacings.parquet")
    seg = pd.read_parquet(dep / "segments.parquet")
    assert len(seg) == len(surf) - surf["mission"].nunique()
    for mission, g in seg.groupby("mission"):
        s = surf[surf["mission"] == mission].set_index("surfacing_id")
        assert (g["start_time_utc"].to_numpy() == s.loc[g["start_surfacing_id"], "last_fix_time_utc"].to_numpy()).all()
        assert (g["end_lat_deg"].to_numpy() == s.loc[g["end_surfacing_id"], "gps_lat_deg"].to_numpy()).all()
    assert (seg["duration_s"] > 0).all()
    assert (seg["max_depth_m"].dropna() >= 3.0).all()
    # per-mission partitions concatenate to the deployment table
    parts = pd.concat([pd.read_parquet(p) for p in sorted((dep / "segments").glob("*.parquet"))])
    assert len(parts) == len(seg)


def test_ramses_current_in_force_matches_ioos_dac(tmp_path):
    """The IOOS Glider DAC u/v of each profile is the m_water_vx/vy update GUTILS found at
    time_uv. Each must be in surfacings.parquet at the surfacing whose stay set it (the last one
    whose stay window, 120 s before its first fix on, holds time_uv): logged at that first fix,
    it is the 2 -> 3 estimate (first_fix_water_v*); logged later (after the post-fix update,
    often only under water in these decimated sbd files) it is the current in force (water_v*)."""
    import netCDF4

    ingest([RAMSES], "ramses", tmp_path)
    surf = pd.read_parquet(tmp_path / "ramses" / "surfacings.parquet")
    t_first = surf["time_utc"].astype("int64").to_numpy() / 1e9
    n = 0
    for f in sorted(DAC.glob("*.nc")):
        with netCDF4.Dataset(f) as ds:
            ds.set_auto_mask(False)
            t_uv, u, v = (float(ds[k][...]) for k in ("time_uv", "u", "v"))
            assert ds["time_uv"].units.startswith("seconds since 1990-01-01")
            t_uv = t_uv if abs(t_uv) < 1e20 and t_uv != ds["time_uv"]._FillValue else np.nan
        if not np.isfinite(t_uv):
            continue
        t = t_uv + pd.Timestamp("1990-01-01", tz="UTC").timestamp()
        k = int(np.flatnonzero(t_first - 120.0 <= t)[-1])
        row = surf.iloc[k]
        at_first_fix = abs(t - t_first[k]) < 1.0
        prefix = "first_fix_" if at_first_fix else ""
        assert abs(row[f"{prefix}water_vx_mps"] - u) < 1e-4 and abs(row[f"{prefix}water_vy_mps"] - v) < 1e-4, f.name
        if not at_first_fix:
            assert row["water_v_source"] in ("postfix", "logged_in_dive")
        n += 1
    assert n == 5  # the 5 DAC profiles that carry a depth-averaged current


def _link(src: Path, dst: Path, name: str | None = None) -> Path:
    dst.mkdir(parents=True, exist_ok=True)
    p = dst / (name or src.name)
    os.symlink(src, p)
    return p


def test_missing_cache_names_every_cache_and_the_rest_ingests(tmp_path):
    data = tmp_path / "data"
    needing = sorted(RAMSES.glob("*-247-[45]-*.sbd"))  # factored headers: need 9b491358.cac
    others = sorted((GUTILS / "binary" / "salacia-20170710T1942").glob("*.sbd"))[:6]
    for f in needing + others:
        _link(f, data)
    cac = tmp_path / "cac"
    for f in sorted((GUTILS / "cac").iterdir()):
        if f.stem.lower() != "9b491358":
            _link(f, cac)
    res = ingest([data], "part", tmp_path / "out", cache_dirs=[cac])
    err = res.missing_cache_error()
    assert isinstance(err, MissingCacheError)
    assert set(res.missing_caches) == {"9b491358.cac"}
    assert sorted(Path(p).name for p in res.missing_caches["9b491358.cac"]) == [f.name for f in needing]
    assert "9b491358.cac" in str(err) and all(f.name in str(err) for f in needing)
    rejects = pd.read_parquet(tmp_path / "out" / "part" / "rejects.parquet")
    files = rejects[rejects["kind"] == "file"]
    assert sorted(Path(p).name for p in files["source_file"]) == [f.name for f in needing]
    assert files["reason"].str.contains("9b491358.cac").all()
    surf = pd.read_parquet(tmp_path / "out" / "part" / "surfacings.parquet")
    assert len(surf) > 0 and set(surf["glider"]) == {"salacia"}


def test_cli_exit_status_on_missing_cache(tmp_path, capsys):
    from pipeline.cli import main

    data = tmp_path / "data"
    for f in sorted(RAMSES.glob("*-247-4-*.sbd")):
        _link(f, data)
    (tmp_path / "empty").mkdir()
    rc = main(["ingest", str(data), "--deployment", "d", "--out", str(tmp_path / "o"), "--cache-dir", str(tmp_path / "empty")])
    err = capsys.readouterr().err
    assert rc == 2 and "not found" in err and ".cac" in err
    assert (tmp_path / "o" / "d" / "rejects.parquet").exists()
    rc = main(["ingest", str(data), "--deployment", "d", "--out", str(tmp_path / "o"), "--cache-dir", str(GUTILS / "cac")])
    assert rc == 0


def test_two_gliders_in_one_folder_and_upper_case_names(tmp_path):
    data = tmp_path / "mixed"
    for f in sorted(RAMSES.glob("*-247-5-*.sbd")):
        _link(f, data, f.stem + ".SBD")
    salacia = GUTILS / "binary" / "salacia-20170710T1942"
    first = sorted(salacia.glob("*.sbd"))[:6]
    for f in first:
        _link(f, data)
    res = ingest([data], "mixed", tmp_path / "out", cache_dirs=[GUTILS / "cac"])
    surf = pd.read_parquet(tmp_path / "out" / "mixed" / "surfacings.parquet")
    assert set(surf["glider"]) == {"ramses", "salacia"}
    assert all(m.startswith(g) for m, g in zip(surf["mission"], surf["glider"]))
    assert res.n_rejected_files == 0


def test_stubs_and_garbage_are_file_rejects(tmp_path):
    osu = SLOCUM / "osu684_compressed" / "dbd_files"
    stubs = [osu / f"0133{n}.tcd" for n in ("0005", "0007", "0013", "0016")]  # 19-byte stubs and broken files
    assert sum(f.stat().st_size == 19 for f in stubs) == 2
    data = tmp_path / "d"
    data.mkdir()
    (data / "empty-2020-001-0-0.sbd").write_bytes(b"")
    (data / "junk-2020-001-0-1.dbd").write_bytes(b"dbd_label: DBD(dinkum_binary_data)file\nencoding_ver: 5\n\xff\xfe")
    res = ingest([*stubs, data], "bad", tmp_path / "out", cache_dirs=[osu / "cache"])
    rej = pd.read_parquet(tmp_path / "out" / "bad" / "rejects.parquet")
    files = rej[rej["kind"] == "file"]
    assert len(files) == 6 and res.n_files == 6 and res.n_rejected_files == 6
    assert files["reason"].str.len().gt(10).all()
    assert set(files.loc[files["source_file"].str.contains("empty"), "mission"]) == {"empty-2020-001-0"}
    assert set(files.loc[files["source_file"].str.endswith(".tcd"), "mission"]) == {"unassigned"}
    assert (tmp_path / "out" / "bad" / "rejects" / "unassigned.parquet").exists()


def test_one_pass_read_equals_dbdreader_multidbd():
    """Our per-file read (with the sensor-list cache parsed once) gives dbdreader's own values."""
    import dbdreader

    from pipeline.ingest.slocum import read_binaries

    files = sorted(RAMSES.glob("*.[st]bd"))
    with CacheDir(find_cache_dirs(files)) as cache:
        ours = read_binaries(files, cache)
        m = dbdreader.MultiDBD(filenames=[str(f) for f in files], cacheDir=str(cache.path))
        names = ("m_depth", "m_gps_lat", "c_wpt_lon", "m_water_vy", "m_pitch", "sci_water_pressure")
        ref = dict(zip(names, m.get(*names, decimalLatLon=False, discardBadLatLon=False)))
    for name, (t, v) in ref.items():
        o = np.argsort(t, kind="stable")
        got_t = np.concatenate([s[name][0] for s in ours.series.values() if name in s])
        got_v = np.concatenate([s[name][1] for s in ours.series.values() if name in s])
        g = np.argsort(got_t, kind="stable")
        np.testing.assert_array_equal(got_t[g], t[o])
        np.testing.assert_array_equal(got_v[g], v[o])


def test_a_dive_after_the_last_fix_does_not_split_the_last_surfacing():
    fix_t = np.array([0.0, 60.0, 4000.0, 4060.0])
    depth_t = np.array([30.0, 1000.0, 2000.0, 4030.0, 5000.0])
    depth_m = np.array([0.5, 40.0, 50.0, 0.3, 60.0])  # dive, surface (two fixes), dive again
    assert label_surfacings(fix_t, depth_t, depth_m, SurfacingRules()).tolist() == [0, 0, 1, 1]

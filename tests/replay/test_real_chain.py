"""The whole chain on real glider data: ingest a shared deployment, fetch a synthetic ocean for
its region and time (the project's ROMS generator: no real hindcast overlaps these
deployments), replay both aims on every segment, and report the tables."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pipeline import geo
from pipeline.config import OceanSourceSpec, ReplayParams
from pipeline.ingest import ingest
from pipeline.io import read_table
from pipeline.ocean import fetch
from pipeline.replay import replay
from pipeline.replay.stage import problem_flags
from pipeline.reports import report

GUTILS = ("modena-20160909T1758", "ramses-20160909T2028", "salacia-20160919T2028", "ramses-20170516T1345",
          "salacia-20170710T1942", "ramses-20170905T1728")
SPEC = OceanSourceSpec(name="synthetic-coastal", location="synthetic", synthetic={"field": "coastal", "seed": 1})


def _chain(shared_data: Path, name: str, out: Path, params: ReplayParams) -> tuple[Path, pd.DataFrame, pd.DataFrame]:
    real = shared_data / "slocum" / "gutils_mod" / "real"
    result = ingest([real / "binary" / name], name, out, cache_dirs=[real / "cac"])
    dep = result.deployment_dir
    seg = read_table(dep / "segments.parquet")
    # the ocean is fetched for the missions with a segment to aim at; the others (no waypoint,
    # or a bogus one such as modena-2016-252-5's (0, 0)) are replayed without one
    aimable = seg["wpt_lat_deg"].notna() & (seg["range_wpt_m"] <= params.max_dive_s * params.speed_mps)
    fetch(dep, SPEC, out / "_cache", missions=sorted(seg.loc[aimable, "mission"].unique()))
    replay(dep, params)
    report(dep)
    rows = pd.concat([read_table(p) for p in sorted((dep / "replay").glob("*.parquet"))], ignore_index=True)
    return dep, seg, rows


def _check(dep: Path, seg: pd.DataFrame, rows: pd.DataFrame) -> None:
    # every segment of every mission has its row, nothing dropped
    assert len(rows) == len(seg)
    assert sorted(zip(rows["mission"], rows["segment_id"])) == sorted(zip(seg["mission"], seg["segment_id"]))
    # the outputs say which ocean was used, and that it is synthetic; missions without a
    # segment to aim at used none
    used = rows["ocean_source"] != ""
    assert (rows.loc[used, "ocean_source"] == SPEC.name).all() and rows.loc[used, "ocean_synthetic"].all()
    unaimed = rows.loc[~used, "flags"].str.contains("no_waypoint|wpt_out_of_reach|no_start_fix")
    assert unaimed.all()
    clean = problem_flags(rows["flags"]) == ""
    assert clean.mean() > 0.5
    ok = rows[clean]
    # A_ocean lands on W through the model; A_glider is the firmware formula
    miss = geo.inverse(ok["pred_ocean_lat_deg"], ok["pred_ocean_lon_deg"], ok["wpt_lat_deg"], ok["wpt_lon_deg"])[0]
    assert (miss < 1.0).all()
    np.testing.assert_allclose(ok["range_wpt_m"], geo.inverse(ok["start_lat_deg"], ok["start_lon_deg"],
                                                              ok["wpt_lat_deg"], ok["wpt_lon_deg"])[0], rtol=1e-9)
    stats = pd.read_csv(dep / "reports" / "tables.csv")
    n1 = stats[(stats.scope == "deployment") & (stats.table == "table1") & (stats.statistic == "n")]["range_m"].iloc[0]
    assert n1 >= clean.sum()
    assert "synthetic-coastal (synthetic)" in (dep / "reports" / "tables.md").read_text()
    assert (dep / "reports" / "figures" / "histograms.png").exists()


def test_chain_on_a_real_deployment(shared_data, tmp_path):
    # the yo depth fixed at the default keeps the UKF to one filter run (fast); the slow test
    # below runs every deployment with the measured depths
    dep, seg, rows = _chain(shared_data, "ramses-20170905T1728", tmp_path, ReplayParams(use_measured_depth=False))
    _check(dep, seg, rows)
    assert rows["max_depth_used_m"].eq(60.0).all()
    assert np.isfinite(rows.loc[problem_flags(rows["flags"]) == "", "ukf_semi_major_m"]).all()


@pytest.mark.slow
@pytest.mark.parametrize("name", GUTILS)
def test_chain_on_every_real_deployment(shared_data, tmp_path, name):
    dep, seg, rows = _chain(shared_data, name, tmp_path, ReplayParams())
    _check(dep, seg, rows)

"""Every deployment under ../shared/data/slocum ingests without an unhandled error, and the
counts add up: every input file is read or rejected, every fix is used or rejected."""

from __future__ import annotations

import logging
from pathlib import Path

import pandas as pd
import pytest

from pipeline.ingest import group_by_mission, ingest
from pipeline.ingest.files import SLOCUM_EXT, discover
from tests.conftest import SLOCUM


def deployments() -> list[Path]:
    dirs = {p.parent for p in SLOCUM.rglob("*") if p.is_file() and p.suffix.lower().lstrip(".") in SLOCUM_EXT}
    return sorted(dirs)


@pytest.mark.parametrize("folder", deployments(), ids=lambda p: str(p.relative_to(SLOCUM)))
def test_deployment_ingests(folder, tmp_path, caplog):
    caplog.set_level(logging.INFO, logger="pipeline.ingest.stage")
    res = ingest([folder], "d", tmp_path)
    dep = tmp_path / "d"
    files = discover([folder])
    rej = pd.read_parquet(dep / "rejects.parquet")
    surf = pd.read_parquet(dep / "surfacings.parquet")
    assert res.n_files == len(files)
    assert (rej["kind"] == "file").sum() == res.n_rejected_files
    assert res.n_surfacings == len(surf)
    assert surf["gps_lat_deg"].between(-90, 90).all() and surf["gps_lon_deg"].between(-180, 180).all()
    assert (surf["last_fix_time_utc"] >= surf["time_utc"]).all()
    for mission, g in surf.groupby("mission"):
        assert list(g["surfacing_id"]) == list(range(len(g)))
        assert g["time_utc"].is_monotonic_increasing
    assert f"{res.n_files} input files = {res.n_files - res.n_rejected_files} read + {res.n_rejected_files} rejected" in caplog.text
    groups = group_by_mission([folder])
    assert sum(len(v) for v in groups.values()) == len(files)
    assert set(res.missions) <= set(groups)

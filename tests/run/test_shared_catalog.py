"""Every real deployment of ../shared/data, through every stage, from its catalog descriptor."""

from __future__ import annotations

import pandas as pd
import pytest

from pipeline.run import find_descriptors, run
from pipeline.run.catalog import ROOT


@pytest.mark.slow
def test_every_shared_deployment_runs_end_to_end(shared_data, tmp_path):
    descriptors = find_descriptors([ROOT / "catalog" / "shared"])
    assert len(descriptors) == 16
    summary = run(descriptors, out=tmp_path, scheduler="sync")
    assert summary.ok, summary.render()
    replayed = 0
    for dep in summary.deployments:
        d = tmp_path / dep.name
        surf = pd.read_parquet(d / "surfacings.parquet")
        rejects = pd.read_parquet(d / "rejects.parquet")
        assert len(surf) + len(rejects) > 0, dep.name  # every input ends in one or the other
        if dep.segments:
            tables = pd.read_csv(d / "reports" / "tables.csv")
            assert {"table1", "table2", "table3"} <= set(tables["table"]), dep.name
            rows = pd.read_parquet(d / "replay")
            assert len(rows) == dep.segments, dep.name
            used = rows["ocean_source"] != ""
            assert rows.loc[used, "ocean_synthetic"].all(), dep.name  # the outputs say synthetic
            replayed += 1
    assert replayed >= 14  # all but the two archives with a single surfacing (rusalka, dbd2netcdf 2024)

"""Every real deployment of ../shared/data, through every stage, from its catalog descriptor."""

from __future__ import annotations

import pandas as pd
import pytest

import math
import statistics

import numpy as np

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
            _tables_recomputed(rows, tables, dep.name)
            replayed += 1
    assert replayed >= 14  # all but the two archives with a single surfacing (rusalka, dbd2netcdf 2024)


#: flags that leave a row out of each table and of the surfacing error (docs/statistics.md)
_OUT = {
    "table1": {"not_a_dive", "no_start_fix", "no_waypoint", "wpt_out_of_reach", "outside_ocean", "not_converged",
               "no_current_estimate", "no_onboard_solution"},
    "table2": {"not_a_dive", "no_start_fix", "no_waypoint", "wpt_out_of_reach", "no_current_estimate",
               "no_onboard_solution"},
    "table3": {"not_a_dive", "no_start_fix", "no_waypoint", "wpt_out_of_reach", "outside_ocean", "not_converged"},
    "surfacing_error": {"not_a_dive", "no_waypoint", "no_end_fix", "wpt_out_of_reach"},
}
_PAIRS = {"table1": ("ocean", "glider"), "table2": ("glider", "wpt"), "table3": ("ocean", "wpt")}


def _tables_recomputed(rows: pd.DataFrame, csv: pd.DataFrame, name: str) -> None:
    """The deployment's Tables 1-3 medians and counts and its arrival-only surfacing error,
    recomputed with plain loops over the replay rows (not with pipeline.reports)."""
    got = csv[csv["scope"] == "deployment"].set_index(["table", "statistic"])
    n_not_dive = 0
    for table, (x, y) in _PAIRS.items():
        values = []
        for r in rows.itertuples():
            flags = set(str(r.flags).split(";")) - {""}
            n_not_dive += table == "table1" and "not_a_dive" in flags
            d = getattr(r, f"range_{x}_m") - getattr(r, f"range_{y}_m")
            if not flags & _OUT[table] and math.isfinite(d) and math.isfinite(getattr(r, f"bearing_{x}_deg")):
                values.append(d)
        assert got.loc[(table, "n"), "range_m"] == len(values), (name, table)
        if values:
            assert got.loc[(table, "median"), "range_m"] == pytest.approx(statistics.median(values)), (name, table)
    if n_not_dive:
        assert got.loc[("table1", "excluded_not_a_dive"), "range_m"] == n_not_dive, name
    oracle = got["range_m"].get(("methods", "oracle:median_realised_miss_m"))
    if oracle is not None and np.isfinite(oracle):
        assert oracle < 5.0, name  # aiming with the realised current lands on W: a check of the scoring
    arrivals = [r.actual_error_m for r in rows.itertuples()
                if r.surface_reason == "waypoint" and not set(str(r.flags).split(";")) & _OUT["surfacing_error"]
                and math.isfinite(r.actual_error_m)]
    assert got.loc[("surfacing_error", "n"), "range_m"] == len(arrivals), name
    if arrivals:
        assert got.loc[("surfacing_error", "median"), "range_m"] == pytest.approx(statistics.median(arrivals)), name

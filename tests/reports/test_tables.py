"""Tables 1-3: statistics recomputed independently from the replay rows; written reports."""

from __future__ import annotations

import statistics

import numpy as np
import pandas as pd
import pytest

from pipeline.errors import ReplayError
from pipeline.io import write_table
from pipeline.reports import report, tables
from pipeline.schema import REPLAY


def _rows(n: int, mission: str, seed: int) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    d = {c.name: np.full(n, np.nan) for c in REPLAY.cols}
    d.update(deployment=["t"] * n, glider=["g"] * n, mission=[mission] * n,
             segment_id=np.arange(n, dtype=np.int32), start_surfacing_id=np.arange(n, dtype=np.int32),
             end_surfacing_id=np.arange(1, n + 1, dtype=np.int32),
             start_time_utc=pd.date_range("2016-09-09", periods=n, freq="4h", tz="UTC"),
             end_time_utc=pd.date_range("2016-09-09T03", periods=n, freq="4h", tz="UTC"),
             range_wpt_m=rng.uniform(500, 4000, n), bearing_wpt_deg=rng.uniform(0, 360, n),
             actual_error_m=rng.uniform(10, 800, n), ocean_iterations=np.ones(n, np.int32),
             current_correction=np.ones(n, bool), ocean_source=["x"] * n, ocean_synthetic=np.ones(n, bool),
             flags=[""] * n, is_dive=np.ones(n, bool),
             surface_reason=np.where(np.arange(n) % 7 == 6, "timer", "waypoint"))
    d["heading_offset_deg"] = np.where(np.arange(n) % 4 == 0, np.nan, rng.normal(0, 10, n))
    for k in ("glider", "ocean"):
        d[f"range_{k}_m"] = d["range_wpt_m"] + rng.normal(0, 300, n)
        d[f"bearing_{k}_deg"] = np.mod(d["bearing_wpt_deg"] + rng.normal(0, 20, n), 360.0)
    return pd.DataFrame(d)


def _replay_rows() -> pd.DataFrame:
    a, b = _rows(30, "g-2016-253-0", 1), _rows(12, "g-2016-260-1", 2)
    a.loc[3, "flags"] = "not_converged"
    a.loc[4, "flags"] = "outside_ocean;not_converged"
    a.loc[5, "flags"] = "no_current_estimate"
    a.loc[6, "flags"] = "no_waypoint"
    a.loc[7, "flags"] = "no_end_fix"
    a.loc[8, ["bearing_wpt_deg", "bearing_glider_deg"]] = [359.5, 0.5]  # wraps across north: +1 deg
    b.loc[0, "flags"] = "no_current_estimate"
    return pd.concat([a, b], ignore_index=True)


def _wrap(d: float) -> float:
    return (d + 180.0) % 360.0 - 180.0


def _expected(df: pd.DataFrame, x: str, y: str, excluded: set[str]):
    keep = [i for i, f in enumerate(df["flags"]) if not (set(f.split(";")) & excluded)]
    rng = [df[f"range_{x}_m"].iloc[i] - df[f"range_{y}_m"].iloc[i] for i in keep]
    brg = [_wrap(df[f"bearing_{x}_deg"].iloc[i] - df[f"bearing_{y}_deg"].iloc[i]) for i in keep]
    return rng, brg


EXCL = {"wpt": {"no_waypoint", "no_start_fix", "wpt_out_of_reach"},
        "glider": {"no_waypoint", "no_start_fix", "wpt_out_of_reach", "no_current_estimate", "no_onboard_solution"},
        "ocean": {"no_waypoint", "no_start_fix", "wpt_out_of_reach", "not_converged", "outside_ocean"}}


@pytest.mark.parametrize("table, x, y", [("table1", "ocean", "glider"), ("table2", "glider", "wpt"),
                                         ("table3", "ocean", "wpt")])
@pytest.mark.parametrize("scope", ["deployment", "g-2016-253-0", "g-2016-260-1"])
def test_statistics_recomputed_independently(table, x, y, scope):
    df = _replay_rows()
    stats = tables(df)
    part = df if scope == "deployment" else df[df["mission"] == scope]
    rng, brg = _expected(part, x, y, EXCL[x] | EXCL[y])
    got = stats[(stats["scope"] == scope) & (stats["table"] == table)].set_index("statistic")
    for values, col in ((rng, "range_m"), (brg, "bearing_deg")):
        assert got.loc["median", col] == pytest.approx(statistics.median(values))
        assert got.loc["mean", col] == pytest.approx(statistics.fmean(values))
        assert got.loc["std", col] == pytest.approx(statistics.stdev(values))
        assert got.loc["min", col] == pytest.approx(min(values))
        assert got.loc["max", col] == pytest.approx(max(values))
        assert got.loc["n", col] == len(values)
    assert got["range_m"].filter(like="excluded_").sum() + got.loc["n", "range_m"] == len(part)


def test_exclusions_and_headline():
    df = _replay_rows()
    stats = tables(df)
    t1 = stats[(stats["scope"] == "g-2016-253-0") & (stats["table"] == "table1")].set_index("statistic")["range_m"]
    # the first excluding flag names the reason: outside_ocean;not_converged counts as outside_ocean
    assert t1["excluded_not_converged"] == 1 and t1["excluded_outside_ocean"] == 1
    assert t1["excluded_no_current_estimate"] == 1 and t1["excluded_no_waypoint"] == 1
    se = stats[(stats["scope"] == "deployment") & (stats["table"] == "surfacing_error")].set_index("statistic")
    flagged = df["flags"].isin(["no_waypoint", "no_end_fix"])
    keep = ~flagged & (df["surface_reason"] == "waypoint")  # arrivals only
    err, km = df.loc[keep, "actual_error_m"], df.loc[keep, "range_wpt_m"] / 1000.0
    assert se.loc["median", "range_m"] == pytest.approx(statistics.median(err))
    assert se.loc["median_per_km", "range_m"] == pytest.approx(statistics.median(err / km))
    assert se.loc["n", "range_m"] == keep.sum() and se.loc["n_segments", "range_m"] == len(df)
    assert se.loc["excluded_surfaced_timer", "range_m"] == (~flagged & (df["surface_reason"] == "timer")).sum()
    assert np.isnan(se["bearing_deg"]).all()
    # the timer surfacings have their own rows
    timer = stats[(stats["scope"] == "deployment") & (stats["table"] == "surfacing_error_timer")].set_index("statistic")
    on_timer = ~flagged & (df["surface_reason"] == "timer")
    assert timer.loc["median", "range_m"] == pytest.approx(statistics.median(df.loc[on_timer, "actual_error_m"]))
    assert timer.loc["n", "range_m"] == on_timer.sum()
    # the wrapped bearing difference of row 8 is +1 deg, not -359
    t2 = stats[(stats["scope"] == "g-2016-253-0") & (stats["table"] == "table2")].set_index("statistic")
    assert t2.loc["min", "bearing_deg"] >= -180.0 and t2.loc["max", "bearing_deg"] < 180.0


def test_heading_offset_statistics():
    df = _replay_rows()
    got = tables(df)
    got = got[(got["scope"] == "deployment") & (got["table"] == "heading_offset")].set_index("statistic")["bearing_deg"]
    flagged = df["flags"].str.split(";").map(lambda f: bool(set(f) & EXCL["glider"]))
    values = df.loc[~flagged & df["heading_offset_deg"].notna(), "heading_offset_deg"].tolist()
    assert got["median"] == pytest.approx(statistics.median(values))
    assert got["std"] == pytest.approx(statistics.stdev(values))
    assert got["n"] == len(values)
    assert got["excluded_no_heading"] == (~flagged & df["heading_offset_deg"].isna()).sum()


def test_report_writes_tables_and_figures(tmp_path):
    df = _replay_rows()
    dep = tmp_path / "t"
    for mission, part in df.groupby("mission"):
        write_table(part, dep / "replay" / f"{mission}.parquet", REPLAY.schema)
    paths = report(dep)
    names = {p.name for p in paths}
    assert {"tables.csv", "tables.md", "tables.tex", "histograms.png", "surfacing_error.png",
            "map_g-2016-253-0.png", "map_g-2016-260-1.png"} <= names
    csv = pd.read_csv(dep / "reports" / "tables.csv")
    assert list(csv.columns) == ["scope", "table", "statistic", "range_m", "bearing_deg"]
    pd.testing.assert_frame_equal(csv, tables(df), check_dtype=False)
    md = (dep / "reports" / "tables.md").read_text()
    median = csv[(csv.scope == "deployment") & (csv.table == "table3") & (csv.statistic == "median")]
    assert f"{median['range_m'].iloc[0]:.2f}" in md and "## deployment (42 segments)" in md
    assert "excluded_not_converged" in md and "x (synthetic)" in md
    tex = (dep / "reports" / "tables.tex").read_text()
    assert tex.count(r"\begin{tabular}") == 3 and r"excluded\_not\_converged" in tex
    for p in paths:
        if p.suffix == ".png":
            assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_report_without_replay_raises(tmp_path):
    with pytest.raises(ReplayError, match="run the replay stage"):
        report(tmp_path)


def test_report_redraws_only_the_figures_whose_inputs_changed(tmp_path):
    df = _replay_rows()
    dep = tmp_path / "t"
    for mission, part in df.groupby("mission"):
        write_table(part, dep / "replay" / f"{mission}.parquet", REPLAY.schema)
    figs = dep / "reports" / "figures"
    report(dep)
    before = {p.name: p.stat().st_mtime_ns for p in figs.glob("*.png")}
    report(dep)  # nothing changed: no figure is rewritten
    assert {p.name: p.stat().st_mtime_ns for p in figs.glob("*.png")} == before
    changed = df[df["mission"] == "g-2016-260-1"].copy()
    changed.loc[changed.index[0], "actual_error_m"] += 10.0
    write_table(changed, dep / "replay" / "g-2016-260-1.parquet", REPLAY.schema)
    report(dep)
    after = {p.name: p.stat().st_mtime_ns for p in figs.glob("*.png")}
    redrawn = {n for n in after if after[n] != before[n]}
    assert redrawn == {"map_g-2016-260-1.png", "histograms.png", "surfacing_error.png", "dr_error.png"}


def test_figures_fanned_out_to_dask_workers_are_those_drawn_here(tmp_path):
    # the run's driver hands the report's figures to its workers (StageContext.fan_out)
    from PIL import Image

    from pipeline.run.executor import Executor

    df = _replay_rows()
    here, there = tmp_path / "here", tmp_path / "there"
    for dep in (here, there):
        for mission, part in df.groupby("mission"):
            write_table(part, dep / "replay" / f"{mission}.parquet", REPLAY.schema)
    report(here)
    with Executor("local", 2) as ex:
        ex.submit(abs, -1).result()  # the cluster runs, as after a run's mission stages
        calls = []

        def fan_out(fn, jobs):
            calls.append(len(jobs))
            return ex.map(fn, jobs)

        report(there, fan_out=fan_out)
    assert calls == [5]  # two maps, the histograms, the surfacing and DR errors
    pngs = sorted(p.name for p in (here / "reports" / "figures").glob("*.png"))
    assert pngs == sorted(p.name for p in (there / "reports" / "figures").glob("*.png"))
    for name in pngs:
        a, b = (Image.open(d / "reports" / "figures" / name) for d in (here, there))
        assert np.array_equal(np.asarray(a), np.asarray(b)), name

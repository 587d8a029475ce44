"""Method pairs (``[report] pairs``): Tables 1-3's statistics for two registered aiming methods,
recomputed independently from the AIMS rows; Tables 1-3 themselves unchanged."""

from __future__ import annotations

import statistics

import numpy as np
import pandas as pd
import pytest

from pipeline.cli import main
from pipeline.config import ReportParams
from pipeline.errors import ConfigError
from pipeline.io import write_table
from pipeline.reports import report, tables
from pipeline.schema import AIMS, REPLAY
from tests.reports.test_tables import _replay_rows, _wrap


def _aims(replay: pd.DataFrame, method: str, seed: int = 5) -> pd.DataFrame:
    """AIMS rows of ``method`` for every replay row: ranges and bearings near W's; every 5th row
    has no forecast (NaN aim)."""
    rng = np.random.default_rng(seed)
    n = len(replay)
    status = np.where(np.arange(n) % 5 == 1, "no_forecast", "ok")
    ok = status == "ok"
    d = {c.name: np.full(n, np.nan) for c in AIMS.cols}
    d.update({c: replay[c].to_numpy() for c in ("deployment", "glider", "mission", "segment_id")},
             method=method, status=status, flights=np.zeros(n, np.int32),
             range_m=np.where(ok, replay["range_wpt_m"] + rng.normal(0, 200, n), np.nan),
             bearing_deg=np.where(ok, np.mod(replay["bearing_wpt_deg"] + rng.normal(0, 15, n), 360.0), np.nan))
    return pd.DataFrame(d)[AIMS.names]


def _get(stats: pd.DataFrame, table: str, scope: str = "deployment") -> pd.DataFrame:
    return stats[(stats["table"] == table) & (stats["scope"] == scope)].set_index("statistic")


def test_pair_statistics_recomputed_independently():
    df = _replay_rows()
    aims = _aims(df, "tidal")
    got = _get(tables(df, aims, (("tidal", "glider"),)), "pair:tidal:glider")
    # left out: no W / no L / out of reach (every table), the glider's own flags (as in Table 2), no tidal aim
    dropped = {"no_waypoint", "no_start_fix", "wpt_out_of_reach", "not_a_dive", "no_current_estimate",
               "no_onboard_solution"}
    keep = [i for i in range(len(df)) if not (set(df["flags"].iloc[i].split(";")) & dropped)
            and aims["status"].iloc[i] == "ok"]
    rng = [aims["range_m"].iloc[i] - df["range_glider_m"].iloc[i] for i in keep]
    brg = [_wrap(aims["bearing_deg"].iloc[i] - df["bearing_glider_deg"].iloc[i]) for i in keep]
    assert got.loc["n", "range_m"] == len(keep) == got.loc["n", "bearing_deg"]
    for name, fn in (("median", statistics.median), ("mean", statistics.fmean), ("std", statistics.stdev),
                     ("min", min), ("max", max)):
        assert got.loc[name, "range_m"] == pytest.approx(fn(rng), rel=1e-12), name
        assert got.loc[name, "bearing_deg"] == pytest.approx(fn(brg), rel=1e-12), name
    no_forecast = sum(1 for i in range(len(df)) if aims["status"].iloc[i] == "no_forecast"
                      and not (set(df["flags"].iloc[i].split(";")) & dropped))
    assert got.loc["excluded_tidal_no_forecast", "range_m"] == no_forecast > 0
    assert got.loc["excluded_no_current_estimate", "range_m"] == 2


def test_the_paper_pair_is_table1_and_tables_1_to_3_do_not_move():
    """(ocean, glider) through the pair path gives Table 1's numbers; listing pairs changes no
    row of Tables 1-3."""
    df = _replay_rows()
    plain = tables(df)
    paired = tables(df, _aims(df, "tidal"), (("ocean", "glider"), ("tidal", "glider")))
    for scope in ("deployment", "g-2016-253-0"):
        t1 = _get(plain, "table1", scope)[["range_m", "bearing_deg"]]
        pair = _get(paired, "pair:ocean:glider", scope)[["range_m", "bearing_deg"]]
        pd.testing.assert_frame_equal(pair.drop(index=[s for s in pair.index if s.startswith("excluded_")]),
                                      t1.drop(index=[s for s in t1.index if s.startswith("excluded_")]))
    old = plain[plain["table"].isin(["table1", "table2", "table3"])].reset_index(drop=True)
    new = paired[paired["table"].isin(["table1", "table2", "table3"])].reset_index(drop=True)
    pd.testing.assert_frame_equal(old, new)


def test_report_writes_the_pair_tables(tmp_path, capsys):
    dep = tmp_path / "t"
    df = _replay_rows()
    for mission, rows in df.groupby("mission"):
        write_table(rows, dep / "replay" / f"{mission}.parquet", REPLAY.schema)
        write_table(_aims(rows, "tidal"), dep / "aims" / f"{mission}.parquet", AIMS.schema)
    report(dep, params=ReportParams(pairs=(("tidal", "glider"),)))
    csv = pd.read_csv(dep / "reports" / "tables.csv")
    assert set(csv.loc[csv["table"].str.startswith("pair:"), "table"]) == {"pair:tidal:glider"}
    assert set(csv.loc[csv["table"] == "pair:tidal:glider", "scope"]) == {"deployment", "g-2016-253-0", "g-2016-260-1"}
    md = (dep / "reports" / "tables.md").read_text()
    assert "pair:tidal:glider range (m)" in md and "pair:tidal:glider: L to A_tidal against L to A_glider" in md
    assert "Method pair tidal - glider" in (dep / "reports" / "index.html").read_text()
    # the CLI: --pair A B, as [report] pairs; an unregistered name fails with its message
    assert main(["report", str(dep), "--pair", "fleet", "tidal"]) == 0
    assert "pair:fleet:tidal" in set(pd.read_csv(dep / "reports" / "tables.csv")["table"])
    assert main(["report", str(dep), "--pair", "tidal", "tidel"]) == 2
    assert "'tidel' is no registered aiming method" in capsys.readouterr().err


@pytest.mark.parametrize("pairs, words", [((("tidel", "glider"),), "'tidel' is no registered aiming method"),
                                          ((("glider", "glider"),), "two different method names")])
def test_a_pair_of_unknown_or_equal_methods_is_refused(pairs, words):
    with pytest.raises(ConfigError, match=r"report\.pairs\[0\]") as err:
        ReportParams(pairs=pairs)
    assert words in str(err.value)

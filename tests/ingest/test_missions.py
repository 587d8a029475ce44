"""Mission files (.ma waypoint lists, .mi settings) and file discovery / mission grouping."""

from __future__ import annotations

import pandas as pd
import pytest

from pipeline.ingest import discover, group_by_mission, ingest
from pipeline.ingest.files import classify, mission_from_full_filename, mission_from_name
from pipeline.ingest.missions import parse_mission_file
from tests.conftest import SHARED_DATA, SLOCUM

USC = SHARED_DATA / "missions" / "usc_gpplib"


def test_goto_list_waypoints_lon_before_lat():
    wp, st, rej = parse_mission_file(USC / "GOTO_L16.MA", "d")
    assert len(wp) == 9 and not rej
    assert list(wp["index"]) == list(range(9))
    assert wp.iloc[0]["lat_deg"] == pytest.approx(33 + 50.3333 / 60)
    assert wp.iloc[0]["lon_deg"] == pytest.approx(-(118 + 44.7 / 60))
    assert wp.iloc[-1]["lat_deg"] == pytest.approx(33 + 23.0972 / 60)
    nw = st.set_index("name")
    assert nw.loc["num_waypoints", "value"] == 9 and nw.loc["num_waypoints", "behavior"] == "goto_list"


def test_mi_settings_current_correction():
    wp, st, _ = parse_mission_file(USC / "A_MDP_28.MI", "d")
    assert wp.empty
    row = st[st["name"] == "u_use_current_correction"].iloc[0]
    assert row["value"] == 0 and row["units"] == "nodim" and row["behavior"] == ""
    assert (st.loc[st["name"] == "gps_wait_time", "behavior"] == "surface").all()


def test_malformed_mission_lines_are_rejects(tmp_path):
    p = tmp_path / "goto_l99.ma"
    p.write_text("behavior_name=goto_list\n<start:b_arg>\n b_arg: num_waypoints(nodim) x\n<end:b_arg>\n"
                 "<start:waypoints>\n-11844.7000 3350.3333\n3350.3333\n-11899.0 3350.0\n<end:waypoints>\n")
    wp, st, rej = parse_mission_file(p, "d")
    assert len(wp) == 1 and len(rej) == 3
    assert {r["position"] for r in rej} == {"line 3", "line 7", "line 8"}


def test_ingest_attaches_waypoints_and_settings(tmp_path):
    ingest([USC, SHARED_DATA / "missions" / "sfmc"], "m", tmp_path)
    wp = pd.read_parquet(tmp_path / "m" / "waypoints.parquet")
    st = pd.read_parquet(tmp_path / "m" / "settings.parquet")
    assert wp["source_file"].str.contains("goto_l90.ma").any() and wp["source_file"].str.contains("GOTO_L16.MA").any()
    assert (st["name"] == "u_use_current_correction").any()


def test_classify_and_mission_names(tmp_path):
    assert classify(tmp_path / "A.SBD") == "slocum" and classify(tmp_path / "x.TCD") == "slocum"
    assert classify(tmp_path / "x.Log") == "dockserver" and classify(tmp_path / "GOTO_L16.MA") == "mission_ma"
    assert classify(tmp_path / "x.CAC") == "cache" and classify(tmp_path / "x.nc") is None
    assert mission_from_name(tmp_path / "modena-2016-252-7-1.sbd") == "modena-2016-252-7"
    assert mission_from_name(tmp_path / "01600000.dcd") is None
    assert mission_from_full_filename("rusalka-2012-200-1-2 (0273.0002)") == "rusalka-2012-200-1"
    assert mission_from_full_filename("he-ha-2012-200-0-0") == "he-ha-2012-200-0"


def test_group_by_mission_uses_headers_for_83_names():
    osu = SLOCUM / "osu684_compressed" / "dbd_files"
    g = group_by_mission([osu, USC / "GOTO_L16.MA", SHARED_DATA / "dockserver"])
    assert {"osu684-2025-034-0", "osu684-2025-038-0", "", "unassigned", "rusalka-2012-200-1"} <= set(g)
    assert [p.name for p in g[""]] == ["GOTO_L16.MA"]
    assert {p.name for p in g["unassigned"]} == {"01330005.tcd", "01330007.tcd", "01330013.tcd", "01330016.tcd"}
    assert sum(len(v) for v in g.values()) == len(discover([osu, USC / "GOTO_L16.MA", SHARED_DATA / "dockserver"]))


def test_ingest_mission_subset_rewrites_only_that_partition(tmp_path):
    ramses = SLOCUM / "gutils_mod" / "real" / "binary" / "ramses-20170905T1728"
    full = ingest([ramses, USC / "GOTO_L16.MA"], "r", tmp_path)
    tables = ("surfacings", "segments", "sensors", "rejects", "waypoints", "settings")
    before = {t: pd.read_parquet(tmp_path / "r" / f"{t}.parquet") for t in tables}
    one = ingest([ramses], "r", tmp_path, missions={"ramses-2017-247-7"})
    assert one.missions == ["ramses-2017-247-7"]
    for t in tables:
        pd.testing.assert_frame_equal(before[t], pd.read_parquet(tmp_path / "r" / f"{t}.parquet"))
    assert len(full.missions) > 1 and len(before["waypoints"]) == 9


def test_cli_help_and_empty_source(tmp_path, capsys):
    from pipeline.cli import main

    with pytest.raises(SystemExit):
        main(["ingest", "--help"])
    out = capsys.readouterr().out
    assert "Reads SOURCE" in out and "Writes under OUT/NAME/" in out
    (tmp_path / "nothing").mkdir()
    assert main(["ingest", str(tmp_path / "nothing"), "--deployment", "d", "--out", str(tmp_path)]) == 2
    assert "no Slocum binaries" in capsys.readouterr().err
    assert main(["ingest", str(tmp_path / "missing"), "--deployment", "d", "--out", str(tmp_path)]) == 2
    assert "no such file or directory" in capsys.readouterr().err


def test_aggregate_is_the_concatenation_of_partitions(tmp_path):

    from pipeline.ingest import aggregate

    ramses = SLOCUM / "gutils_mod" / "real" / "binary" / "ramses-20170905T1728"
    ingest([ramses], "r", tmp_path)
    dep = tmp_path / "r"
    for t in ("surfacings", "segments", "rejects", "sensors", "navigation"):
        (dep / t / "ramses-2017-247-7.parquet").unlink()
    aggregate(dep)
    for table in ("surfacings", "segments", "sensors", "rejects"):
        parts = [pd.read_parquet(p) for p in sorted((dep / table).glob("*.parquet"))]
        assert len(pd.read_parquet(dep / f"{table}.parquet")) == sum(len(p) for p in parts)
    surf = pd.read_parquet(dep / "surfacings.parquet")
    assert "ramses-2017-247-7" not in set(surf["mission"]) and surf["time_utc"].is_monotonic_increasing

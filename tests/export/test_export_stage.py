"""The export stage and CLI: selection, missing data, crash safety, verify, layout and docs."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from pipeline.cli import main
from pipeline.errors import PipelineError, ReplayError
from pipeline.export import export, replay_files, verify
from pipeline.export import mcap_writer, rerun_writer
from pipeline.export.layout import layout_json
from pipeline.testing.export_sample import write_synthetic
from pipeline.export.view import find_recording
from pipeline.io import read_table, write_table
from pipeline.schema import REPLAY, TRACKS
from tests.export.conftest import rrd_tables

ROOT = Path(__file__).resolve().parents[2]


def _fail_after(n_calls: int, func):
    calls = {"n": 0}

    def wrapper(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] > n_calls:
            raise RuntimeError("simulated crash while writing")
        return func(*args, **kwargs)

    return wrapper


@pytest.mark.parametrize("module,name,suffix", [(rerun_writer, "_scalars", ".rrd"),
                                                (mcap_writer, "_segment", ".mcap")])
def test_crash_while_writing_leaves_no_file(tmp_path, monkeypatch, module, name, suffix):
    dep = tmp_path / "dep"
    mission = write_synthetic(dep, 6)
    monkeypatch.setattr(module, name, _fail_after(3, getattr(module, name)))
    with pytest.raises(RuntimeError, match="simulated crash"):
        export(dep)
    replays = dep / "replays"
    assert not (replays / f"{mission}{suffix}").exists()
    assert not [p for p in replays.iterdir() if p.name.startswith(".")]  # no temp files left behind


def test_crash_keeps_the_previous_file(tmp_path, monkeypatch):
    dep = tmp_path / "dep"
    mission = write_synthetic(dep, 4)
    export(dep)
    final = dep / "replays" / f"{mission}.mcap"
    before = final.read_bytes()
    monkeypatch.setattr(mcap_writer, "_segment", _fail_after(1, mcap_writer._segment))
    with pytest.raises(RuntimeError):
        export(dep)
    assert final.read_bytes() == before
    assert verify([final]) == []


def test_nan_aims_are_left_out_not_drawn(tmp_path):
    dep = tmp_path / "dep"
    mission = write_synthetic(dep, 4)
    path = dep / "replay" / f"{mission}.parquet"
    rep = read_table(path)
    rep.loc[1, ["aim_ocean_lat_deg", "aim_ocean_lon_deg"]] = np.nan
    write_table(rep, path, REPLAY.schema)
    rrd, mcap = export(dep)
    tables = rrd_tables(rrd)
    assert 1 in tables[f"/mission/{mission}/aim/glider"].column("segment").to_pylist()
    assert tables[f"/mission/{mission}/aim/ocean"].column("segment").to_pylist() == [0, 2, 3]
    with open(mcap, "rb") as fh:
        summary = make_reader(fh).get_summary()
    counts = {summary.channels[k].topic: v for k, v in summary.statistics.channel_message_counts.items()}
    assert counts["/aim/ocean"] == 3 and counts["/aim/glider"] == 4
    assert verify([rrd, mcap]) == []


def test_mission_selection_and_missing_replay(tmp_path):
    dep = tmp_path / "dep"
    with pytest.raises(ReplayError, match="no <mission>.parquet replay tables"):
        export(dep)
    mission = write_synthetic(dep, 2)
    with pytest.raises(ReplayError, match=r"no replay tables for missions \['other'\]"):
        export(dep, ["other"])
    paths = export(dep, [mission])
    assert [p.name for p in paths] == [f"{mission}.rrd", f"{mission}.mcap"]
    assert json.loads((dep / "replays" / "foxglove_layout.json").read_text()) == json.loads(layout_json())


def test_verify_passes_written_files_and_catches_broken_ones(exported, tmp_path):
    *_, paths = exported
    assert verify([paths[".rrd"], paths[".mcap"]]) == []
    for good in paths.values():
        cut = tmp_path / f"cut{good.suffix}"
        cut.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
        junk = tmp_path / f"junk{good.suffix}"
        junk.write_text("not a replay\n")  # `rerun rrd verify` alone exits 0 on this
        problems = verify([cut, junk])
        assert len(problems) == 2 and str(cut) in problems[0] and str(junk) in problems[1]
    problems = verify([tmp_path / "missing.rrd", tmp_path / "x.txt"])
    assert "file not found" in problems[0] and "not a replay file" in problems[1]


def test_cli_export_verify_and_view_lookup(tmp_path, capsys):
    out = tmp_path / "out"
    mission = write_synthetic(out / "dep", 2)
    assert main(["export", str(out / "dep"), "--mission", mission]) == 0
    assert main(["verify", str(out)]) == 0
    assert "2 of 2 replay files passed" in capsys.readouterr().out
    assert replay_files(out) == sorted((out / "dep" / "replays").glob(f"{mission}.*"))
    assert find_recording(out, "dep", mission) == out / "dep" / "replays" / f"{mission}.rrd"
    assert find_recording(out) == out / "dep" / "replays" / f"{mission}.rrd"
    with pytest.raises(PipelineError, match=f"recordings there: dep/{mission}"):
        find_recording(out, mission="nope")
    assert main(["verify", str(tmp_path / "empty")]) == 2
    (out / "dep" / "replays" / f"{mission}.mcap").write_text("broken")
    assert main(["verify", str(out)]) == 1


def test_docs_layout_and_entities_match_the_code():
    assert (ROOT / "docs" / "foxglove_layout.json").read_text() == layout_json()
    doc = (ROOT / "docs" / "entities.md").read_text()
    for topic in ("/gps/fix", "/mission/waypoint", "/aim/glider", "/aim/ocean", "/predicted/glider",
                  "/predicted/ocean", "/track/position", "/track/current", "/enu/scene", "/map/geojson",
                  "/aim/diagnostics"):
        assert f"`{topic}`" in doc, topic
    for entity in ("gps", "waypoints", "provenance", "legend", "enu/glider", "aim/glider", "aim/ocean",
                   "predicted/glider", "predicted/ocean", "legs", "surfacing", "ukf/ellipse", "enu/path",
                   "enu/currents", "enu/ukf", "series/track/z_m",
                   "series/aim/separation_m"):
        assert f"mission/<id>/{entity}`" in doc, entity


def test_mission_without_segments_still_exports(tmp_path):
    dep = tmp_path / "dep"
    mission = write_synthetic(dep, 2)
    for path, schema in ((dep / "replay" / f"{mission}.parquet", REPLAY), (dep / "tracks" / f"{mission}.parquet", TRACKS)):
        write_table(read_table(path).iloc[:0], path, schema.schema)
    rrd, mcap = export(dep)
    assert verify([rrd, mcap]) == []
    with open(mcap, "rb") as fh:
        summary = make_reader(fh).get_summary()
    counts = {summary.channels[k].topic: v for k, v in summary.statistics.channel_message_counts.items()}
    assert counts == {"/gps/fix": 3}  # the fixes of the surfacings, nothing else

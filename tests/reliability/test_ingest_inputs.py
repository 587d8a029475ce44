"""Hostile input files (tests/reliability/bad_inputs.py): each one, added to a copy of a real
archive, ends in rejects.parquet with its file, position and reason, raises nothing, and costs
nothing else: every surfacing the intact archive gives from the other files is still there."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from pipeline.ingest import ingest
from pipeline.ingest.files import read_header
from pipeline.io import archive_root
from tests.reliability.bad_inputs import CAC, CASES, Case, base_archive


def _table(path):
    """A deployment table with its ``source_file`` made absolute again (it is stored relative to the
    archive root recorded in the file)."""
    df, root = pd.read_parquet(path), archive_root(path)
    if root is not None and "source_file" in df:
        df["source_file"] = [str(Path(root) / s) if s and not Path(s).is_absolute() else s for s in df["source_file"]]
    return df


def _ingest(archive, out):
    ingest([archive], "dep", out, cache_dirs=[archive / "cac" if (archive / "cac").is_dir() else CAC])
    d = out / "dep"
    return _table(d / "surfacings.parquet"), _table(d / "rejects.parquet"), _table(d / "segments.parquet")


@pytest.fixture(scope="module")
def intact(tmp_path_factory):
    root = tmp_path_factory.mktemp("intact")
    surf, rej, seg = _ingest(base_archive(root / "archive"), root / "out")
    assert len(surf) >= 20 and len(seg) >= 15 and not (rej["kind"] == "file").any()
    return surf, rej


@pytest.mark.parametrize("case", CASES, ids=lambda c: c.name)
def test_bad_input_is_a_reject_and_costs_nothing_else(case: Case, intact, tmp_path):
    surf0, rej0 = intact
    victim = case.make(base_archive(tmp_path / "archive"))
    surf, rej, _ = _ingest(tmp_path / "archive", tmp_path / "out")  # raises nothing
    mine = rej[rej["source_file"] == str(victim)]
    hit = mine[(mine["kind"] == case.kind) & mine["reason"].str.contains(case.reason, regex=True)]
    assert len(hit), f"{case.name}: no {case.kind} reject matching {case.reason!r}; got\n{mine.to_string()}"
    assert mine["position"].str.len().gt(0).all() and mine["reason"].str.len().gt(10).all()
    if case.costs_all:  # every binary using the damaged cache is a file reject, none is read
        crc = read_header(victim)["sensor_list_crc"]
        users = {str(p) for p in (tmp_path / "archive").glob("*.[st]bd")
                 if read_header(p).get("sensor_list_factored") == "1" and read_header(p)["sensor_list_crc"] == crc}
        assert len(users) > 10 and users <= set(rej.loc[rej["kind"] == "file", "source_file"])
        return
    others = surf0[surf0["source_file"] != str(victim).replace(str(tmp_path), "")]
    kept = surf[surf["source_file"] != str(victim)]
    key = ["mission", "time_utc", "gps_lat_deg", "gps_lon_deg"]
    lost = others[["source_file", *key]].assign(source_file=lambda d: d["source_file"].map(lambda s: s.rsplit("/", 1)[-1]))
    lost = lost[lost["source_file"] != victim.name]
    merged = lost.merge(kept[key], on=key, how="left", indicator=True)
    assert (merged["_merge"] == "both").all(), f"{case.name}: surfacings of other files lost:\n" \
        f"{merged[merged['_merge'] != 'both'].to_string()}"
    # the earlier rejects of the other files are all still there
    before = rej0[~rej0["source_file"].str.endswith("/" + victim.name)].assign(
        source_file=lambda d: d["source_file"].map(lambda s: s.rsplit("/", 1)[-1]))
    after = rej.assign(source_file=lambda d: d["source_file"].map(lambda s: s.rsplit("/", 1)[-1]))
    assert len(before.merge(after, on=["source_file", "position", "reason"])) >= len(before)


def test_every_bad_input_at_once_through_the_command_line(tmp_path):
    """All the hostile files in one archive, through ``python -m pipeline ingest``: exit 0, no
    traceback, a reject for every one of them."""
    archive = base_archive(tmp_path / "archive")
    victims = set()
    for case in CASES:
        if not case.name.startswith(("sbd-flipped-bytes-2", "sbd-flipped-bytes-3", "sbd-cut", "sbd-header",
                                     "sbd-time-nan", "sbd-time-year", "log-curr-time-0001")):  # one per file
            victims.add(case.make(archive))
    proc = subprocess.run([sys.executable, "-m", "pipeline", "ingest", str(archive), "--deployment", "dep",
                           "--out", str(tmp_path / "out"), "--cache-dir", str(CAC)],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0 and "Traceback" not in proc.stderr, proc.stderr[-3000:]
    rej = _table(tmp_path / "out" / "dep" / "rejects.parquet")
    assert {str(v) for v in victims} <= set(rej["source_file"])

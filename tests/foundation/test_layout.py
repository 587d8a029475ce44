"""One dataset per folder: pandas, pyarrow.dataset, DuckDB and polars each read every Parquet folder
that a full run writes in one call, with the row count the files' own footers give; ``source_file``
is relative to the archive root recorded in the tables' metadata."""

from __future__ import annotations

from pathlib import Path

import duckdb
import pandas as pd
import polars as pl
import pyarrow.dataset as ds
import pyarrow.parquet as pq
import pytest

from pipeline.io import archive_root, write_table
from pipeline.layout import PARTITIONED, DeploymentLayout
from pipeline.run import run
from pipeline.run.catalog import ROOT
from pipeline.schema import REPLAY, SEGMENTS, TRACKS, empty_frame

DESCRIPTORS = {"demo": ROOT / "catalog" / "deployments" / "demo.toml",
               "ramses": ROOT / "catalog" / "shared" / "ramses-20170905T1728.toml"}


@pytest.fixture(scope="module", params=sorted(DESCRIPTORS))
def deployment(request, tmp_path_factory) -> Path:
    if request.param != "demo":
        request.getfixturevalue("shared_data")
    out = tmp_path_factory.mktemp("layout")
    summary = run([DESCRIPTORS[request.param]], out=out, scheduler="sync")
    assert summary.ok, summary.render()
    (dep,) = summary.deployments
    return out / dep.name


def _folders(dep: Path) -> list[Path]:
    """Every folder under the deployment that holds Parquet files (found here, not from the layout)."""
    return sorted({p.parent for p in dep.rglob("*.parquet")} - {dep})


@pytest.mark.slow
def test_four_readers_read_every_folder_in_one_call(deployment):
    folders = _folders(deployment)
    assert {f.name for f in folders} == {t.name for t in PARTITIONED}, folders
    for folder in folders:
        files = sorted(folder.glob("*.parquet"))
        schemas = {pq.read_schema(f).remove_metadata() for f in files}
        assert len(schemas) == 1, f"{folder.name}: {len(schemas)} schemas"
        rows = sum(pq.read_metadata(f).num_rows for f in files)  # the footers, read by no reader below
        assert len(pd.read_parquet(folder)) == rows, folder.name
        assert ds.dataset(folder).count_rows() == rows, folder.name
        assert duckdb.sql(f"select count(*) from read_parquet('{folder}/**/*.parquet')").fetchall()[0][0] == rows
        assert pl.scan_parquet(folder).select(pl.len()).collect().item() == rows, folder.name
    # the deployment tables hold exactly the rows of their folders
    for table in ("surfacings", "segments", "rejects", "sensors"):
        assert len(pd.read_parquet(deployment / f"{table}.parquet")) == len(pd.read_parquet(deployment / table))
    assert len(pd.read_parquet(deployment / "replay")) == len(pd.read_parquet(deployment / "segments.parquet"))


@pytest.mark.slow
def test_source_file_is_relative_to_the_recorded_archive_root(deployment):
    checked = 0
    for path in sorted(deployment.rglob("*.parquet")):
        names = pq.read_schema(path).names
        if "source_file" not in names:
            continue
        root = archive_root(path)
        assert root is not None and Path(root).is_dir(), path
        for name in set(pd.read_parquet(path, columns=["source_file"])["source_file"]) - {""}:
            assert not Path(name).is_absolute() and (Path(root) / name).is_file(), (path, name)
            checked += 1
    assert checked > 0


def test_remove_legacy_drops_the_former_mixed_folders(tmp_path):
    lay = DeploymentLayout(tmp_path / "dep")
    write_table(empty_frame(SEGMENTS), lay.root / "missions" / "m" / "segments.parquet", SEGMENTS.schema)
    write_table(empty_frame(REPLAY), lay.replay("m"), REPLAY.schema)
    write_table(empty_frame(TRACKS), lay.part_dir(REPLAY) / "m.tracks.parquet", TRACKS.schema)
    gone = lay.remove_legacy()
    assert len(gone) == 2 and not (lay.root / "missions").exists()
    assert [p.name for p in lay.part_dir(REPLAY).iterdir()] == ["m.parquet"]

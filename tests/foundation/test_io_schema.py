"""Atomic writes and the schema documentation."""

from pathlib import Path

import pandas as pd
import pytest

from pipeline import io, schema

ROOT = Path(__file__).resolve().parents[2]


def test_atomic_path_leaves_nothing_on_failure(tmp_path):
    final = tmp_path / "out.parquet"
    with pytest.raises(RuntimeError):
        with io.atomic_path(final) as tmp:
            tmp.write_text("half")
            raise RuntimeError("crash while writing")
    assert not final.exists()
    assert list(tmp_path.iterdir()) == []


def test_atomic_path_replaces_existing(tmp_path):
    final = tmp_path / "x.json"
    io.write_json({"a": 1}, final)
    io.write_json({"a": 2}, final)
    assert io.read_json(final) == {"a": 2}
    assert [p.name for p in tmp_path.iterdir()] == ["x.json"]


def test_write_table_round_trip_keeps_schema(tmp_path):
    df = schema.empty_frame(schema.REJECTS)
    df = pd.concat([df, pd.DataFrame([{"deployment": "d", "mission": "m", "source_file": "f.sbd",
                                       "position": "file", "kind": "file", "reason": "truncated"}])])
    path = io.write_table(df, tmp_path / "rejects.parquet", schema.REJECTS.schema)
    back = io.read_table(path)
    assert list(back.columns) == schema.REJECTS.names
    assert back.iloc[0]["reason"] == "truncated"


def test_write_table_rejects_missing_columns(tmp_path):
    with pytest.raises(ValueError, match="lacks columns"):
        io.write_table(pd.DataFrame({"deployment": ["d"]}), tmp_path / "r.parquet", schema.REJECTS.schema)


def test_schema_doc_is_current():
    assert (ROOT / "docs" / "schema.md").read_text() == schema.render_markdown(), (
        "docs/schema.md is stale: run `python -m pipeline.schema > docs/schema.md`")


def test_every_column_has_unit_or_is_dimensionless_and_a_doc():
    for table in schema.TABLES:
        names = table.names
        assert len(names) == len(set(names)), table.name
        for col in table.cols:
            assert col.doc, (table.name, col.name)
            if col.name.endswith(("_m", "_deg", "_mps", "_s", "_m2")):
                assert col.unit, (table.name, col.name)


def test_atomic_outputs_get_umask_permissions(tmp_path):
    import os

    path = io.write_json({}, tmp_path / "p.json")
    umask = os.umask(0)
    os.umask(umask)
    assert os.stat(path).st_mode & 0o777 == 0o666 & ~umask

"""The example of docs/api.md runs as it is written (a regression test of the documentation)."""

from __future__ import annotations

import re

import pytest

from pipeline.run.catalog import ROOT


@pytest.mark.slow
def test_api_example_runs(tmp_path, monkeypatch, capsys):
    text = (ROOT / "docs" / "api.md").read_text()
    (code,) = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    monkeypatch.setenv("TMPDIR", str(tmp_path))
    monkeypatch.chdir(tmp_path)
    import tempfile
    monkeypatch.setattr(tempfile, "tempdir", None)  # mkdtemp honours TMPDIR
    exec(compile(code, "docs/api.md", "exec"), {"__name__": "__api_example__"})
    out = capsys.readouterr().out
    assert "range_glider_m" in out and "source files relative to" in out and "m/s east" in out

"""The command-line entry point: every verb exists and documents itself."""

import subprocess
import sys

import pytest

from pipeline.cli import VERBS, build_parser, main


@pytest.mark.parametrize("verb", [v.replace("_", "-") for v in VERBS])
def test_every_verb_has_help(verb, capsys):
    with pytest.raises(SystemExit) as exc:
        build_parser().parse_args([verb, "--help"])
    assert exc.value.code == 0
    assert len(capsys.readouterr().out.splitlines()) > 3


def test_pipeline_errors_print_one_line_and_exit_2(tmp_path, capsys):
    # ingest of a folder with nothing in it: a clear message, no traceback
    code = main(["ingest", str(tmp_path), "--deployment", "x", "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2 and "Traceback" not in err and str(tmp_path) in err


def test_module_entry_point_runs():
    out = subprocess.run([sys.executable, "-m", "pipeline", "--version"], capture_output=True, text=True, check=True)
    assert out.stdout.startswith("glider-replay ")

"""What `make all` prints: a run of the demo (the default local dask cluster, as `make all`) with
stdout and stderr captured (not a terminal), counted line by line."""

from __future__ import annotations

import re
import subprocess
import sys

import pytest

from pipeline.run.catalog import ROOT
from pipeline.run.summary import DEPLOYMENT, DeploymentSummary, RunSummary

#: the stages of a run of a descriptor that generates its archive, in the order their lines come
#: (the mission stages of a chain as each finishes: pipeline.run.registry.steps)
STAGES = ("simulate", "ingest", "aggregate", "forecast", "fetch", "replay", "export", "verify", "report", "og1")


@pytest.mark.slow
def test_a_run_prints_one_line_per_stage_progress_and_the_summary(tmp_path):
    cmd = [sys.executable, "-m", "pipeline", "run", str(ROOT / "catalog" / "deployments" / "demo.toml"),
           "--out", str(tmp_path)]
    p = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=900)
    assert p.returncode == 0, p.stdout + p.stderr
    text = p.stdout + p.stderr
    for bad in ("Traceback", "Warning", "WARNING", "warning", "Error", "ERROR", "wrote synthetic ROMS"):
        assert bad not in text, f"{bad!r} on the console:\n{text}"
    err = p.stderr.splitlines()
    stage_lines = [line for line in err if re.fullmatch(r"demo (\w+): .*", line) and " done (" not in line
                   or re.fullmatch(r"demo \w+: done \([\d.]+ s\)", line)]
    progress = [line for line in err if re.fullmatch(r"demo [\w+]+: \d+/\d+ tasks done \(\d+ s\)", line)
                or re.fullmatch(r"\S+ aim \w+: \d+/\d+ batches done \(\d+ s\)", line)]  # inside a mission
    assert [line.split()[1].rstrip(":") for line in stage_lines] == list(STAGES), err
    assert len(err) == len(stage_lines) + len(progress), err  # nothing else on stderr
    out = p.stdout.splitlines()
    assert out[0].split() == ["deployment", "missions", "run", "up", "to", "date", "failed", "segments", "rejects",
                              "time", "(s)"]
    assert out[1].split()[:7] == ["demo", "6", "6", "0", "0", "138", "0"]
    assert out[-1].startswith("ok: 1 deployment(s) in ") and len(out) == 4, out
    log = (tmp_path / "demo" / "logs" / "run.log").read_text()
    assert "wrote synthetic ROMS file" in log  # what the console does not show is in the log
    # the ingest line of the mission files no longer claims '0 surfacings kept ... 0 missions'
    assert not re.search(r"0 surfacings kept.*0 segments; 0 missions", log), log


def test_a_failure_names_the_mission_stage_first_line_and_log_file():
    d = DeploymentSummary("demo", "demo.toml", missions=["m1", "m2"], log_path="out/demo/logs/run.log")
    d.ran = {"ingest": ["m1", "m2"], "replay": ["m1"]}
    d.failed = {"m2": "replay: out/demo/missions/m2/segments.parquet: column x missing\nsecond line",
                DEPLOYMENT: "report: no figures"}
    s = RunSummary([d], seconds=12.3)
    text = s.render()
    assert "FAILED demo m2: replay: out/demo/missions/m2/segments.parquet: column x missing; traceback and " \
           "details in out/demo/logs/run.log" in text
    assert "second line" not in text
    assert "FAILED demo (deployment): report: no figures" in text
    assert text.splitlines()[-1] == "FAILED: 1 of 1 deployment(s), 2 mission stage(s) (above); 12.3 s"

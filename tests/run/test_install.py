"""Installed like a library: ``pip install .`` into a fresh virtual environment, then
``glider-replay run my.toml`` from a folder outside the checkout runs the demo; defaults come from
the working directory, never from the package's folder."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pandas as pd
import pytest

from pipeline import __version__
from pipeline.run.catalog import ROOT

#: the demo descriptor as a user writes it in their own folder (no output: ./out)
MY_TOML = """\
name = "demo"
[simulate]
scenario = "demo"
seed = 20090420
"""


def _sh(cmd: list, cwd: Path, env: dict | None = None, timeout: float = 600) -> str:
    res = subprocess.run([str(c) for c in cmd], cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert res.returncode == 0, f"{cmd}: exit {res.returncode}\n{res.stdout[-3000:]}\n{res.stderr[-3000:]}"
    return res.stdout


@pytest.mark.slow
def test_wheel_in_a_fresh_venv_runs_the_demo_from_another_folder(tmp_path):
    # a copy of what a source distribution holds, so building leaves nothing in the checkout
    src = tmp_path / "src"
    src.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / name, src / name)
    shutil.copytree(ROOT / "pipeline", src / "pipeline", ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    venv = tmp_path / "venv"
    _sh([sys.executable, "-m", "venv", venv], tmp_path)
    py, exe = venv / "bin" / "python", venv / "bin" / "glider-replay"
    # the package alone (the build backend comes from PyPI); its dependencies are this
    # environment's, appended by a .pth once pip is done (pip never sees them)
    _sh([py, "-m", "pip", "install", "--quiet", "--no-deps", str(src)], tmp_path)
    site = Path(_sh([py, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], tmp_path).strip())
    (site / "zz_deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    work = tmp_path / "work"
    work.mkdir()
    (work / "my.toml").write_text(MY_TOML)
    # the dependencies' own commands (rerun, for verify) lie beside this interpreter, after the venv's
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["PATH"] = f"{venv / 'bin'}{os.pathsep}{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    where = _sh([py, "-c", "import pipeline; print(pipeline.__file__)"], work, env).strip()
    assert Path(where).is_relative_to(venv), where  # the installed copy, not the checkout
    assert _sh([exe, "--version"], work, env).strip() == f"glider-replay {__version__}"
    out = _sh([exe, "run", "my.toml", "--scheduler", "sync"], work, env, timeout=900)
    # the summary table: demo, 6 missions, 6 run, 0 up to date, 0 failed, 138 segments, 0 rejects
    assert any(line.split()[:7] == ["demo", "6", "6", "0", "0", "138", "0"] for line in out.splitlines()), out
    dep = work / "out" / "demo"
    assert len(pd.read_parquet(dep / "replay")) == len(pd.read_parquet(dep / "segments.parquet")) == 138
    assert (dep / "reports" / "tables.md").is_file() and sorted((dep / "netcdf").glob("*_R.nc"))
    # with no descriptor and no ./catalog/deployments, a clear message instead of site-packages paths
    res = subprocess.run([str(exe), "run"], cwd=work, env=env, capture_output=True, text=True)
    assert res.returncode == 2 and "catalog/deployments" in res.stderr and "site-packages" not in res.stderr

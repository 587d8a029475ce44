"""Check replay files with the Rerun CLI: ``rerun rrd verify`` (.rrd) and ``rerun mcap check --full``
(.mcap).

``rerun rrd verify`` exits 0 on a file that is not an RRD at all ("0 files verified"), so a
``.rrd`` passes only when the CLI reports exactly one file verified without error.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

from pipeline.errors import PipelineError

_VERIFIED = re.compile(r"(\d+) files? verified without error")
#: seconds one check may take
TIMEOUT_S = 300


def rerun_cli() -> str:
    """Path of the ``rerun`` executable of this environment (the one in the rerun-sdk wheel)."""
    beside = Path(sys.executable).with_name("rerun")
    found = str(beside) if beside.is_file() else shutil.which("rerun")
    if not found:
        raise PipelineError("the `rerun` CLI was not found beside the Python interpreter or on PATH; "
                            "install the project (`make install`, it comes with rerun-sdk)")
    return found


def _tail(text: str, n: int = 5) -> str:
    lines = [ln.strip() for ln in text.strip().splitlines() if ln.strip()]
    return " | ".join(lines[-n:])


def _check(path: Path, cli: str) -> str | None:
    suffix = path.suffix.lower()
    if suffix == ".rrd":
        cmd = [cli, "rrd", "verify", str(path)]
    elif suffix == ".mcap":
        cmd = [cli, "mcap", "check", "--full", str(path)]
    else:
        return f"{path}: not a replay file (expected .rrd or .mcap)"
    if not path.is_file():
        return f"{path}: file not found"
    env = dict(os.environ, RERUN_ANALYTICS="0")
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=TIMEOUT_S, env=env)
    except subprocess.TimeoutExpired:
        return f"{path}: `{' '.join(cmd[1:-1])}` took more than {TIMEOUT_S} s"
    out = proc.stdout + "\n" + proc.stderr
    if proc.returncode != 0:
        return f"{path}: `rerun {' '.join(cmd[1:-1])}` failed (exit {proc.returncode}): {_tail(out)}"
    if suffix == ".rrd":
        m = _VERIFIED.search(out)
        if not m or int(m.group(1)) != 1:
            return f"{path}: `rerun rrd verify` found no recording in it: {_tail(out)}"
    return None


def verify(paths: Sequence[Path]) -> list[str]:
    """Problems found in replay files (empty when all pass).

    Parameters
    ----------
    paths : sequence of Path
        ``.rrd`` and ``.mcap`` files.

    Returns
    -------
    list of str
        One message per failing file, naming it, the check and the CLI's last lines.
    """
    cli = rerun_cli()
    return [p for p in (_check(Path(path), cli) for path in paths) if p]


def replay_files(root: Path) -> list[Path]:
    """Every ``replays/*.rrd`` and ``replays/*.mcap`` under ``root`` (a deployment dir or an output dir)."""
    root = Path(root)
    return sorted(p for pattern in ("*.rrd", "*.mcap") for p in root.rglob(pattern)
                  if p.parent.name == "replays" and not p.name.startswith("."))

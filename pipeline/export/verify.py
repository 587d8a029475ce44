"""Check replay files, each with its export format's verifier (:mod:`pipeline.export.formats`): the
Rerun CLI's ``rerun rrd verify`` (.rrd) and ``rerun mcap check --full`` (.mcap) for the built-in ones.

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

from pipeline.errors import ExportError
from pipeline.export.formats import for_file, formats, resolve

_VERIFIED = re.compile(r"(\d+) files? verified without error")
#: seconds one check may take
TIMEOUT_S = 300


def rerun_cli() -> str:
    """Path of the ``rerun`` executable of this environment (the one in the rerun-sdk wheel)."""
    beside = Path(sys.executable).with_name("rerun")
    found = str(beside) if beside.is_file() else shutil.which("rerun")
    if not found:
        raise ExportError("the `rerun` CLI was not found beside the Python interpreter or on PATH; "
                            "install the project (`make install`, it comes with rerun-sdk)")
    return found


def _tail(text: str, n: int = 5) -> str:
    lines = [ln.strip() for ln in text.strip().splitlines() if ln.strip()]
    return " | ".join(lines[-n:])


def _run_cli(path: Path, args: list[str]) -> tuple[str | None, str]:
    """Run ``rerun <args> path``: (the problem or None, its output)."""
    cmd = [rerun_cli(), *args, str(path)]
    env = dict(os.environ, RERUN_ANALYTICS="0")
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=TIMEOUT_S, env=env)
    except subprocess.TimeoutExpired:
        return f"{path}: `{' '.join(args)}` took more than {TIMEOUT_S} s", ""
    out = proc.stdout + "\n" + proc.stderr
    if proc.returncode != 0:
        return f"{path}: `rerun {' '.join(args)}` failed (exit {proc.returncode}): {_tail(out)}", out
    return None, out


def check_rrd(path: Path) -> str | None:
    """``rerun rrd verify``, which must report exactly one recording verified."""
    problem, out = _run_cli(path, ["rrd", "verify"])
    if problem:
        return problem
    m = _VERIFIED.search(out)
    if not m or int(m.group(1)) != 1:
        return f"{path}: `rerun rrd verify` found no recording in it: {_tail(out)}"
    return None


def check_mcap(path: Path) -> str | None:
    """``rerun mcap check --full``."""
    return _run_cli(path, ["mcap", "check", "--full"])[0]


def _check(path: Path) -> str | None:
    fmt = for_file(path)
    if fmt is None or not fmt.verifier:
        known = " or ".join(f.suffix for f in formats("mission") if f.verifier)
        return f"{path}: not a replay file (expected {known})"
    if not path.is_file():
        return f"{path}: file not found"
    return resolve(fmt.verifier)(path)


def verify(paths: Sequence[Path]) -> list[str]:
    """Problems found in replay files (empty when all pass).

    Parameters
    ----------
    paths : sequence of Path
        Files of the registered export formats (``.rrd``, ``.mcap``, ...).

    Returns
    -------
    list of str
        One message per failing file, naming it, the check and the CLI's last lines.
    """
    return [p for p in (_check(Path(path)) for path in paths) if p]


def replay_files(root: Path) -> list[Path]:
    """Every file of a registered mission format (``replays/*.rrd``, ``replays/*.mcap``, ...) under
    ``root`` (a deployment dir or an output dir)."""
    from pipeline.layout import REPLAYS_DIR  # deferred: `glider-replay --help` imports this module

    root = Path(root)
    return sorted(p for f in formats("mission") for p in root.rglob(f"*{f.suffix}")
                  if p.parent.name == REPLAYS_DIR and not p.name.startswith("."))

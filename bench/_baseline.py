"""The code before this round of work, checked out beside the project for a benchmark to time
against in the same run (:data:`BASELINE_COMMIT`)."""

from __future__ import annotations

import contextlib
import json
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: the last commit before the firmware ingest, the firmware replay and the aim solver
BASELINE_COMMIT = "5209556"


@contextlib.contextmanager
def checkout(commit: str = BASELINE_COMMIT) -> Iterator[Path]:
    """A temporary git worktree of ``commit``, with ``../shared`` beside it (a link to the real
    data), removed afterwards."""
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(tmp) / "baseline"
        (Path(tmp) / "shared").symlink_to(ROOT.parent / "shared")
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", "-q", str(base), commit], check=True)
        try:
            yield base
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(base)], check=False)


def run_python(code_root: Path, script: str, *args: str) -> dict:
    """Run ``script`` with ``code_root``'s package first on the path; its last stdout line is JSON."""
    done = subprocess.run([sys.executable, "-c", script, *args], cwd=code_root, capture_output=True, text=True,
                          env={"PYTHONPATH": str(code_root), "PATH": "/usr/bin:/bin"})
    if done.returncode:
        raise RuntimeError(f"{code_root}: {done.stderr.strip().splitlines()[-1] if done.stderr else done.returncode}")
    return json.loads(done.stdout.strip().splitlines()[-1])

"""The replay stage over every segment of the shared catalog, against the code before the
firmware replay (issue 13: within 20 % of it).

Both versions ingest and fetch each real deployment of ``catalog/shared`` themselves (their
ingest outputs differ in schema), then only ``pipeline.replay.replay`` of every mission is timed,
in a fresh process each, on the same machine in the same run. The baseline is the commit before
the firmware ingest and replay (:data:`BASELINE_COMMIT`), checked out into a temporary worktree.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

from bench._baseline import BASELINE_COMMIT, ROOT, checkout, run_python

TARGET_RATIO = 1.2

_SCRIPT = r"""
import json, sys, time
from pathlib import Path
from pipeline.ingest import ingest
from pipeline.ocean import fetch
from pipeline.replay import replay
from pipeline.run import find_descriptors
from pipeline.run.catalog import load_descriptor
out = Path(sys.argv[1]); total_s, n = 0.0, 0
for path in find_descriptors([Path(sys.argv[2])]):
    dep = load_descriptor(path)
    res = ingest(list(dep.archive), dep.name, out, cache_dirs=list(dep.cache_dirs))
    d = out / dep.name
    if res.n_segments == 0:
        continue
    fetch(d, dep.ocean, out / "_cache")
    t0 = time.perf_counter()
    replay(d, dep.replay)
    total_s += time.perf_counter() - t0
    n += res.n_segments
print(json.dumps({"replay_s": total_s, "segments": n}))
"""


def _time(code_root: Path, work: Path) -> dict:
    """Ingest, fetch and (timed) replay every deployment of ``code_root``'s own catalog/shared."""
    return run_python(code_root, _SCRIPT, str(work), str(code_root / "catalog" / "shared"))


def main() -> None:
    with checkout() as base, tempfile.TemporaryDirectory() as tmp:
        before = _time(base, Path(tmp) / "out-baseline")
        ours = _time(ROOT, Path(tmp) / "out-ours")
    ratio = ours["replay_s"] / before["replay_s"]
    print("replay stage over the shared catalog (ingest and fetch untimed; each version its own):")
    print(f"  baseline {BASELINE_COMMIT} (before the firmware replay and the aiming methods): "
          f"{before['replay_s']:6.1f} s for {before['segments']} segments")
    print(f"  ours (heading controller, DR-vs-UKF ellipses, every registered aiming method): "
          f"{ours['replay_s']:6.1f} s for {ours['segments']} segments")
    print(f"  ratio {ratio:.2f} (issue 13 target <= {TARGET_RATIO:.2f} for the firmware replay) -> "
          f"{'met' if ratio <= TARGET_RATIO else 'NOT met'}")

"""The replay stage over every segment of the shared catalog, against the code before the
firmware replay (issue 13: within 20 % of it).

Both versions ingest and fetch each real deployment of ``catalog/shared`` themselves (their
ingest outputs differ in schema), then only ``pipeline.replay.replay`` of every mission is timed,
in a fresh process each, on the same machine in the same run. The baseline is the commit before
the firmware ingest and replay (:data:`BASELINE_COMMIT`), checked out into a temporary worktree.
Ours is timed three times on the same outputs: with the paper's two methods (glider, ocean: the
firmware replay that issue 13 compares), cold as the baseline is; with every registered method
(issue 14); and with the two methods again, warm, which the every-method time is set against.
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
out, variants = Path(sys.argv[1]), {"replay_s": None}
try:  # ours: the firmware replay alone (the paper's two methods) and with every registered method
    import pipeline.aiming as aiming, pipeline.replay.methods as rm
    every = aiming.methods
    paper = lambda: tuple(m for m in every() if m.name in ("glider", "ocean"))
    # the first replay of a deployment is cold (numba kernels, page cache), as the baseline's one
    # replay is; every method is then compared with a second, warm, paper-only replay
    variants = {"replay_s": paper, "replay_all_s": every, "replay_warm_s": paper}
except ImportError:  # the baseline has no registry: its replay is the paper's two methods
    pass
total = dict.fromkeys(variants, 0.0); n = 0
for path in find_descriptors([Path(sys.argv[2])]):
    dep = load_descriptor(path)
    res = ingest(list(dep.archive), dep.name, out, cache_dirs=list(dep.cache_dirs))
    d = out / dep.name
    if res.n_segments == 0:
        continue
    fetch(d, dep.ocean, out / "_cache")
    for key, chosen in variants.items():
        if chosen is not None:
            rm.methods = chosen
        t0 = time.perf_counter()
        replay(d, dep.replay)
        total[key] += time.perf_counter() - t0
    n += res.n_segments
print(json.dumps({**total, "segments": n}))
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
    print(f"  baseline {BASELINE_COMMIT} (before the firmware replay and the aiming methods; glider + ocean): "
          f"{before['replay_s']:6.1f} s for {before['segments']} segments")
    print(f"  ours, the firmware replay (heading controller, DR-vs-UKF ellipses; glider + ocean): "
          f"{ours['replay_s']:6.1f} s for {ours['segments']} segments")
    print(f"  ratio {ratio:.2f} (issue 13 target <= {TARGET_RATIO:.2f}) -> {'met' if ratio <= TARGET_RATIO else 'NOT met'}")
    print(f"  ours with every registered aiming method: {ours['replay_all_s']:6.1f} s "
          f"({ours['replay_all_s'] / ours['replay_warm_s']:.2f}x the firmware replay run after it, "
          f"{ours['replay_warm_s']:.1f} s; {ours['segments'] / ours['replay_all_s']:.1f} segments/s)")

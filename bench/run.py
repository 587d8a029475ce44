"""Orchestration benchmark (issue 8): the demo deployment end to end from nothing (all stages,
including generating it), a no-op re-run, and a re-run after one mission's input changed, as a
fraction of the full run. Each run is ``python -m pipeline run`` in a fresh process with the
default scheduler (a dask LocalCluster); peak memory is that of the whole process tree (driver +
workers; :class:`Peak`), sampled every 0.1 s.

Targets: full run < 180 s on 2 cores, no-op < 5 s, one of N missions < 2/N of the full run plus
fixed start-up (the no-op run's time: process start, imports, manifest checks), peak memory < 2 GB.
A one-mission re-run starts no dask cluster (each stage has one task: it runs in the driver).
Peak memory with many deployments, when ``../shared/data`` is there: four real deployments of
``catalog/shared`` in one run against the one of them with the heaviest missions alone (it must
be about the same: bounded by the largest mission, not by the archive).
"""

from __future__ import annotations

import re
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import psutil

from bench._stages import print_costs, stage_costs
from pipeline.io import read_json

ROOT = Path(__file__).resolve().parents[1]
DEMO = ROOT / "catalog" / "deployments" / "demo.toml"
SHARED = ROOT / "catalog" / "shared"
#: the heaviest missions first (ramses-2016-253-1: a 41 h replayed flight), then three more
MANY = ("ramses-20160909T2028", "modena-20160909T1758", "ramses-20170516T1345", "salacia-20160919T2028")
_FIX = re.compile(rb"(GPS Location:\s+-?\d+\.\d\d)(\d)")


def perturb_fix(path: Path) -> None:
    """Move the first GPS fix of a Dockserver log by one unit of the third decimal of minutes
    (about 2 m): a content change that alters the mission's surfacings."""
    data = path.read_bytes()
    m = _FIX.search(data)
    if m is None:
        raise ValueError(f"{path}: no 'GPS Location:' line to perturb")
    digit = str((int(m.group(2)) + 1) % 10).encode()
    path.write_bytes(data[: m.start(2)] + digit + data[m.end(2):])


@dataclass(frozen=True)
class Peak:
    """Peak memory of a process tree (bytes), sampled. ``pss``: the proportional set sizes summed
    (a page shared by k processes counts 1/k in each), the memory the tree holds, which the
    targets are about; ``rss``: the resident sets summed, which counts a shared page (the
    libraries every worker maps, the imports a forked worker shares with its fork server) once
    per process. Where the platform reports no PSS, both are the resident sets."""

    pss: int
    rss: int

    @property
    def mib(self) -> float:
        return self.pss / 2**20

    def __str__(self) -> str:
        return f"{self.mib:.0f} MiB (resident sets summed: {self.rss / 2**20:.0f} MiB)"


def _memory(p: psutil.Process) -> tuple[int, int]:
    try:
        m = p.memory_full_info()
        return getattr(m, "pss", m.rss), m.rss
    except psutil.AccessDenied:
        rss = p.memory_info().rss
        return rss, rss


def timed_run(args: list[str]) -> tuple[float, Peak, str]:
    """Wall time (s), peak memory of the process tree and stdout of a run."""
    t0 = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "pipeline", "run", *args], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
    root, pss, rss = psutil.Process(proc.pid), 0, 0
    while proc.poll() is None:
        now = [0, 0]
        try:
            for p in [root, *root.children(recursive=True)]:
                try:
                    now = [a + b for a, b in zip(now, _memory(p))]
                except psutil.NoSuchProcess:  # ended while sampled
                    pass
        except psutil.Error:
            pass
        pss, rss = max(pss, now[0]), max(rss, now[1])
        time.sleep(0.1)
    out = proc.stdout.read().decode()
    if proc.returncode != 0:
        raise RuntimeError(f"run {' '.join(args)} failed ({proc.returncode}):\n{out}")
    return time.perf_counter() - t0, Peak(pss, rss), out


def main() -> None:
    with tempfile.TemporaryDirectory(prefix="bench-run-") as tmp:
        out = Path(tmp) / "out"
        args = [str(DEMO), "--out", str(out)]
        full_s, full_mem, text = timed_run(args)
        costs = stage_costs(out, text)
        manifest = read_json(out / "demo" / "manifest.json")
        missions = sorted(manifest["missions"])
        noop_s, noop_mem, _ = timed_run(args)
        n_out, out_bytes, verify_s = verification_cost(out / "demo")
        from pipeline.ingest import group_by_mission

        groups = group_by_mission([out / "_generated" / "seed-20090420" / "demo" / "archive"])
        target = missions[0]
        perturb_fix(next(p for p in sorted(groups[target]) if p.suffix == ".log"))
        one_s, one_mem, one_text = timed_run(args)
        reran = read_json(out / "demo" / "manifest.json")["missions"]
        changed = [m for m in missions if reran[m]["replay"]["finished_utc"] != manifest["missions"][m]["replay"]["finished_utc"]]
    n = len(missions)
    start_s = noop_s
    print(text.strip())
    print_costs(costs, "demo, first run")
    print(f"full run from nothing (generate + all stages, {n} missions): {full_s:6.1f} s   (target < 180 s)")
    print(f"no-op re-run:                                       {noop_s:6.1f} s   (target < 5 s; < 2 s with "
          f"output verification on: {'met' if noop_s < 2 else 'missed'})")
    print(f"  of which verifying outputs by content: {n_out} files, {out_bytes / 2**20:.1f} MiB re-hashed in "
          f"{verify_s:.3f} s")
    verdict = "met" if one_s < 2 / n * full_s + start_s else "missed"
    print(f"one mission changed ({', '.join(changed)} replayed):   {one_s:6.1f} s   = {one_s / full_s:.2f} of full "
          f"(target < 2/N = {2 / n:.2f} + fixed start-up {start_s / full_s:.2f}: the no-op run) -> {verdict}")
    print(f"peak memory, process tree: full {full_mem}, no-op {noop_mem}, one mission {one_mem}   (target < 2048 MiB)")
    print("one-mission re-run: " + "\n".join(one_text.strip().splitlines()[:2]))
    many_deployments()


def verification_cost(dep_dir: Path) -> tuple[int, int, float]:
    """What a no-op run's verification of outputs costs: (files, bytes, s to re-hash them all)."""
    from pipeline.io import sha256_file

    doc = read_json(dep_dir / "manifest.json")
    # the generated archive (simulate) is checked for presence only, as the driver does
    entries = [e for k, e in doc["deployment_stages"].items() if k != "simulate"]
    entries += [e for m in doc["missions"].values() for e in m.values()]
    files = sorted({(dep_dir / rel).resolve() for e in entries for rel in e.get("outputs", {})})
    t0 = time.perf_counter()
    for f in files:
        sha256_file(f)
    return len(files), sum(f.stat().st_size for f in files), time.perf_counter() - t0


def many_deployments() -> None:
    """Peak memory of a run over several deployments against the heaviest one alone."""
    descriptors = [SHARED / f"{name}.toml" for name in MANY]
    if not (ROOT.parent / "shared" / "data").is_dir():
        print("many deployments: ../shared/data not found, skipped")
        return
    with tempfile.TemporaryDirectory(prefix="bench-many-") as tmp:
        one_s, one_mem, _ = timed_run([str(descriptors[0]), "--out", f"{tmp}/one"])
        all_s, all_mem, _ = timed_run([*map(str, descriptors), "--out", f"{tmp}/all"])
    print(f"peak memory, process tree: {MANY[0]} alone {one_mem} ({one_s:.0f} s); "
          f"{len(MANY)} deployments in one run {all_mem} ({all_s:.0f} s)   (target < 2048 MiB, and about the same)")

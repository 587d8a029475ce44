"""The driver: runs the stages of every deployment, mission by mission, recomputing only what is
stale according to the manifest (:mod:`pipeline.run.manifest`).

Order per deployment (under its lock): [simulate, when the descriptor generates its archive] ->
ingest (per mission) -> aggregate -> fetch -> replay (per mission) -> report -> export -> verify -> og1
(per mission). Mission stages go to the executor; each result is written to the manifest as it
arrives, so an interrupted run keeps what finished. A mission that fails is reported with its
reason and its later stages are skipped; the other missions and deployments go on.
"""

from __future__ import annotations

import time
from collections.abc import Collection, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from pipeline.errors import PipelineError
from pipeline.log import get_logger, progress
from pipeline.run import stages
from pipeline.run.catalog import Deployment, find_descriptors, load_descriptor
from pipeline.run.executor import RECYCLE_DEPLOYMENT_RSS_BYTES, Executor
from pipeline.run.lock import deployment_lock
from pipeline.run.manifest import HashCache, Manifest, code_version
from pipeline.schema import REJECTS, REPLAY, SEGMENTS

log = get_logger(__name__)
DEPLOYMENT = "(deployment)"


@dataclass
class DeploymentSummary:
    """What one deployment's run did. ``ran`` / ``skipped``: stage -> missions (``(deployment)``
    for deployment-level stages); ``failed``: mission -> "stage: reason"."""

    name: str
    descriptor: str
    missions: list[str] = field(default_factory=list)
    ran: dict[str, list[str]] = field(default_factory=dict)
    skipped: dict[str, list[str]] = field(default_factory=dict)
    failed: dict[str, str] = field(default_factory=dict)
    stage_s: dict[str, float] = field(default_factory=dict)
    segments: int = 0
    rejects: int = 0
    error: str = ""

    @property
    def ok(self) -> bool:
        return not self.error and not self.failed

    def missions_run(self) -> list[str]:
        done = {m for ms in self.ran.values() for m in ms} - {DEPLOYMENT}
        return sorted(done - set(self.failed))

    def missions_skipped(self) -> list[str]:
        return sorted(set(self.missions) - set(self.missions_run()) - set(self.failed))

    def render(self) -> str:
        head = f"{self.name} ({self.descriptor})"
        if self.error:
            return f"{head}: FAILED: {self.error}"
        lines = [f"{head}: {len(self.missions)} missions: {len(self.missions_run())} run, "
                 f"{len(self.missions_skipped())} up to date, {len(self.failed)} failed; "
                 f"{self.segments} segments, {self.rejects} rejects"]
        lines.append("  time per stage: " + ", ".join(f"{s} {t:.1f} s" for s, t in self.stage_s.items()))
        lines += [f"  FAILED {m}: {why}" for m, why in sorted(self.failed.items())]
        return "\n".join(lines)


@dataclass
class RunSummary:
    deployments: list[DeploymentSummary] = field(default_factory=list)
    seconds: float = 0.0

    @property
    def ok(self) -> bool:
        return all(d.ok for d in self.deployments)

    def render(self) -> str:
        body = "\n".join(d.render() for d in self.deployments) or "no deployment"
        return f"{body}\n{'ok' if self.ok else 'SOMETHING FAILED'} in {self.seconds:.1f} s"


class _DeploymentRun:
    def __init__(self, dep: Deployment, executor: Executor, only: Collection[str] | None, summary: DeploymentSummary,
                 strict: bool = True):
        self.dep, self.executor, self.only, self.summary, self.strict = dep, executor, only, summary, strict
        self.manifest = Manifest(dep.deployment_dir, dep.name)
        self.hashes = HashCache(dep.layout.hash_cache)
        self.sources: dict[str, tuple[Path, ...]] = {}
        self.shared: tuple[Path, ...] = ()

    def _timed(self, stage: str, t0: float) -> None:
        self.summary.stage_s[stage] = self.summary.stage_s.get(stage, 0.0) + time.perf_counter() - t0

    def deployment_stage(self, stage: str, sources: tuple[Path, ...] = (), *, check_content: bool = True) -> bool:
        """Run a deployment-level stage in this process unless fresh; False when it failed."""
        t0 = time.perf_counter()
        planned = self.manifest.plan(stage, stages.inputs(stage, self.dep, None, sources),
                                     stages.params(stage, self.dep), self.hashes)
        if self.manifest.fresh(None, stage, planned, self.hashes, check_content=check_content):
            self.summary.skipped.setdefault(stage, []).append(DEPLOYMENT)
            return True
        log.info("%s: %s", self.dep.name, stage)
        error = ""
        try:
            stages.run_deployment_stage(stage, self.dep, sources)
        except Exception as exc:  # reported in the summary; the other deployments still run
            error = stages.describe(exc)
        outputs = [] if error else stages.outputs(stage, self.dep, None)
        self.manifest.record(None, stage, planned, outputs, self.hashes, seconds=time.perf_counter() - t0, error=error)
        self.hashes.save()
        self._timed(stage, t0)
        if error:
            self.summary.failed[DEPLOYMENT] = "; ".join(filter(None, [self.summary.failed.get(DEPLOYMENT), f"{stage}: {error}"]))
            log.error("%s %s failed: %s", self.dep.name, stage, error)
            return False
        self.summary.ran.setdefault(stage, []).append(DEPLOYMENT)
        return True

    def mission_stage(self, stage: str, missions: Sequence[str]) -> list[str]:
        """Run one stage for the missions that are stale; returns those now up to date."""
        t0 = time.perf_counter()
        good: list[str] = []
        stale = []
        for m in missions:
            planned = self.manifest.plan(stage, stages.inputs(stage, self.dep, m, self.sources.get(m, ())),
                                         stages.params(stage, self.dep), self.hashes)
            if self.manifest.fresh(m, stage, planned, self.hashes):
                self.summary.skipped.setdefault(stage, []).append(m)
                good.append(m)
            else:
                stale.append((m, planned))
        futures = self.executor.submit_all(stages.run_task, [(stage, self.dep, m, self.sources.get(m, ()))
                                                             for m, _ in stale])
        pending = dict(zip(futures, stale))
        done = self.executor.as_completed(pending)
        for fut in progress(done, desc=f"{self.dep.name} {stage}", total=len(pending), unit="mission"):
            m, planned = pending[fut]
            try:
                res: stages.TaskResult = fut.result()
            except Exception as exc:  # the worker died or could not run the task
                res = stages.TaskResult(stage, m, 0.0, error=stages.describe(exc))
            outputs = stages.outputs(stage, self.dep, m) if res.ok else []
            self.manifest.record(m, stage, planned, outputs, self.hashes, seconds=res.seconds, error=res.error,
                                 info=res.info)
            if res.ok:
                self.summary.ran.setdefault(stage, []).append(m)
                good.append(m)
            else:
                self.summary.failed[m] = f"{stage}: {res.error}"
                log.error("%s %s %s failed: %s", self.dep.name, m, stage, res.error)
        self.hashes.save()
        if pending:
            self.executor.recycle()  # memory stays bounded by the largest mission, not their number
            self._timed(stage, t0)
        return [m for m in missions if m in good]

    def prune(self, current: Collection[str]) -> None:
        """Forget missions that left the archive and delete what they wrote."""
        for m in self.manifest.missions():
            if m not in current:
                log.warning("%s: mission %s is no longer in the archive; removing its outputs", self.dep.name, m)
                for p in self.manifest.forget(m):
                    if p.is_relative_to(self.dep.deployment_dir):
                        p.unlink(missing_ok=True)

    def missions(self) -> list[str]:
        """Mission ids of the archive (``group_by_mission``), narrowed by gliders and ``only``."""
        from pipeline.ingest import group_by_mission
        from pipeline.ingest.files import glider_of, previous_missions

        t0 = time.perf_counter()
        groups = group_by_mission(list(self.dep.archive), cache_dirs=list(self.dep.cache_dirs))
        self.shared = tuple(sorted(set(groups.pop(stages.DEPLOYMENT_KEY, [])) | set(groups.pop(stages.UNASSIGNED, []))))
        if self.only is None:
            self.prune(groups)
        ids = [m for m in sorted(groups)
               if (not self.dep.gliders or glider_of(m) in self.dep.gliders)
               and (self.only is None or m in self.only)]
        unknown = sorted(set(self.only or ()) - set(groups))
        if unknown and self.strict:
            raise PipelineError(f"{self.dep.descriptor}: --missions {', '.join(unknown)} not in the archive "
                                f"(missions: {', '.join(sorted(groups)) or 'none'})")
        # a mission's ingest also reads its glider's previous mission: the current held at its start
        before = previous_missions(groups)
        self.sources = {m: tuple(sorted(set(groups[m]) | set(groups.get(before.get(m, ""), ())))) for m in ids}
        self._timed("discover", t0)
        return ids

    def run(self) -> None:
        s = self.summary
        if self.dep.simulate is not None and not self.deployment_stage("simulate", check_content=False):
            return
        self.dep.layout.remove_legacy()  # an older version's tree would mix schemas in replay/
        s.missions = self.missions()
        ingested = self.mission_stage("ingest", s.missions)
        self.deployment_stage("ingest", self.shared)  # a failure here is reported; the missions go on
        if not self.deployment_stage("aggregate"):
            return
        ready = [m for m in ingested if stages.has_segments(self.dep, m)]
        for m in sorted(set(ingested) - set(ready)):
            log.warning("%s %s: no segments; fetch, replay and export skipped", self.dep.name, m)
        replayed = self.mission_stage("replay", self.mission_stage("fetch", ready))
        if self.dep.layout.parts(REPLAY):
            self.deployment_stage("report")
        self.mission_stage("verify", self.mission_stage("export", replayed))
        if self.dep.layout.parts(REPLAY):
            self.deployment_stage("og1")
        for m in s.missions_skipped():
            log.info("%s %s: nothing to do", self.dep.name, m)
        lay = self.dep.layout
        s.segments, s.rejects = stages.num_rows(lay.table(SEGMENTS)), stages.num_rows(lay.table(REJECTS))


def run_one(dep: Deployment, executor: Executor, missions: Collection[str] | None = None,
            lock_wait_s: float = 0.0, strict: bool = True) -> DeploymentSummary:
    """Run one loaded deployment under its lock; never raises a PipelineError (it is summarised).
    ``strict``: a ``missions`` id not in the archive is an error (else it is ignored: several
    deployments run, each takes the ids it has)."""
    summary = DeploymentSummary(dep.name, str(dep.descriptor))
    try:
        with deployment_lock(dep.deployment_dir, wait_s=lock_wait_s):
            _DeploymentRun(dep, executor, missions, summary, strict).run()
    except PipelineError as exc:
        summary.error = str(exc)
    return summary


def run(descriptors: Sequence[Path | Deployment], out: Path | None = None, scheduler: str | None = None,
        missions: Collection[str] | None = None, *, lock_wait_s: float = 0.0,
        n_workers: int | None = None) -> RunSummary:
    """Run every stage of every deployment.

    Parameters
    ----------
    descriptors : sequence of Path or Deployment
        Descriptor files, folders of them (``*.toml``), or loaded deployments.
    out : Path, optional
        Output folder replacing each descriptor's ``output``.
    scheduler : str, optional
        ``sync``, ``threads``, ``local`` or ``tcp://HOST:PORT`` (default ``$DASK_SCHEDULER_ADDRESS``,
        else ``local``).
    missions : collection of str, optional
        Only these mission ids (deployment tables and reports still cover every mission).
    lock_wait_s : float
        Seconds to wait for another run holding a deployment's lock (0: refuse at once).
    n_workers : int, optional
        Workers of the ``threads`` / ``local`` executors (default: the CPU count).

    Returns
    -------
    RunSummary
        One :class:`DeploymentSummary` per descriptor; ``ok`` is False when anything failed.
    """
    t0 = time.perf_counter()
    code_version.cache_clear()  # the source may have changed since this process last ran
    summary = RunSummary()
    items: list[Path | Deployment] = []
    for d in descriptors:
        try:
            items += [d] if isinstance(d, Deployment) else find_descriptors([Path(d)])
        except PipelineError as exc:
            summary.deployments.append(DeploymentSummary(Path(d).stem, str(d), error=str(exc)))
    with Executor(scheduler, n_workers) as executor:
        for item in items:
            try:
                dep = item if isinstance(item, Deployment) else load_descriptor(item)
            except PipelineError as exc:
                summary.deployments.append(DeploymentSummary(Path(item).stem, str(item), error=str(exc)))
                continue
            if out is not None:
                dep = dep.with_output(Path(out))
            summary.deployments.append(run_one(dep, executor, missions, lock_wait_s, strict=len(items) == 1))
            if item is not items[-1]:  # the next deployment's peak is its own, not the sum of all
                executor.recycle(RECYCLE_DEPLOYMENT_RSS_BYTES)
    summary.seconds = time.perf_counter() - t0
    return summary

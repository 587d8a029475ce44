"""The driver: runs the stages of every deployment, mission by mission, recomputing only what is
stale according to the manifest (:mod:`pipeline.run.manifest`).

Order per deployment (under its lock): the steps of the stage registry
(:func:`pipeline.run.registry.steps`, from the topological order of ``after``): a deployment
stage runs in this process; a chain of mission stages goes to the executor, each mission going
on to its next stage of the chain as soon as it finished the one before (no barrier between
them: a worker does not wait for a stage's slowest mission). The built-in steps: [simulate, when
the descriptor generates its archive] -> [ingest] -> aggregate -> forecast -> [fetch -> replay ->
export -> verify] -> report -> og1. Each result is written to the manifest as it arrives, so an
interrupted run keeps what finished. A mission that fails is reported with its reason and the
stages after it skip the mission; the other missions and deployments go on.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import threading
import time
import traceback
from collections.abc import Collection, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pipeline.errors import PipelineError
from pipeline.io import remove_stale_tmp
from pipeline.log import console, get_logger, progress, run_log
from pipeline.run import registry, stages
from pipeline.run.catalog import Deployment, find_descriptors, load_descriptor
from pipeline.run.executor import IN_PROCESS, Executor
from pipeline.run.memory import released_rss
from pipeline.run.lock import deployment_lock
from pipeline.run.manifest import HashCache, Manifest
from pipeline.run.registry import Stage, StageContext
from pipeline.run.summary import DEPLOYMENT, DeploymentSummary, RunSummary, first_line
from pipeline.schema import REJECTS, SEGMENTS

log = get_logger(__name__)
#: full tracebacks of failed stages: the run's log file only (the console gets the first line)
trace_log = get_logger("pipeline.trace")


class _DeploymentRun:
    def __init__(self, dep: Deployment, executor: Executor, only: Collection[str] | None, summary: DeploymentSummary,
                 strict: bool = True):
        self.dep, self.executor, self.only, self.summary, self.strict = dep, executor, only, summary, strict
        self.manifest = Manifest(dep.deployment_dir, dep.name)
        self.hashes = HashCache(dep.layout.hash_cache)
        self.sources: dict[str, tuple[Path, ...]] = {}
        self.shared: tuple[Path, ...] = ()

    def _timed(self, stage: str, t0: float) -> float:
        """Add the wall time since ``t0`` to the stage's; returns the time it ended at."""
        now = time.perf_counter()
        self.summary.stage_s[stage] = self.summary.stage_s.get(stage, 0.0) + now - t0
        return now

    def _declared(self, stage: Stage, ctx: StageContext, written: Sequence[Path]) -> list[Path]:
        """The stage's declared outputs; a warning names what it wrote beyond them (a change to
        those files would not make it stale)."""
        declared = stage.outputs(ctx)
        extra = sorted(set(map(Path, written)) - set(map(Path, declared)))
        if extra:
            log.warning("%s %s%s wrote %s, which its outputs() does not declare: the manifest does not track "
                        "them; declare them in the stage", self.dep.name, stage.name,
                        f" {ctx.mission}" if ctx.mission else "", ", ".join(map(str, extra[:5])))
        return declared

    def deployment_stage(self, stage: Stage, sources: tuple[Path, ...] = (), *, announce: bool = True) -> bool:
        """Run a deployment-level stage in this process unless fresh; False when it failed.
        ``announce``: its console line (one per stage; off for the second half of a stage)."""
        t0 = time.perf_counter()
        ctx = StageContext(self.dep, None, sources, fan_out=self.executor.map)
        planned = self.manifest.plan(stage.name, stage.inputs(ctx), stage.params(ctx), self.hashes)
        if self.manifest.fresh(None, stage.name, planned, self.hashes, check_content=stage.check_content):
            self.summary.skipped.setdefault(stage.name, []).append(DEPLOYMENT)
            if announce:
                console("%s %s: up to date", self.dep.name, stage.name)
            return True
        log.info("%s: %s", self.dep.name, stage.name)
        error = ""
        written: tuple[Path, ...] = ()
        t_wait = time.perf_counter()
        try:
            with IN_PROCESS:  # one piece of the driver's own work at a time (matplotlib, HDF5)
                t0 += time.perf_counter() - t_wait  # waiting for another deployment's is not this stage's time
                written = stage.run(ctx).outputs
        except Exception as exc:  # reported in the summary; the other deployments still run
            error = stages.describe(exc)
            trace_log.info("%s %s failed:\n%s", self.dep.name, stage.name, traceback.format_exc())
        outputs = [] if error else self._declared(stage, ctx, written)
        self.manifest.record(None, stage.name, planned, outputs, self.hashes, seconds=time.perf_counter() - t0,
                             error=error)
        self.hashes.save()
        self._timed(stage.name, t0)
        if error:
            self.summary.failed[DEPLOYMENT] = "; ".join(filter(None, [self.summary.failed.get(DEPLOYMENT),
                                                                      f"{stage.name}: {error}"]))
            log.error("%s %s FAILED: %s (traceback in %s)", self.dep.name, stage.name, first_line(error),
                      self.summary.log_path)
            return False
        self.summary.ran.setdefault(stage.name, []).append(DEPLOYMENT)
        if announce:
            console("%s %s: done (%.1f s)", self.dep.name, stage.name, time.perf_counter() - t0)
        return True

    def mission_chain(self, chain: list[Stage], ok: dict[str, list[str]]) -> None:
        """Run a chain of mission stages (:func:`pipeline.run.registry.steps`) for the missions
        that are stale: a mission goes on to its next stage as soon as it finished the one
        before, with no barrier between the stages, so no worker waits for the slowest mission
        of a stage. Sets ``ok[stage]`` to the missions now up to date. A stage's time in the
        summary is the wall time from the end of the chain's stage that finished before it to
        the end of its own last task (the stages' times add up to the chain's)."""
        t0 = time.perf_counter()
        names = [stage.name for stage in chain]
        allowed = {stage.name: set(self._candidates(stage, ok)) for stage in chain}  # as far as stages before tell
        within = {stage.name: [a for a in registry.ancestors(stage) if a in names] for stage in chain}
        good: dict[str, set[str]] = {n: set() for n in names}
        todo = {n: set(allowed[n]) for n in names}  # missions whose outcome at the stage is not known yet
        counts = {n: [0, 0, 0] for n in names}  # tasks run, up to date, failed
        last = [t0]  # when the chain's last stage to finish finished

        def settle(k: int, m: str) -> None:
            """Mission ``m``'s outcome at stage ``k`` is known: a stage with every outcome known is done."""
            stage = chain[k]
            if m not in todo[stage.name]:
                return
            todo[stage.name].discard(m)
            if todo[stage.name]:
                return
            n_run, n_fresh, n_bad = counts[stage.name]
            now = self._timed(stage.name, last[0]) if n_run else time.perf_counter()
            console("%s %s: %d mission(s) run, %d up to date%s (%.1f s)", self.dep.name, stage.name, n_run - n_bad,
                    n_fresh, f", {n_bad} FAILED" if n_bad else "", now - last[0] if n_run else 0.0)
            last[0] = now

        def next_task(m: str, k: int) -> list[tuple[int, StageContext, Any]]:
            """The first stage from ``k`` on that mission ``m`` must run (none when the rest of
            the chain is up to date or not for it)."""
            for k in range(k, len(chain)):
                stage = chain[k]
                if m not in allowed[stage.name]:
                    continue
                if not all(m in good[a] for a in within[stage.name]):  # an earlier stage failed it
                    settle(k, m)
                    continue
                ctx = StageContext(self.dep, m, self.sources.get(m, ()))
                planned = self.manifest.plan(stage.name, stage.inputs(ctx), stage.params(ctx), self.hashes)
                if self.manifest.fresh(m, stage.name, planned, self.hashes, check_content=stage.check_content):
                    self.summary.skipped.setdefault(stage.name, []).append(m)
                    good[stage.name].add(m)
                    counts[stage.name][1] += 1
                    settle(k, m)
                    continue
                return [(k, ctx, planned)]
            return []

        def submit(tasks: list[tuple[int, StageContext, Any]]) -> dict:
            futures = self.executor.submit_all(stages.run_task, [(chain[k], ctx) for k, ctx, _ in tasks])
            return dict(zip(futures, tasks))

        with self.executor.holding():  # no recycling of the cluster under these futures
            pending = submit([t for m in self.summary.missions for t in next_task(m, 0)])
            # progress over an endless iterator, advanced by one per finished task
            bar = progress(iter(int, 1), desc=f"{self.dep.name} {'+'.join(names)}",
                           total=sum(len(v) for v in todo.values()), unit="tasks")
            while pending:
                added = {}
                for fut in self.executor.as_completed(list(pending)):
                    k, ctx, planned = pending.pop(getattr(fut, "future", fut))  # a lost task names its future
                    stage, m = chain[k], ctx.mission
                    try:
                        res: stages.TaskResult = fut.result()
                    except Exception as exc:  # the worker died or could not run the task
                        res = stages.TaskResult(stage.name, m, 0.0, error=stages.describe(exc))
                    if hasattr(fut, "release"):  # dask: the cluster may forget the task now
                        fut.release()
                    outputs = self._declared(stage, ctx, res.outputs) if res.ok else []
                    self.manifest.record(m, stage.name, planned, outputs, self.hashes, seconds=res.seconds,
                                         error=res.error, info=res.info)
                    counts[stage.name][0] += 1
                    next(bar)
                    if res.ok:
                        self.summary.ran.setdefault(stage.name, []).append(m)
                        good[stage.name].add(m)
                    else:
                        counts[stage.name][2] += 1
                        self.summary.failed[m] = f"{stage.name}: {res.error}"
                        log.error("%s %s %s FAILED: %s (traceback in %s)", self.dep.name, m, stage.name,
                                  first_line(res.error), self.summary.log_path)
                        if res.trace:
                            trace_log.info("%s %s %s failed:\n%s", self.dep.name, m, stage.name, res.trace)
                    settle(k, m)
                    added = submit(next_task(m, k + 1))
                    if added:  # wait again, for these too
                        break
                pending.update(added)
            getattr(bar, "close", lambda: None)()
        self.hashes.save()
        if any(n_run for n_run, _, _ in counts.values()):
            self.executor.recycle()  # memory stays bounded by the largest mission, not their number
        for stage in chain:
            ok[stage.name] = [m for m in self.summary.missions if m in good[stage.name]]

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
        from pipeline.ingest.files import DEPLOYMENT_KEY, UNASSIGNED, glider_of, previous_missions

        t0 = time.perf_counter()
        groups = group_by_mission(list(self.dep.archive), cache_dirs=list(self.dep.cache_dirs))
        self.shared = tuple(sorted(set(groups.pop(DEPLOYMENT_KEY, [])) | set(groups.pop(UNASSIGNED, []))))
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

    def _candidates(self, stage: Stage, ok: dict[str, list[str]]) -> list[str]:
        """The missions a mission stage runs for: those every mission stage before it (its
        ancestors through ``after``) that ``ok`` has an entry for succeeded for, and that the
        stage applies to."""
        ancestors = registry.ancestors(stage)
        chosen = [m for m in self.summary.missions if all(m in ok[a] for a in ancestors if a in ok)]
        applies = [m for m in chosen if stage.applies(StageContext(self.dep, m))]
        for m in sorted(set(chosen) - set(applies)):
            log.warning("%s %s: %s does not apply to it (for fetch: no segments); it and the stages after it "
                        "skip the mission", self.dep.name, m, stage.name)
        if len(applies) < len(chosen):
            console("%s: %d of %d missions skip %s and the stages after it (for fetch: no segment)", self.dep.name,
                    len(chosen) - len(applies), len(chosen), stage.name)
        return applies

    def run(self) -> None:
        s = self.summary
        ok: dict[str, list[str]] = {}  # mission stage -> the missions now up to date
        discovered = False
        for step in registry.steps():
            if isinstance(step, Stage):  # a deployment stage
                if not step.applies(StageContext(self.dep)):
                    continue
                if not self.deployment_stage(step) and step.required:
                    return
                continue
            if not discovered:
                self.dep.layout.remove_legacy()  # an older version's tree would mix schemas in replay/
                s.missions, discovered = self.missions(), True
            self.mission_chain(step, ok)
            for stage in step:
                if stage.shared:  # a failure is reported; the missions go on
                    self.deployment_stage(stage, self.shared, announce=False)
        for m in s.missions_skipped():
            log.info("%s %s: nothing to do", self.dep.name, m)
        lay = self.dep.layout
        s.segments, s.rejects = stages.num_rows(lay.table(SEGMENTS)), stages.num_rows(lay.table(REJECTS))


def run_one(dep: Deployment, executor: Executor, missions: Collection[str] | None = None,
            lock_wait_s: float = 0.0, strict: bool = True) -> DeploymentSummary:
    """Run one loaded deployment under its lock; never raises a PipelineError (it is summarised).
    ``strict``: a ``missions`` id not in the archive is an error (else it is ignored: several
    deployments run, each takes the ids it has)."""
    summary = DeploymentSummary(dep.name, str(dep.descriptor), log_path=str(dep.layout.run_log))
    try:
        with deployment_lock(dep.deployment_dir, wait_s=lock_wait_s), run_log(dep.layout.run_log):
            log.info("run of %s (%s) starts", dep.name, dep.descriptor)
            for folder in (dep.deployment_dir, dep.generated_dir if dep.simulate else None):
                stale = remove_stale_tmp(folder) if folder else []
                if stale:
                    log.warning("%s: removed %d temporary file(s) an interrupted run left under %s",
                                dep.name, len(stale), folder)
            _DeploymentRun(dep, executor, missions, summary, strict).run()
    except PipelineError as exc:
        summary.error = str(exc)
        log.error("%s FAILED: %s", dep.name, first_line(str(exc)))
    return summary


def run(descriptors: Sequence[Path | Deployment], out: Path | None = None, scheduler: str | None = None,
        missions: Collection[str] | None = None, *, lock_wait_s: float = 0.0,
        n_workers: int | None = None, dashboard: bool = False, deployments_at_once: int | None = None) -> RunSummary:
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
    dashboard : bool
        Serve the ``local`` cluster's dask dashboard (on 127.0.0.1:8787; default: none).
    deployments_at_once : int, optional
        Deployments worked on at once, on a dask cluster (default
        :data:`pipeline.run.executor.DEPLOYMENTS_AT_ONCE`, one; more keep a large cluster busy).

    Returns
    -------
    RunSummary
        One :class:`DeploymentSummary` per descriptor; ``ok`` is False when anything failed.
    """
    t0 = time.perf_counter()
    registry.clear_versions()  # the source may have changed since this process last ran
    summary = RunSummary()
    items: list[Path | Deployment] = []
    for d in descriptors:
        try:
            items += [d] if isinstance(d, Deployment) else find_descriptors([Path(d)])
        except PipelineError as exc:
            summary.deployments.append(DeploymentSummary(Path(d).stem, str(d), error=str(exc)))
    with Executor(scheduler, n_workers, dashboard=dashboard) as executor:
        one = _OneDeployment(executor, out, missions, lock_wait_s, strict=len(items) == 1)
        at_once = min(executor.deployments_at_once(deployments_at_once), len(items)) or 1
        pool = cf.ThreadPoolExecutor(at_once, thread_name_prefix="deployment")
        try:
            summary.deployments += pool.map(one, items)  # in the descriptors' order
        except BaseException:  # Ctrl-C: the deployments running stop at their next task or stage
            executor.close()
            raise
        finally:
            pool.shutdown(wait=True, cancel_futures=True)
    summary.seconds = time.perf_counter() - t0
    return summary


@dataclass
class _OneDeployment:
    """Load and run one descriptor (several at once, in driver threads: ``run``). Two
    descriptors writing one folder (the deployment's, or the archive simulated for a seed) run
    one after the other."""

    executor: Executor
    out: Path | None
    missions: Collection[str] | None
    lock_wait_s: float
    strict: bool
    _folders: dict[Path, threading.Lock] = field(default_factory=dict, init=False)
    _guard: threading.Lock = field(default_factory=threading.Lock, init=False)

    def __call__(self, item: Path | Deployment) -> DeploymentSummary:
        try:
            dep = item if isinstance(item, Deployment) else load_descriptor(item)
        except PipelineError as exc:
            return DeploymentSummary(Path(item).stem, str(item), error=str(exc))
        if self.out is not None:
            dep = dep.with_output(Path(self.out))
        # its folder, and the generated inputs it shares with other simulated deployments of its
        # seed: run_one clears both of an interrupted run's temporary files
        folders = sorted({dep.deployment_dir.resolve(), *([dep.generated_dir.resolve()] if dep.simulate else [])})
        with self._guard:
            locks = [self._folders.setdefault(f, threading.Lock()) for f in folders]
        with contextlib.ExitStack() as held:
            for lock in locks:  # in one order: no two threads wait on each other
                held.enter_context(lock)
            summary = run_one(dep, self.executor, self.missions, self.lock_wait_s, strict=self.strict)
        # the next deployment's peak is its own, not the sum of all: the driver hands back the
        # heap a report's figures or lone tasks left, the workers their caches (once no other
        # deployment holds tasks on them)
        with IN_PROCESS:
            released_rss()
        self.executor.recycle(release=True)
        return summary

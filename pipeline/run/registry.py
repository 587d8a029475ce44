"""The stage registry: every stage of the driver declared once.

A :class:`Stage` names what it depends on (other stages), reads (``inputs``), is parameterised
by (``params``) and writes (``outputs``, paths of :class:`pipeline.layout.DeploymentLayout`),
whether it runs per mission or once per deployment, and its run function. Every hook takes one
:class:`StageContext`; ``run`` returns a :class:`StageResult`. The driver runs the stages in
the topological order of their ``after`` (registration order among equals); the manifest's code
version and tool versions of a stage are derived from the imports of its run function
(:mod:`pipeline.codegraph`).

The built-in stages are declared in :mod:`pipeline.run.stages`; a new stage is one module that
calls :func:`register` (``docs/architecture.md``, "How to add a stage").
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pipeline.errors import ConfigError
from pipeline import codegraph
from pipeline.types import StageScope

if TYPE_CHECKING:
    from pipeline.layout import DeploymentLayout
    from pipeline.run.catalog import Deployment


def serial_map(fn: Callable, calls: list[tuple]) -> list:
    """``[fn(*args) for args in calls]``: :attr:`StageContext.fan_out` without workers."""
    return [fn(*args) for args in calls]


@dataclass(frozen=True)
class StageContext:
    """What one run of a stage is about: the deployment, the mission (None for a deployment-level
    run) and the archive files it reads (ingest's sources; empty for the other stages).
    ``fan_out(fn, calls)`` returns ``[fn(*args) for args in calls]``: a deployment-level stage
    (run in the driver) hands independent pieces of its work to it, which the driver spreads
    over the run's workers (:meth:`pipeline.run.executor.Executor.map`; in this process when
    there are none); ``fn`` and its arguments must pickle."""

    dep: Deployment
    mission: str | None = None
    sources: tuple[Path, ...] = ()
    fan_out: Callable[[Callable, list[tuple]], list] = field(default=serial_map, compare=False, repr=False)

    @property
    def layout(self) -> DeploymentLayout:
        return self.dep.layout


@dataclass(frozen=True)
class StageResult:
    """What one run of a stage did: the files it wrote (the driver warns about any its ``outputs``
    hook does not declare: the manifest would not see them change) and counts for the manifest's
    ``info`` (``{"segments": 12}``)."""

    outputs: tuple[Path, ...] = ()
    counts: dict[str, Any] = field(default_factory=dict)


def _no_params(ctx: StageContext) -> dict[str, Any]:
    return {}


def _always(ctx: StageContext) -> bool:
    return True


@dataclass(frozen=True)
class Stage:
    """One stage of the driver.

    Attributes
    ----------
    name : str
        Its name in the manifest, the run's summary and ``glider-replay run --help``.
    scope : {"mission", "deployment"}
        ``mission``: one task per mission (on the executor); ``deployment``: once, in the driver.
    run : callable
        ``run(ctx) -> StageResult``; raises a :class:`pipeline.errors.PipelineError` on failure.
    inputs : callable
        ``inputs(ctx) -> list[Path]``: the files whose contents decide its outputs.
    outputs : callable
        ``outputs(ctx) -> list[Path]``: the files it wrote, found at their layout paths.
    params : callable
        ``params(ctx) -> dict``: its parameters that are not files (JSON-serialisable).
    after : tuple of str
        The stages it needs first. A mission stage runs for the missions every mission stage of
        ``after`` succeeded for.
    applies : callable
        ``applies(ctx) -> bool``: whether it runs at all (a deployment stage) or for this mission.
    required : bool
        A deployment stage whose failure stops the deployment's later stages.
    shared : bool
        A mission stage that also runs once for the deployment's files of no mission.
    check_content : bool
        Its outputs are checked by content (else by presence) when deciding it is fresh.
    tools : tuple of str
        Distributions it uses other than through imports (a program it runs).
    code : callable
        ``code() -> list of module names`` whose code it also runs (the registered export
        writers' modules); their import closures join its code version.
    summary : str
        One line for ``--help``.
    """

    name: str
    scope: StageScope
    run: Callable[[StageContext], StageResult]
    inputs: Callable[[StageContext], list[Path]]
    outputs: Callable[[StageContext], list[Path]]
    params: Callable[[StageContext], dict[str, Any]] = _no_params
    after: tuple[str, ...] = ()
    applies: Callable[[StageContext], bool] = _always
    required: bool = False
    shared: bool = False
    check_content: bool = True
    tools: tuple[str, ...] = ()
    code: Callable[[], list[str]] = list
    summary: str = ""


_STAGES: dict[str, Stage] = {}


def register(stage: Stage) -> Stage:
    """Add ``stage`` to the registry (replacing a stage of the same name); returns it."""
    _STAGES[stage.name] = stage
    clear_versions()
    return stage


def unregister(name: str) -> None:
    """Remove a stage (a stage a test registered, when the test ends)."""
    _STAGES.pop(name, None)
    clear_versions()


def _registered() -> dict[str, Stage]:
    import pipeline.run.stages  # noqa: F401  (registers the built-in stages)

    return _STAGES


def get(name: str) -> Stage:
    """The stage called ``name``; :class:`ConfigError` naming the known stages otherwise."""
    stages = _registered()
    if name not in stages:
        raise ConfigError(f"unknown stage {name!r} (stages: {', '.join(stages)})")
    return stages[name]


def ordered() -> list[Stage]:
    """Every stage in the topological order of ``after`` (registration order among stages
    whose dependencies are all placed)."""
    stages = _registered()
    for s in stages.values():
        unknown = [a for a in s.after if a not in stages]
        if unknown:
            raise ConfigError(f"stage {s.name!r}: after {unknown} are not registered stages "
                              f"(stages: {', '.join(stages)})")
    placed: list[Stage] = []
    done: set[str] = set()
    while len(placed) < len(stages):
        ready = [s for s in stages.values() if s.name not in done and set(s.after) <= done]
        if not ready:
            cycle = sorted(set(stages) - done)
            raise ConfigError(f"stages {cycle} depend on each other in a cycle: fix their `after`")
        placed.append(ready[0])
        done.add(ready[0].name)
    return placed


def ancestors(stage: Stage) -> set[str]:
    """The stages ``stage`` comes after, directly or through theirs."""
    found, todo = set(), list(stage.after)
    while todo:
        name = todo.pop()
        if name not in found:
            found.add(name)
            todo += get(name).after
    return found


def steps(stages: Sequence[Stage] | None = None) -> list[Stage | list[Stage]]:
    """The driver's steps (default: over :func:`ordered`): a deployment stage alone, or a chain of
    mission stages, which the driver runs without a barrier between them (a mission goes on to
    its next stage of the chain as soon as it finished the one before).

    A mission stage joins the open chain when every deployment stage it comes after has run
    before the chain; the deployment stages ordered among the chain's stages run after it (the
    built-in stages: [simulate], [ingest], aggregate, forecast, [fetch, replay, export, verify],
    report, og1). A ``shared`` stage ends its chain: its run for the files of no mission comes
    right after its missions'."""
    stages = ordered() if stages is None else list(stages)
    out: list[Stage | list[Stage]] = []
    chain: list[Stage] = []
    waiting: list[Stage] = []  # deployment stages ordered among the open chain's
    run: set[str] = set()  # the deployment stages of the steps so far

    def close() -> None:
        nonlocal chain, waiting
        if chain:
            out.append(chain)
        out.extend(waiting)
        run.update(w.name for w in waiting)
        chain, waiting = [], []

    for stage in stages:
        if stage.scope == "deployment":
            if chain:
                waiting.append(stage)
            else:
                out.append(stage)
                run.add(stage.name)
            continue
        needs = {a for a in ancestors(stage) if get(a).scope == "deployment"}
        if not chain or not needs <= run:
            close()
        chain.append(stage)
        if stage.shared:
            close()
    close()
    return out


def names() -> list[str]:
    """The stage names in the driver's order."""
    return [s.name for s in ordered()]


def _roots(stage: Stage) -> list[Callable | str]:
    return [stage.run, *stage.code()]


@functools.cache
def code_version(name: str) -> str:
    """SHA-256 of the source the stage's run function reaches (:mod:`pipeline.codegraph`)."""
    return codegraph.code_digest(_roots(get(name)))


@functools.cache
def tool_versions(name: str) -> dict[str, str]:
    """Installed versions of the distributions the stage imports or declares (``"absent"`` when
    not installed)."""
    stage = get(name)
    return codegraph.tools(_roots(stage), stage.tools)


def clear_versions() -> None:
    """Forget the computed versions (the source may have changed since they were computed)."""
    code_version.cache_clear()
    tool_versions.cache_clear()
    codegraph.clear()


def describe() -> str:
    """``name (scope, after ...): summary`` per stage, in order (for ``--help``)."""
    lines = []
    for s in ordered():
        after = f", after {', '.join(s.after)}" if s.after else ""
        lines.append(f"{s.name} ({s.scope}{after}): {s.summary}".rstrip(": "))
    return "; ".join(lines)

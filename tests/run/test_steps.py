"""The driver's steps (``pipeline.run.registry.steps``): deployment stages alone, mission stages in
chains without a barrier between them, so a mission goes on to its next stage while another
mission is still in the stage before."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from pipeline.io import read_json, write_json
from pipeline.run import registry, run
from pipeline.run.registry import Stage, StageContext, StageResult
from tests.run.test_driver import DESCRIPTOR, SCENARIO


def _names(steps) -> list:
    return [[s.name for s in step] if isinstance(step, list) else step.name for step in steps]


def test_built_in_steps():
    assert _names(registry.steps()) == ["simulate", ["ingest"], "aggregate", "forecast",
                                        ["fetch", "replay", "export", "verify"], "report", "og1"]


def _stage(name: str, scope: str, after: tuple[str, ...] = (), shared: bool = False) -> Stage:
    return Stage(name, scope, lambda ctx: StageResult(()), inputs=lambda ctx: [], outputs=lambda ctx: [],
                 after=after, shared=shared)


def test_a_chain_ends_where_a_mission_stage_needs_a_deployment_stage_or_at_a_shared_stage():
    toys = [_stage("t_a", "mission"), _stage("t_b", "mission", ("t_a",)), _stage("t_d", "deployment", ("t_b",)),
            _stage("t_c", "mission", ("t_b",)), _stage("t_e", "mission", ("t_d",)),
            _stage("t_s", "mission", ("t_e",), shared=True), _stage("t_f", "mission", ("t_s",))]
    for s in toys:
        registry.register(s)
    try:
        # t_c needs no deployment stage: it joins [t_a, t_b]; t_d waits for the chain; t_e needs t_d
        assert _names(registry.steps(toys)) == [["t_a", "t_b", "t_c"], "t_d", ["t_e", "t_s"], ["t_f"]]
    finally:
        for s in toys:
            registry.unregister(s.name)


def _stamp(ctx: StageContext, stage: str) -> Path:
    return ctx.layout.stage_file(stage, ctx.mission, ".json")


def _waits(ctx: StageContext) -> StageResult:
    start = time.time()
    if ctx.mission == sorted(ctx.layout.ingested_missions())[0]:
        time.sleep(3.0)  # the first mission is slow at this stage
    return StageResult((write_json({"start": start, "end": time.time()}, _stamp(ctx, "t_wait")),))


def _then(ctx: StageContext) -> StageResult:
    return StageResult((write_json({"start": time.time()}, _stamp(ctx, "t_then")),))


@pytest.fixture
def chained():
    stages = [Stage("t_wait", "mission", _waits, after=("verify",), inputs=lambda ctx: [],
                    outputs=lambda ctx: [p for p in [_stamp(ctx, "t_wait")] if p.is_file()]),
              Stage("t_then", "mission", _then, after=("t_wait",), inputs=lambda ctx: [],
                    outputs=lambda ctx: [p for p in [_stamp(ctx, "t_then")] if p.is_file()])]
    for s in stages:
        registry.register(s)
    yield
    for s in stages:
        registry.unregister(s.name)


@pytest.mark.parametrize("scheduler", ["local", "threads"])
def test_a_mission_goes_on_to_its_next_stage_while_another_is_still_in_the_stage_before(tmp_path, chained, scheduler):
    (tmp_path / "tiny.toml").write_text(SCENARIO)
    (tmp_path / "desc.toml").write_text(DESCRIPTOR)
    s = run([tmp_path / "desc.toml"], scheduler=scheduler, n_workers=2)
    assert s.ok, s.render()
    dep = tmp_path / "out" / "tiny"
    missions = sorted(p.stem for p in (dep / "t_wait").glob("*.json"))
    assert len(missions) == 4
    slow = read_json(dep / "t_wait" / f"{missions[0]}.json")
    then = [read_json(dep / "t_then" / f"{m}.json")["start"] for m in missions[1:]]
    assert min(then) < slow["end"] - 1.0, (slow, then)  # no barrier between t_wait and t_then
    assert s.deployments[0].stage_s["t_then"] < 2.0  # its time: beyond t_wait's last task

"""The extension points of the driver: a toy stage (``tests/run/toy_stage.py``) and a toy export
format (``tests/export/toy_format.py``), each one module outside the package plus its
registration call here, run in ``pipeline.run.run``, cache, re-run incrementally and appear in
``--help``; the package itself never names them."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from bench.run import perturb_fix
from pipeline.cli import build_parser
from pipeline.export import formats
from pipeline.io import read_json
from pipeline.run import registry, run
from pipeline.codegraph import PACKAGE, code_files
from tests.export import toy_format
from tests.run import toy_stage
from tests.run.test_driver import DESCRIPTOR, SCENARIO, mission_files, ran


@pytest.fixture(scope="module")
def tiny(tmp_path_factory) -> Path:
    """A clean run of the driver test's tiny deployment, before the toys are registered."""
    root = tmp_path_factory.mktemp("toys")
    (root / "tiny.toml").write_text(SCENARIO)
    (root / "desc.toml").write_text(DESCRIPTOR)
    s = run([root / "desc.toml"], scheduler="sync")
    assert s.ok, s.render()
    return root


@pytest.fixture
def toys():
    """The registration calls: the only change the toys need."""
    registry.register(toy_stage.STAGE)
    formats.register(toy_format.FORMAT)
    yield
    registry.unregister(toy_stage.NAME)
    formats.unregister(toy_format.FORMAT.name)


def test_the_toys_live_outside_the_package_which_never_names_them():
    for module in (toy_stage, toy_format):
        assert not Path(module.__file__).resolve().is_relative_to(PACKAGE)
    for src in PACKAGE.rglob("*.py"):
        text = src.read_text()
        assert toy_stage.NAME not in text and toy_format.FORMAT.name not in text, src


def test_toy_stage_and_format_run_cache_rerun_incrementally_and_show_in_help(tiny, toys, capsys):
    dep = tiny / "out" / "tiny"
    missions = sorted(mission_files(tiny))
    # the toy stage runs after replay; the export stage's code now includes the toy writer, so it
    # (and verify) run again; nothing before them does
    assert registry.names().index(toy_stage.NAME) > registry.names().index("replay")
    assert Path(toy_format.__file__).resolve() in code_files([registry.get("export").run, *registry.get("export").code()])
    s = run([tiny / "desc.toml"], scheduler="sync")
    assert s.ok, s.render()
    r = ran(s)
    assert sorted(r[toy_stage.NAME]) == missions and sorted(r["export"]) == missions and sorted(r["verify"]) == missions
    assert not {"ingest", "fetch", "replay", "aggregate"} & set(r), r
    for m in missions:
        doc = read_json(dep / toy_stage.NAME / f"{m}.json")
        assert doc["mission"] == m and doc["segments"] == 3
        csv = (dep / "replays" / f"{m}.aims.csv").read_text().splitlines()
        assert csv[0] == ",".join(toy_format.COLUMNS) and len(csv) == 4
    man = read_json(dep / "manifest.json")["missions"][missions[0]]
    assert list(man[toy_stage.NAME]["outputs"]) == [f"{toy_stage.NAME}/{missions[0]}.json"]
    assert f"replays/{missions[0]}.aims.csv" in man["export"]["outputs"]
    assert f"{missions[0]}.aims.csv" in man["verify"]["info"]["verified"]
    assert "numpy" in man[toy_stage.NAME]["tools"] and len(man[toy_stage.NAME]["code"]) == 64

    s = run([tiny / "desc.toml"], scheduler="sync")  # cached: nothing to do
    assert s.ok and ran(s) == {}, s.render()

    target = missions[1]  # its input changes: the toy re-runs where replay did, only there
    perturb_fix(next(p for p in sorted(mission_files(tiny)[target]) if p.suffix == ".log"))
    s = run([tiny / "desc.toml"], scheduler="sync")
    assert s.ok, s.render()
    r = ran(s)
    assert r["ingest"] == [target] and target in r[toy_stage.NAME] and set(r[toy_stage.NAME]) <= set(r["replay"])
    assert set(s.deployments[0].skipped[toy_stage.NAME]) == set(missions) - set(r[toy_stage.NAME])

    for argv, text in ((["run", "--help"], f"{toy_stage.NAME} (mission, after replay): toy"),
                       (["export", "--help"], toy_format.FORMAT.name)):
        with pytest.raises(SystemExit):
            build_parser().parse_args(argv)
        assert text in " ".join(capsys.readouterr().out.split())


def test_a_toy_export_format_through_the_cli(tiny, toys, tmp_path, capsys):
    from pipeline.cli import main

    dep = tmp_path / "tiny"
    shutil.copytree(tiny / "out" / "tiny", dep)
    mission = sorted(mission_files(tiny))[0]
    assert main(["export", str(dep), "--format", toy_format.FORMAT.name, "--mission", mission]) == 0
    assert capsys.readouterr().out.split() == [str(dep / "replays" / f"{mission}.aims.csv")]
    (dep / "replays" / f"{mission}.aims.csv").write_text("x\n")
    assert main(["verify", str(dep / "replays" / f"{mission}.aims.csv")]) == 1
    assert "expected ['segment_id'" in capsys.readouterr().err


def test_a_stages_code_is_what_its_run_function_reaches():
    def files(stage: str) -> set[str]:
        s = registry.get(stage)
        return {p.relative_to(PACKAGE).as_posix() for p in code_files([s.run, *s.code()]) if p.is_relative_to(PACKAGE)}

    export, replay = files("export"), files("replay")
    assert {"export/stage.py", "export/rerun_writer.py", "export/mcap_writer.py", "export/frames.py"} <= export
    assert {"replay/stage.py", "glider/solver.py", "aiming/base.py"} <= replay
    assert not any(f.startswith("replay/") for f in export) and not any(f.startswith("export/") for f in replay)
    assert not any(f.startswith("run/") and f != "run/stages.py" for f in export | replay)  # not the driver
    assert {"rerun-sdk", "foxglove-sdk"} <= set(registry.tool_versions("export"))
    assert "numba" in registry.tool_versions("replay") and "rerun-sdk" not in registry.tool_versions("replay")

"""One CLI grammar: the mission option, units in flag names, -v/-q anywhere, typo and folder hints."""

from __future__ import annotations

import pytest

from pipeline.cli import _global_flags, _renamed, build_parser, main, missions_of
from pipeline.errors import ConfigError
from pipeline.export import view as view_mod


def _deployment(tmp_path):
    dep = tmp_path / "out" / "demo"
    dep.mkdir(parents=True)
    (dep / "segments.parquet").write_bytes(b"")  # only its presence marks a deployment folder
    return dep


@pytest.mark.parametrize("verb", ["export", "fetch", "replay", "ingest", "run"])
def test_mission_option_is_repeatable_and_takes_comma_lists_in_every_verb(verb, tmp_path):
    dep = _deployment(tmp_path)
    head = {"export": [str(dep)], "fetch": [str(dep), "--ocean", "x"], "replay": [str(dep)],
            "ingest": ["src", "--deployment", "d", "--out", "o"], "run": []}[verb]
    args = build_parser().parse_args([verb, *head, "--mission", "a,b", "--missions", "c"])
    assert missions_of(args) == ["a", "b", "c"]


def test_verbose_and_quiet_anywhere_on_the_line():
    assert _global_flags(["report", "x", "-vv", "-q"]) == (["report", "x"], 2, True)
    assert _global_flags(["-v", "run", "--verbose"]) == (["run"], 2, False)
    assert _global_flags(["run", "--", "-v"]) == (["run", "--", "-v"], 0, False)


def test_old_spellings_still_work_with_a_note(tmp_path, capsys):
    dep = _deployment(tmp_path)
    args = build_parser().parse_args(_renamed(["replay", str(dep), "--speed", "0.3", "--pitch=20"]))
    assert args.speed_mps == 0.3 and args.pitch_deg == 20.0
    err = capsys.readouterr().err
    assert "--speed is deprecated" in err and "use --speed-mps" in err and "use --pitch-deg" in err


def test_a_verb_typo_suggests_the_nearest_verb(capsys):
    assert main(["reprot", "out/demo"]) == 2
    assert "did you mean 'report'?" in capsys.readouterr().err


def test_an_output_root_names_the_deployment_folder_meant(tmp_path, capsys):
    dep = _deployment(tmp_path)
    with pytest.raises(SystemExit) as exc:
        main(["export", str(dep.parent)])
    assert exc.value.code == 2
    assert f"did you mean {dep}?" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["report", str(dep.parent / "demoo")])
    assert f"did you mean {dep}?" in capsys.readouterr().err


def test_view_without_a_display_offers_the_web_viewer(tmp_path, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(view_mod.sys, "platform", "linux")
    with pytest.raises(ConfigError, match=r"add --web to serve Rerun's web viewer on http://127\.0\.0\.1:9090"):
        view_mod.view(tmp_path / "m.rrd")

"""Descriptor loading and validation (pipeline.run.catalog)."""

from __future__ import annotations

from pathlib import Path

import pytest

from pipeline.config import ReplayParams, UkfNoise
from pipeline.errors import ConfigError
from pipeline.run.catalog import ROOT, find_descriptors, load_descriptor

SHARED = (ROOT.parent / "shared").resolve()

GOOD = """
name = "mini"
gliders = ["modena"]
archive = ["archive"]
cache_dirs = ["cac"]
output = "out"
[ocean]
location = "synthetic"
[ocean.synthetic]
field = "uniform"
[replay]
speed_mps = 0.3
pitch_deg = 20
current_correction = "auto"
[ukf]
heading_rms_deg = 2
q_v_mps2_per_s = [1e-7, 2e-7, 3e-7]
"""


def _write(tmp: Path, text: str, name: str = "d.toml") -> Path:
    (tmp / "archive").mkdir(exist_ok=True)
    (tmp / "cac").mkdir(exist_ok=True)
    p = tmp / name
    p.write_text(text)
    return p


def test_good_descriptor_maps_onto_params(tmp_path):
    dep = load_descriptor(_write(tmp_path, GOOD))
    assert dep.name == "mini" and dep.gliders == ("modena",)
    assert dep.archive == ((tmp_path / "archive").resolve(),)
    assert dep.output_dir == (tmp_path / "out").resolve()
    assert dep.deployment_dir == dep.output_dir / "mini"
    assert dep.ocean.location == "synthetic" and dep.ocean.synthetic == {"field": "uniform"}
    assert dep.ocean.name == "mini-ocean"
    assert dep.replay == ReplayParams(speed_mps=0.3, pitch_deg=20.0, current_correction=None,
                                      ukf=UkfNoise(heading_rms_deg=2.0, q_v_mps2_per_s=(1e-7, 2e-7, 3e-7)))
    moved = dep.with_output(tmp_path / "elsewhere")
    assert moved.deployment_dir == (tmp_path / "elsewhere" / "mini").resolve()
    assert moved.ocean_cache == (tmp_path / "elsewhere" / "_cache" / "ocean").resolve()


@pytest.mark.parametrize("change, key, words", [
    ('\nbogus = 1\n', "'bogus'", "unknown key"),
    ('[replay]\nspeed = 1\n', "'replay.speed'", "unknown key"),
    ('[replay]\nspeed_mps = "fast"\n', "'replay.speed_mps'", "expected float"),
    ('[replay]\nspeed_mps = -1\n', "replay.speed_mps", "> 0"),
    ('[replay]\nuse_measured_depth = 1\n', "'replay.use_measured_depth'", "true or false"),
    ('[ukf]\nq_v_mps2_per_s = [1, 2]\n', "'ukf.q_v_mps2_per_s'", "3 numbers"),
    ('[ocean]\nlocation = "ftp"\n', "'ocean.location'", "expected one of"),
    ('[ocean]\nlocation = "file"\npath = "nope.nc"\n', "'ocean.path'", "does not exist"),
])
def test_bad_values_name_file_key_and_expectation(tmp_path, change, key, words):
    base = 'name = "x"\narchive = "archive"\n'
    ocean = '' if "[ocean]" in change else '[ocean]\nlocation = "synthetic"\n'
    p = _write(tmp_path, base + (change if change.startswith("\n") else "") + ocean
               + ("" if change.startswith("\n") else change))
    with pytest.raises(ConfigError) as err:
        load_descriptor(p)
    msg = str(err.value)
    assert str(p) in msg and key in msg and words in msg, msg


def test_missing_and_escaping_paths(tmp_path):
    ocean = '[ocean]\nlocation = "synthetic"\n'
    with pytest.raises(ConfigError, match=r"key 'archive\[0\]'.*does not exist"):
        load_descriptor(_write(tmp_path, f'name = "x"\narchive = ["missing"]\n{ocean}'))
    # archives are read from anywhere the user names (the README's absolute /data/... example)
    assert load_descriptor(_write(tmp_path, f'name = "x"\narchive = ["/etc"]\n{ocean}')).archive == (Path("/etc"),)
    with pytest.raises(ConfigError, match="key 'output'.*outside the allowed roots"):  # never write into ../shared
        load_descriptor(_write(tmp_path, f'name = "x"\narchive = "archive"\noutput = "{SHARED}/out"\n{ocean}'))
    with pytest.raises(ConfigError, match="key 'archive'.*missing"):
        load_descriptor(_write(tmp_path, f'name = "x"\n{ocean}'))
    with pytest.raises(ConfigError, match="key 'name'"):
        load_descriptor(_write(tmp_path, f'name = "../up"\narchive = "archive"\n{ocean}'))
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_descriptor(_write(tmp_path, 'name = "x\n'))
    with pytest.raises(ConfigError, match="descriptor not found"):
        load_descriptor(tmp_path / "none.toml")


def test_output_overlapping_an_input_is_refused(tmp_path):
    ocean = '[ocean]\nlocation = "synthetic"\n'
    (tmp_path / "archive" / "sub").mkdir(parents=True)
    with pytest.raises(ConfigError, match="output .* overlaps the input"):  # outputs inside the archive
        load_descriptor(_write(tmp_path, f'name = "x"\narchive = "archive"\noutput = "archive/sub"\n{ocean}'))
    (tmp_path / "out" / "x" / "a").mkdir(parents=True)
    with pytest.raises(ConfigError, match="overlaps the input"):  # the archive inside the deployment's folder
        load_descriptor(_write(tmp_path, f'name = "x"\narchive = "out/x/a"\noutput = "out"\n{ocean}'))
    (tmp_path / "link").symlink_to(tmp_path / "archive")  # through a link: resolved first
    with pytest.raises(ConfigError, match="overlaps the input"):
        load_descriptor(_write(tmp_path, f'name = "x"\narchive = "link"\noutput = "archive"\n{ocean}'))
    dep = load_descriptor(_write(tmp_path, f'name = "x"\narchive = "archive"\noutput = "out"\n{ocean}'))
    with pytest.raises(ConfigError, match="overlaps the input"):  # --out is checked as well
        dep.with_output(tmp_path / "archive")
    with pytest.raises(ConfigError, match="key 'ocean_cache_dir'.*outside the allowed roots"):
        load_descriptor(_write(tmp_path, f'name = "x"\narchive = "archive"\noutput = "out"\n'
                                         f'ocean_cache_dir = "elsewhere"\n{ocean}'))


def test_find_descriptors(tmp_path):
    a, b = _write(tmp_path, GOOD, "b.toml"), _write(tmp_path, GOOD, "a.toml")
    assert find_descriptors([tmp_path]) == [b, a]
    with pytest.raises(ConfigError, match="no .*toml"):
        find_descriptors([tmp_path / "archive"])


def test_catalog_descriptors_load():
    """Every descriptor shipped in the catalog validates (the demo needs the simulator's scenario)."""
    paths = sorted((ROOT / "catalog").glob("*/*.toml"))
    paths = [p for p in paths if p.parent.name in ("deployments", "shared")]
    assert any(p.name == "demo.toml" for p in paths)
    for p in paths:
        if p.name == "demo.toml" and not (ROOT / "catalog" / "scenarios" / "demo.toml").exists():
            continue
        dep = load_descriptor(p)
        assert dep.archive and dep.ocean.location in ("glob", "synthetic", "file")


def test_ocean_templates_resolve_and_are_read_anywhere(tmp_path):
    def load(path: str):
        return load_descriptor(_write(tmp_path, f'name = "x"\narchive = "archive"\n[ocean]\nlocation = "template"\n'
                                                f'path = "{path}"\n'))

    assert load("m/scb_{time:%Y%m%d%H}.nc").ocean.path == str(tmp_path.resolve() / "m" / "scb_{time:%Y%m%d%H}.nc")
    assert load("https://h/scb_{time:%Y%m%d%H}.nc").ocean.path == "https://h/scb_{time:%Y%m%d%H}.nc"
    assert load("/etc/scb_{time:%Y%m%d%H}.nc").ocean.path == "/etc/scb_{time:%Y%m%d%H}.nc"  # read anywhere


def test_report_pairs_map_onto_params_and_the_report_stage(tmp_path):
    from pipeline.run.registry import StageContext, get

    def params(stage, dep):
        return get(stage).params(StageContext(dep))

    dep = load_descriptor(_write(tmp_path, GOOD + '[report]\npairs = [["tidal", "glider"], ["fleet", "persistence"]]\n'))
    assert dep.report.pairs == (("tidal", "glider"), ("fleet", "persistence"))
    plain = load_descriptor(_write(tmp_path, GOOD, "plain.toml"))
    assert plain.report.pairs == ()
    # the report stage's parameters (its manifest key) change with the pairs: a changed list re-runs it
    assert params("report", dep)["report"] == {"pairs": [["tidal", "glider"], ["fleet", "persistence"]]}
    assert params("report", dep) != params("report", plain)


@pytest.mark.parametrize("report, key, words", [
    ('pairs = [["tidal", "glidr"]]', "report.pairs[0]", "'glidr' is no registered aiming method"),
    ('pairs = [["tidal", "glider"], ["ocean"]]', "'report.pairs[1]'", "expected a pair of method names"),
    ('pairs = "tidal"', "'report.pairs'", "expected a list"),
    ('pair = []', "'report.pair'", "unknown key"),
])
def test_bad_report_pairs_name_file_and_key(tmp_path, report, key, words):
    p = _write(tmp_path, GOOD + f"[report]\n{report}\n")
    with pytest.raises(ConfigError) as err:
        load_descriptor(p)
    msg = str(err.value)
    assert str(p) in msg and key in msg and words in msg, msg

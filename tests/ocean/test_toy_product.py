"""A new ocean product is one module plus its registration (issue 20): the toy product of
tests/ocean/toy_product.py opens, is detected, fetches into the cache through the normal fetch
path, re-fetches nothing when nothing changed and only the changed mission when one did, and is
listed by the CLI's --kind."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pipeline import io
from pipeline.cli import build_parser
from pipeline.config import OceanSourceSpec
from pipeline.errors import ConfigError
from pipeline.ocean import fetch, open_fetched, open_reader, product
from pipeline.ocean.base import OK
from pipeline.schema import SEGMENTS
from tests.ocean import toy_product

T0 = pd.Timestamp("2009-11-19T06:00", tz="UTC")


@pytest.fixture()
def registered(monkeypatch):
    monkeypatch.setattr(product, "_REGISTRY", dict(product._REGISTRY))  # undone after the test
    product.register(toy_product.PRODUCT)


def _mission(dep, mission: str, lat0: float) -> None:
    rows = []
    for k in range(2):
        t = T0 + pd.Timedelta(hours=2 * k)
        rows.append({"deployment": "dep", "glider": "g", "mission": mission, "segment_id": k,
                     "start_surfacing_id": k, "end_surfacing_id": k + 1, "start_time_utc": t,
                     "end_time_utc": t + pd.Timedelta(hours=1.5), "start_lat_deg": lat0, "start_lon_deg": -89.6,
                     "wpt_lat_deg": lat0 + 0.02, "wpt_lon_deg": -89.58, "end_lat_deg": lat0 + 0.02,
                     "end_lon_deg": -89.58, "max_depth_m": 60.0, "duration_s": 5400.0})
    df = pd.DataFrame(rows, columns=SEGMENTS.names)
    for c in ("start_time_utc", "end_time_utc"):
        df[c] = df[c].astype("datetime64[ns, UTC]")
    io.write_table(df, dep / "segments" / f"{mission}.parquet", SEGMENTS.schema)


def test_a_registered_product_opens_fetches_refetches_incrementally_and_is_in_help(registered, tmp_path, capsys):
    path = toy_product.write(tmp_path / "toy.nc", east_mps=0.3, north_mps=-0.1)
    reader = open_reader(path)  # detected by its guess_can_open
    assert reader.meta.kind == "toy" and reader.attrs["kind"] == "toy"
    s = reader.sample(np.datetime64("2009-11-19T10:30", "ns"), 28.5, -89.5, 40.0)
    assert s.ok and s.u_east_mps == pytest.approx(0.3) and s.v_north_mps == pytest.approx(-0.1)
    reader.close()

    dep = tmp_path / "dep"
    _mission(dep, "g-2009-323-0-0", 28.40)
    _mission(dep, "g-2009-323-1-0", 28.60)
    spec = OceanSourceSpec(name="toy-model", location="file", path=str(path), kind="toy")
    first = fetch(dep, spec, tmp_path / "cache")
    assert len(first.fetched) == 2 and not first.reused and not first.not_covered
    rec = io.read_json(first.records["g-2009-323-0-0"])
    assert rec["kind"] == "toy" and rec["variables"] == ["east", "north"] and rec["levels_cut"] == 0
    got = open_fetched(dep, "g-2009-323-0-0").sample(np.datetime64("2009-11-19T07:00", "ns"), 28.41, -89.59, 30.0)
    assert got.reason == OK and got.u_east_mps == pytest.approx(0.3)

    again = fetch(dep, spec, tmp_path / "cache")
    assert not again.fetched and sorted(again.reused) == sorted(first.fetched)

    _mission(dep, "g-2009-323-1-0", 28.65)  # one mission changed: only it is fetched again
    third = fetch(dep, spec, tmp_path / "cache")
    assert len(third.fetched) == 1 and third.fetched[0] not in first.fetched
    assert len(third.reused) == 1 and third.reused[0] in first.fetched
    assert io.read_json(third.records["g-2009-323-1-0"])["cache_file"] == str(third.fetched[0].resolve())

    for verb in ("fetch", "ocean-sample"):
        with pytest.raises(SystemExit):
            build_parser().parse_args([verb, "--help"])
        assert "toy" in capsys.readouterr().out.split("--kind", 1)[1].split("\n")[0]


def test_the_registration_is_the_only_change_the_toy_needs():
    """Unregistered, the toy is unknown; nothing in the package names it (no table, if-chain or
    Literal to edit): its module and the register() call are the whole extension."""
    assert "toy" not in product.names()
    with pytest.raises(ConfigError, match="unknown ocean kind 'toy'"):
        product.get("toy")
    package = Path(product.__file__).resolve().parents[1]
    assert not [p for p in package.rglob("*.py") if re.search(r"\btoy\b", p.read_text())]
